"""``smcspo-score table``: entries into the leaderboard (table, Markdown, figure).

:func:`leaderboard` reads entry folders of one protocol version (it refuses to mix versions, or
quick subsets with full runs), takes the two anchors among them (``pd-fd``: 0, ``smcspo``: 100;
:mod:`smcspo_gym.benchmark.score`), scores every episode, and aggregates each entry: the IQM
over all its episodes with a 95 % stratified bootstrap interval (strata = cells), the
probability of improvement over SMCSPO with its interval, the failure rate, the median
normalized control activity, the Pareto front of (score, activity) among the ranked entries,
and the breakdowns per arm and per condition. Only complete ``position-only`` entries over every
arm are ranked; the others (``velocity``, ``oracle``, an entry on some arms only) are shown as
references. A trained policy covers its own arm: the learned section
(:mod:`smcspo_gym.benchmark.learned`) compares it, on that arm's cells, with SMCSPO,
``smcspo-ff`` and the classical front. Everything is seeded (``Protocol.bootstrap_seed``), so
the table regenerates bit-identically from the same files.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from smcspo_gym.benchmark import entry
from smcspo_gym.benchmark.learned import is_learned, learned_markdown, learned_tables
from smcspo_gym.benchmark.score import (
    anchor_scale,
    episode_score,
    iqm,
    pareto_front,
    probability_of_improvement,
    stratified_bootstrap,
)
from smcspo_gym.benchmark.track_v1 import protocol

__all__ = [
    "ANCHORS",
    "BEGIN",
    "END",
    "Scored",
    "cell_scores",
    "leaderboard",
    "learned_figure_path",
    "markdown",
    "plot",
    "scored",
    "write_markdown",
]

#: The anchors' agent specs: score 0 and score 100.
ANCHORS = ("pd-fd", "smcspo")
BEGIN = "<!-- BEGIN generated: leaderboard (smcspo-score table) -->"
END = "<!-- END generated: leaderboard -->"


def _error(row: dict[str, Any]) -> float | None:
    return None if row["metrics"] is None else float(row["metrics"]["error_norm_rms"])


def _cell(row: dict[str, Any]) -> tuple[str, str, str]:
    return row["arm"], row["reference"], row["condition"]


def _load(folders: Sequence[Path]) -> list[tuple[str, dict[str, Any], list[dict[str, Any]]]]:
    """``(name, manifest, rows)`` per folder; one protocol version, one entry per agent."""
    entries = []
    for folder in folders:
        manifest, rows = entry.read_entry(Path(folder))
        entries.append((Path(folder).name, manifest, rows))
    versions = sorted({m["protocol"] for _, m, _ in entries})
    if len(versions) > 1:
        listing = "; ".join(
            f"{v}: {', '.join(n for n, m, _ in entries if m['protocol'] == v)}" for v in versions
        )
        raise ValueError(
            f"the entries are of different protocol versions ({listing}): a table holds one version"
        )
    names = [n for n, _, _ in entries]
    if len(set(names)) != len(names):
        raise ValueError(f"two entry folders have the same name: {sorted(names)}")
    return entries


def _scales(
    entries: list[Any], min_ratio: float
) -> tuple[dict[tuple[str, str, str], tuple[float, float]], list]:
    """The anchors' scale per cell, and the degenerate cells (``min_ratio``: the protocol's)."""
    anchors = {}
    for spec in ANCHORS:
        found = [rows for _, m, rows in entries if m["agent"] == spec]
        if len(found) != 1:
            raise ValueError(
                f"a table needs exactly one entry of the anchor {spec!r} (found "
                f"{len(found)}): run smcspo-score run {spec}"
            )
        anchors[spec] = {}
        for row in found[0]:
            anchors[spec].setdefault(_cell(row), []).append(_error(row))
    scales, degenerate = {}, []
    for cell in sorted(set(anchors["pd-fd"]) | set(anchors["smcspo"])):
        scale = anchor_scale(
            anchors["pd-fd"].get(cell, [None]), anchors["smcspo"].get(cell, [None]), min_ratio
        )
        if scale is None:
            degenerate.append(cell)
        else:
            scales[cell] = scale
    return scales, degenerate


def cell_scores(rows: list[dict[str, Any]], scales: dict, floor: float) -> dict[tuple, list[float]]:
    """The scores of ``rows`` per cell (cells without a scale left out), in key order."""
    out: dict[tuple, list[float]] = {}
    for row in sorted(rows, key=lambda r: r["key"]):
        cell = _cell(row)
        if cell in scales:
            e_low, e_ref = scales[cell]
            out.setdefault(cell, []).append(
                episode_score(_error(row), e_low, e_ref, row["failure"] is not None, floor)
            )
    return out


def _breakdown(scores: dict[tuple, list[float]], axis: int) -> dict[str, float]:
    groups: dict[str, list[float]] = {}
    for cell, values in scores.items():
        groups.setdefault(cell[axis], []).extend(values)
    return {k: iqm(v) for k, v in sorted(groups.items())}


def _summarize(
    name: str, manifest: dict, rows: list, scales: dict, ref_scores: dict, proto: Any
) -> dict:
    scores = cell_scores(rows, scales, proto.score_floor)
    cells = sorted(scores)
    samples, seed = proto.bootstrap_samples, proto.bootstrap_seed
    point, low, high = (
        stratified_bootstrap([scores[c] for c in cells], iqm, samples, seed)
        if cells
        else (math.nan,) * 3
    )
    paired = [c for c in cells if c in ref_scores]
    poi = (
        probability_of_improvement(
            [scores[c] for c in paired], [ref_scores[c] for c in paired], samples, seed
        )
        if paired
        else (math.nan,) * 3
    )
    activity = [r["metrics"]["activity"] for r in rows if r["metrics"] is not None]
    all_arms = {a.env_id for a in proto.arms}
    complete = bool(manifest.get("complete")) and set(manifest["arms"]) == all_arms
    return {
        "name": name,
        "agent": manifest["agent"],
        "information": manifest["information"],
        "arms": manifest["arms"],
        "complete": complete,
        "ranked": complete and manifest["information"] == "position-only",
        "learned": is_learned(manifest),
        "episodes": len(rows),
        "iqm": point,
        "iqm_low": low,
        "iqm_high": high,
        "poi": poi[0],
        "poi_low": poi[1],
        "poi_high": poi[2],
        "failure_rate": float(np.mean([r["failure"] is not None for r in rows]))
        if rows
        else math.nan,
        "activity": float(np.median(activity)) if activity else math.nan,
        "per_arm": _breakdown(scores, 0),
        "per_condition": _breakdown(scores, 2),
        "cpu_seconds": manifest["cpu_seconds"],
        "training": manifest.get("training"),
    }


class Scored(NamedTuple):
    """Entry folders read and their cells' anchor scales (what every table is made from).

    Attributes:
        entries: ``(name, manifest, rows)`` per folder.
        scales: ``(e_low, e_ref)`` per scored cell ``(arm, reference, condition)``.
        degenerate: The cells left out (see :mod:`smcspo_gym.benchmark.score`).
        proto: The entries' protocol.
    """

    entries: list[tuple[str, dict[str, Any], list[dict[str, Any]]]]
    scales: dict[tuple[str, str, str], tuple[float, float]]
    degenerate: list[tuple[str, str, str]]
    proto: Any


def scored(folders: Sequence[Path]) -> Scored:
    """Read entry folders of one protocol version and scale their cells by the anchors.

    Raises:
        ValueError: For mixed protocol versions, a missing anchor, or an invalid entry.
    """
    entries = _load(folders)
    proto = protocol(entries[0][1]["base_protocol"], entries[0][1]["quick"])
    scales, degenerate = _scales(entries, proto.min_anchor_ratio)
    return Scored(entries, scales, degenerate, proto)


def leaderboard(folders: Sequence[Path]) -> dict[str, Any]:
    """The leaderboard of entry folders of one protocol version (see the module docstring).

    Raises:
        ValueError: For mixed protocol versions, a missing anchor, or an invalid entry.
    """
    entries, scales, degenerate, proto = scored(folders)
    version = entries[0][1]["protocol"]
    ref_rows = next(rows for _, m, rows in entries if m["agent"] == "smcspo")
    ref_scores = cell_scores(ref_rows, scales, proto.score_floor)
    rows = [_summarize(n, m, r, scales, ref_scores, proto) for n, m, r in entries]
    rows.sort(
        key=lambda r: (
            not r["ranked"],
            -r["iqm"] if math.isfinite(r["iqm"]) else math.inf,
            r["name"],
        )
    )
    ranked = {r["name"]: (r["iqm"], r["activity"]) for r in rows if r["ranked"]}
    front = pareto_front(ranked)
    for r in rows:
        r["pareto"] = r["name"] in front

    def score(rs: list[dict[str, Any]]) -> dict[tuple, list[float]]:
        return cell_scores(rs, scales, proto.score_floor)

    return {
        "protocol": version,
        "quick": proto.quick,
        "entries": rows,
        **learned_tables(entries, score, proto),
        "degenerate_cells": ["/".join(c) for c in degenerate],
        "cells": len(scales),
    }


def _fmt(x: float, digits: int = 1) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def learned_figure_path(path: Path | str) -> Path:
    """Where :func:`plot` writes the learned figure beside the main one: ``NAME-learned.png``."""
    path = Path(path)
    return path.with_name(f"{path.stem}-learned{path.suffix}")


def markdown(board: dict[str, Any], learned_figure: str | None = None) -> str:
    """The leaderboard as Markdown: the main table, per-arm and per-condition IQMs, learned.

    The learned entries are not rows of the first three tables (each covers only its own arm's
    cells); the learned section has them.

    Args:
        board: :func:`leaderboard`'s result.
        learned_figure: The learned figure's path relative to the page, shown in the learned
            section (``None``: no figure).
    """
    head = [
        f"Protocol `{board['protocol']}`"
        + (" (**--quick: not comparable**)" if board["quick"] else "")
        + f", {board['cells']} scored cells.",
        "",
        "| rank | entry | agent | information | IQM score [95 % CI] | P(better than SMCSPO) "
        "[95 % CI] | failure rate | activity (median) | Pareto |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    # the learned entries are in the learned section only: each covers one arm's cells
    shown_rows = [r for r in board["entries"] if not r.get("learned")]
    rank = 0
    for r in shown_rows:
        rank += r["ranked"]
        shown = str(rank) if r["ranked"] else "ref."
        partial = "" if r["complete"] else f" ({', '.join(r['arms'])} only)"
        head.append(
            f"| {shown} | {r['name']}{partial} | `{r['agent']}` | {r['information']} | "
            f"{_fmt(r['iqm'])} [{_fmt(r['iqm_low'])}, {_fmt(r['iqm_high'])}] | "
            f"{_fmt(r['poi'], 2)} [{_fmt(r['poi_low'], 2)}, {_fmt(r['poi_high'], 2)}] | "
            f"{_fmt(100 * r['failure_rate'])} % | {r['activity']:.3g} | "
            f"{'yes' if r['pareto'] else ''} |"
        )
    for key, title in (("per_arm", "arm"), ("per_condition", "condition")):
        columns = sorted({c for r in shown_rows for c in r[key]})
        head += [
            "",
            f"IQM score per {title}:",
            "",
            "| entry | " + " | ".join(columns) + " |",
            "|---|" + "---|" * len(columns),
        ]
        for r in shown_rows:
            head.append(
                f"| {r['name']} | "
                + " | ".join(_fmt(r[key].get(c, math.nan)) for c in columns)
                + " |"
            )
    head += learned_markdown(
        board.get("learned", []), board.get("learned_approaches"), learned_figure
    )
    if board["degenerate_cells"]:
        head += [
            "",
            "Cells left out (an anchor failed, or pd-fd tracked as well as SMCSPO): "
            + ", ".join(f"`{c}`" for c in board["degenerate_cells"])
            + ".",
        ]
    return "\n".join(head) + "\n"


def write_markdown(board: dict[str, Any], path: Path, figure: str | None = None) -> None:
    """Write the Markdown into ``path``: between its generated block's lines if it has them.

    Args:
        board: :func:`leaderboard`'s result.
        path: The Markdown file.
        figure: The figure's path relative to ``path``'s folder, shown under the table (and
            the learned figure, :func:`learned_figure_path`, in the learned section).
    """
    from smcspo_gym import io

    learned = None
    if figure and board.get("learned_approaches"):
        learned = learned_figure_path(figure).as_posix()
    text = markdown(board, learned)
    if figure:
        text += f"\n![Score against control activity]({figure})\n"
    target = Path(path)
    page = target.read_text(encoding="utf-8") if target.exists() else ""
    if BEGIN in page and END in page:
        io.write_block(target, BEGIN, END, text)
    else:
        io.write_text(target, text)


def plot(board: dict[str, Any], path: Path) -> None:
    """Score against activity with the intervals, the Pareto front drawn, into ``path`` (PNG).

    The learned entries, each on its own arm's cells only, are not in it: with learned
    approaches on the board, their figure
    (:func:`~smcspo_gym.benchmark.learned_plot.plot_learned`) goes beside it, to
    :func:`learned_figure_path`.
    """
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smcspo_gym import io

    fig, ax = plt.subplots(figsize=(7.0, 4.5), dpi=120)
    for r in board["entries"]:
        if r.get("learned") or not (math.isfinite(r["iqm"]) and math.isfinite(r["activity"])):
            continue
        err = [[r["iqm"] - r["iqm_low"]], [r["iqm_high"] - r["iqm"]]]
        style = "o" if r["ranked"] else "s"
        ax.errorbar(
            r["activity"],
            r["iqm"],
            yerr=err,
            fmt=style,
            capsize=3,
            mfc="none" if not r["ranked"] else None,
        )
        ax.annotate(
            r["name"],
            (r["activity"], r["iqm"]),
            fontsize=7,
            xytext=(4, 2),
            textcoords="offset points",
        )
    front = sorted((r["activity"], r["iqm"]) for r in board["entries"] if r["pareto"])
    if front:
        xs, ys = zip(*front)
        ax.step(
            xs,
            ys,
            where="post",
            color="0.4",
            lw=1,
            ls="--",
            marker="o",
            mfc="none",
            ms=11,
            label="Pareto front",
        )
        ax.legend(fontsize=8)
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("median control activity (torque change per step / torque limit)")
    ax.set_ylabel("IQM score (0: pd-fd, 100: SMCSPO)")
    ax.set_title(f"{board['protocol']}: filled = ranked (position-only), open = references")
    fig.tight_layout()
    with io.atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)
    if board.get("learned_approaches"):
        from smcspo_gym.benchmark.learned_plot import plot_learned

        plot_learned(board, learned_figure_path(path))
