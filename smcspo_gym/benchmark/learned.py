"""The leaderboard's learned section: each trained policy against the classical entries.

A learned entry (``residual:PATH``, ``rl:PATH``: manifest ``agent_kind``) covers the arm it was
trained on, so it is not ranked in the main table (which compares entries over every arm). Here
it is compared, **on its own scored cells** (its arm's references x conditions that the anchors
scale), with the classical entries restricted to the same cells; every figure of a row, its
activity and failure rate included, is over the episodes of those cells:

- its IQM score with the 95 % stratified bootstrap interval (the main table's);
- its probability of improvement over ``smcspo`` and over ``smcspo-ff`` on those cells (each
  with its interval; ``n/a`` without a ``smcspo-ff`` entry);
- its median normalized activity and its failure rate;
- **beyond the classical front**: the classical entries are the ``position-only`` entries that
  are not learned; "the best classical entry there" is, on the learned entry's cells, the one with
  the highest IQM among those whose median activity is at most the learned entry's (if none is
  that quiet, the quietest one). The learned entry is beyond the front when its IQM interval lies
  wholly above that entry's (``low > high``): a higher score at no more activity, with the
  intervals not overlapping.

**An approach** is the learned entries of one training recipe over its training seeds: the
entries whose names differ only in a trailing ``-s<seed>`` (``residual-ff-PUMA560-v0-s0`` ...
``-s4`` are the approach ``residual-ff-PUMA560-v0``; :func:`approach_name`). Its row
(:func:`learned_approaches`) pools every episode of every seed, cell by cell, and takes the
same statistics on them: the IQM interval then resamples episodes of all seeds within each
cell, so a recipe that works for some seeds only shows a wide interval. Beside it: each seed's
own IQM, and the training cost per seed (steps, wall and CPU time, from the manifests'
``training.budget``).

Everything is seeded with the protocol's bootstrap seed, as the main table.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from smcspo_gym.benchmark.score import iqm, probability_of_improvement, stratified_bootstrap

__all__ = [
    "LEARNED_KINDS",
    "approach_name",
    "classical_points",
    "is_classical",
    "is_learned",
    "learned_approaches",
    "learned_markdown",
    "learned_section",
    "learned_tables",
]

#: The agent kinds of trained policies.
LEARNED_KINDS = ("residual", "rl")
#: The two classical references a learned entry's probability of improvement is taken against.
REFERENCES = ("smcspo", "smcspo-ff")

Entry = tuple[str, dict[str, Any], list[dict[str, Any]]]
Scorer = Callable[[list[dict[str, Any]]], dict[tuple, list[float]]]


def is_learned(manifest: dict[str, Any]) -> bool:
    """Whether an entry's agent is a trained policy."""
    return manifest.get("agent_kind") in LEARNED_KINDS


def is_classical(manifest: dict[str, Any]) -> bool:
    """Whether an entry is one of the classical front's: ``position-only`` and not learned."""
    return not is_learned(manifest) and manifest["information"] == "position-only"


def _on(rows: list[dict[str, Any]], cells: set[tuple]) -> list[dict[str, Any]]:
    return [r for r in rows if (r["arm"], r["reference"], r["condition"]) in cells]


def _summary(scores: dict[tuple, list[float]], rows: list, cells: list, proto: Any) -> dict | None:
    """IQM with its interval and median activity on ``cells``, or ``None`` if one is missing."""
    if not cells or any(c not in scores for c in cells):
        return None
    point, low, high = stratified_bootstrap(
        [scores[c] for c in cells], iqm, proto.bootstrap_samples, proto.bootstrap_seed
    )
    activity = [r["metrics"]["activity"] for r in rows if r["metrics"] is not None]
    return {
        "iqm": point,
        "iqm_low": low,
        "iqm_high": high,
        "activity": float(np.median(activity)) if activity else math.nan,
    }


def _front_entry(learned: dict, classical: dict[str, dict]) -> str | None:
    """The best classical entry at no more activity than ``learned`` (else the quietest)."""
    if not classical:
        return None
    quieter = [n for n, c in classical.items() if c["activity"] <= learned["activity"]]
    if quieter:
        return max(quieter, key=lambda n: (classical[n]["iqm"], n))
    return min(classical, key=lambda n: (classical[n]["activity"], n))


def approach_name(name: str) -> str:
    """The approach of a learned entry: its name without a trailing ``-s<seed>``."""
    return re.sub(r"-s\d+$", "", name)


def _cells_of(rows: list[dict[str, Any]], score: Scorer) -> list:
    return sorted(score(rows))


def _classical(entries: list[Entry], cells: list, restricted: Callable) -> dict[str, dict]:
    """The classical position-only entries' summaries on ``cells`` (those that cover them)."""
    return {
        n: summary
        for n, m, r in entries
        if is_classical(m)
        for summary in [restricted(n, r, cells)]
        if summary is not None
    }


def _compare(
    name: str,
    rows: list[dict[str, Any]],
    entries: list[Entry],
    score: Scorer,
    proto: Any,
    restricted: Callable,
    versus_front: bool = False,
) -> dict[str, Any] | None:
    """The learned-section statistics of ``rows`` (one entry's, or an approach's pooled).

    With ``versus_front``, also ``poi_front``: the probability of improvement over the
    classical entry it is judged against (``front_entry``).
    """
    own = score(rows)
    cells = sorted(own)
    # activity and failures on the scored cells, as the classical entries' (``restricted``)
    rows = _on(rows, set(cells))
    mine = _summary(own, rows, cells, proto)
    if mine is None:
        return None
    row: dict[str, Any] = {"name": name, **mine}
    row["failure_rate"] = float(np.mean([r["failure"] is not None for r in rows]))

    def poi(found: list[dict[str, Any]] | None) -> tuple[float, float, float]:
        ref = score(_on(found, set(cells))) if found else {}
        paired = [c for c in cells if c in ref]
        if not paired:
            return (math.nan,) * 3
        return probability_of_improvement(
            [own[c] for c in paired],
            [ref[c] for c in paired],
            proto.bootstrap_samples,
            proto.bootstrap_seed,
        )

    by_agent = {m["agent"]: r for _, m, r in entries}
    for spec in REFERENCES:
        row[f"poi_{spec}"] = poi(by_agent.get(spec))
    classical = _classical(entries, cells, restricted)
    against = _front_entry(mine, classical)
    row["front_entry"] = against
    row["beyond_front"] = bool(
        against is not None and mine["iqm_low"] > classical[against]["iqm_high"]
    )
    if against is not None:
        row["front_iqm"] = classical[against]["iqm"]
        row["front_activity"] = classical[against]["activity"]
    if versus_front:
        by_name = {n: r for n, _, r in entries}
        row["poi_front"] = poi(by_name.get(against)) if against else (math.nan,) * 3
    return row


def _restricter(score: Scorer, proto: Any) -> Callable:
    """``restricted(name, rows, cells)``: an entry's summary on ``cells``, cached."""
    cache: dict[tuple[str, frozenset], dict | None] = {}

    def restricted(name: str, rows: list, cells: list) -> dict | None:
        key = (name, frozenset(cells))
        if key not in cache:
            mine = _on(rows, set(cells))
            cache[key] = _summary(score(mine), mine, cells, proto)
        return cache[key]

    return restricted


def learned_section(
    entries: list[Entry], score: Scorer, proto: Any, restricted: Callable | None = None
) -> list[dict[str, Any]]:
    """One row per learned entry (see the module docstring), in the order of ``entries``.

    Args:
        entries: ``(name, manifest, rows)`` of every entry of the table.
        score: The table's scores of rows per cell (the anchors' scale applied).
        proto: The protocol (bootstrap samples and seed).
        restricted: The cache of classical summaries per cells to share (:func:`learned_tables`
            passes one to all three tables); ``None``: a new one.
    """
    restricted = restricted or _restricter(score, proto)
    out = []
    for name, manifest, rows in entries:
        if not is_learned(manifest):
            continue
        row = _compare(name, rows, entries, score, proto, restricted)
        if row is not None:
            out.append({"agent": manifest["agent"], "arms": manifest["arms"], **row})
    return out


def _cost(manifests: list[dict[str, Any]]) -> dict[str, float]:
    """Median steps, wall and CPU seconds of training per seed (``nan`` where not recorded)."""

    def median(key: str) -> float:
        values = [
            float(b[key])
            for m in manifests
            for b in [((m.get("training") or {}).get("budget") or {})]
            if b.get(key) is not None
        ]
        return float(np.median(values)) if values else math.nan

    trained = median("timesteps_trained")  # recorded by budget.json; else the config's
    return {
        "timesteps": trained if math.isfinite(trained) else median("timesteps"),
        "wall_seconds": median("wall_seconds"),
        "cpu_seconds": median("cpu_seconds"),
    }


def learned_approaches(
    entries: list[Entry], score: Scorer, proto: Any, restricted: Callable | None = None
) -> list[dict[str, Any]]:
    """One row per approach (its seeds' episodes pooled; see the module docstring).

    Each row has the per-entry fields of :func:`learned_section` on the pooled episodes, plus
    ``poi_front`` (the probability of improvement over the classical entry it is judged
    against), ``seeds`` (the entry names), ``seed_iqms`` (each seed's own IQM on the same
    cells), and ``timesteps``, ``wall_seconds``, ``cpu_seconds``: the median training cost of
    one seed. Ordered by approach name. ``restricted``: as for :func:`learned_section`.
    """
    restricted = restricted or _restricter(score, proto)
    groups: dict[tuple[str, tuple[str, ...]], list[Entry]] = {}
    for name, manifest, rows in entries:
        if is_learned(manifest):
            key = (approach_name(name), tuple(manifest["arms"]))
            groups.setdefault(key, []).append((name, manifest, rows))
    out = []
    for (approach, arms), members in sorted(groups.items()):
        pooled = [r for _, _, rows in members for r in rows]
        row = _compare(approach, pooled, entries, score, proto, restricted, versus_front=True)
        if row is None:
            continue
        cells = _cells_of(pooled, score)
        seeds = [n for n, _, _ in members]
        seed_iqms = []
        for _, _, rows in members:  # the point IQM only: no bootstrap for it
            own = score(rows)
            present = [own[c] for c in cells if c in own]
            whole = len(present) == len(cells)
            seed_iqms.append(iqm(np.concatenate(present)) if whole else math.nan)
        out.append(
            {"arms": list(arms), "seeds": seeds, "seed_iqms": seed_iqms}
            | row
            | _cost([m for _, m, _ in members])
        )
    return out


def classical_points(
    entries: list[Entry], score: Scorer, proto: Any, restricted: Callable | None = None
) -> dict[str, dict]:
    """Per arm that a learned entry covers: the classical entries' summaries on its cells.

    What the learned figure plots behind the approaches (the front there). ``restricted``: as
    for :func:`learned_section`.
    """
    restricted = restricted or _restricter(score, proto)
    out: dict[str, dict] = {}
    for _, manifest, rows in entries:
        if not is_learned(manifest) or tuple(manifest["arms"]) in out:
            continue
        arms = tuple(manifest["arms"])
        cells = _cells_of(rows, score)
        if cells:
            out[arms] = _classical(entries, cells, restricted)
    return {", ".join(arms): points for arms, points in sorted(out.items())}


def learned_tables(entries: list[Entry], score: Scorer, proto: Any) -> dict[str, Any]:
    """The three parts of the learned section, their classical summaries computed once.

    Returns:
        ``learned`` (:func:`learned_section`), ``learned_approaches``
        (:func:`learned_approaches`) and ``learned_classical`` (:func:`classical_points`).
    """
    restricted = _restricter(score, proto)
    return {
        "learned": learned_section(entries, score, proto, restricted),
        "learned_approaches": learned_approaches(entries, score, proto, restricted),
        "learned_classical": classical_points(entries, score, proto, restricted),
    }


def _fmt(x: float, digits: int = 1) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def _interval(t: tuple[float, float, float], digits: int = 2) -> str:
    return f"{_fmt(t[0], digits)} [{_fmt(t[1], digits)}, {_fmt(t[2], digits)}]"


def _minutes(seconds: float) -> str:
    return "n/a" if not math.isfinite(seconds) else f"{seconds / 60:.1f}"


def _front(r: dict[str, Any]) -> str:
    front = "yes" if r["beyond_front"] else "no"
    if r["front_entry"] is not None:
        front += f" (vs {r['front_entry']}: {_fmt(r['front_iqm'])} at {r['front_activity']:.3g})"
    return front


def learned_markdown(
    rows: list[dict[str, Any]],
    approaches: list[dict[str, Any]] | None = None,
    figure: str | None = None,
) -> list[str]:
    """The learned section's lines (none without learned entries).

    Args:
        rows: :func:`learned_section`'s rows (one per entry).
        approaches: :func:`learned_approaches`'s rows (one per approach), shown first.
        figure: The learned figure's path relative to the page, shown under the approaches.
    """
    if not rows:
        return []
    lines = [""]
    if approaches:
        lines += [
            "Learned approaches, each over its training seeds (their episodes pooled cell by "
            "cell), on its own arm's cells, against the classical entries on the same cells "
            "(beyond the front: a higher IQM interval, not overlapping, than the best classical "
            "entry at no more activity). Training cost: the median of one seed.",
            "",
            "| approach | arm | seeds | IQM score [95 % CI] | seeds' IQMs | "
            "P(better than SMCSPO) | P(better than smcspo-ff) | activity (median) | failure rate "
            "| beyond the classical front | P(better than that front entry) "
            "| training per seed (steps, wall min, CPU min) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in approaches:
            seeds = ", ".join(_fmt(x) for x in r["seed_iqms"])
            steps = "n/a" if not math.isfinite(r["timesteps"]) else f"{r['timesteps']:.0f}"
            lines.append(
                f"| {r['name']} | {', '.join(r['arms'])} | {len(r['seeds'])} | {_fmt(r['iqm'])} "
                f"[{_fmt(r['iqm_low'])}, {_fmt(r['iqm_high'])}] | {seeds} | "
                f"{_interval(r['poi_smcspo'])} | {_interval(r['poi_smcspo-ff'])} | "
                f"{r['activity']:.3g} | {_fmt(100 * r['failure_rate'])} % | {_front(r)} | "
                f"{_interval(r['poi_front'])} | "
                f"{steps}, {_minutes(r['wall_seconds'])}, {_minutes(r['cpu_seconds'])} |"
            )
        if figure:
            lines += ["", f"![Learned approaches against the classical front]({figure})"]
        lines.append("")
    lines += [
        "Learned entries, each on its own arm's cells, against the classical entries on the "
        "same cells (beyond the front: a higher IQM interval, not overlapping, than the best "
        "classical entry at no more activity):",
        "",
        "| entry | arm | IQM score [95 % CI] | P(better than SMCSPO) | P(better than smcspo-ff) "
        "| activity (median) | failure rate | beyond the classical front |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['name']} | {', '.join(r['arms'])} | {_fmt(r['iqm'])} "
            f"[{_fmt(r['iqm_low'])}, {_fmt(r['iqm_high'])}] | {_interval(r['poi_smcspo'])} | "
            f"{_interval(r['poi_smcspo-ff'])} | {r['activity']:.3g} | "
            f"{_fmt(100 * r['failure_rate'])} % | {_front(r)} |"
        )
    return lines
