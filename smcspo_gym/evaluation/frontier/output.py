"""The frontier's files: ``frontier.json``, ``frontier.csv``, ``frontier.md``, ``frontier.png``."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from smcspo_gym.episodes import METRICS, metric
from smcspo_gym.evaluation.frontier.catalogue import NORMS, ROW_METRICS, FrontierResult
from smcspo_gym.io import json_text, write_bytes, write_text

__all__ = [
    "CSV_FIELDS",
    "markdown_frontier",
    "plot_frontier",
    "to_csv",
    "to_json",
    "write_frontier",
]


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def to_json(result: FrontierResult, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The frontier.json document (SI units)."""
    from smcspo_gym import __version__

    return {
        "package": "smcspo-gym",
        "version": __version__,
        "units": {
            **{m.name: m.unit for m in METRICS if m.name in ROW_METRICS},
            "frontier_error": "rad (best classical error at this activity or less)",
        },
        "metrics": {m.name: m.describe() for m in METRICS if m.name in ROW_METRICS},
        "seeds": result.seeds,
        "conditions": [
            {
                "label": c.label,
                "env": c.env_id,
                "options": {k: repr(v) for k, v in c.options.items()},
                "references": len(c.references),
                "window_start_s": c.window_start,
                "samples": c.samples,
            }
            for c in result.conditions
        ],
        "rows": [{k: _finite(v) for k, v in r.items()} for r in result.rows],
        "cpu_seconds": round(result.cpu_seconds, 2),
        "wall_seconds": round(result.wall_seconds, 2),
        **(extra or {}),
    }


CSV_FIELDS = (
    "condition",
    "agent",
    "spec",
    "law",
    "observer",
    "tuning",
    "lambda_scale",
    "classical",
    "on_front",
    *(metric(n).column for n in NORMS),
    "frontier_error_rad",
    "failures",
)


def to_csv(result: FrontierResult) -> str:
    """frontier.csv: one row per condition and agent (SI units)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in result.rows:
        writer.writerow(
            {
                "condition": r["condition"],
                "agent": r["agent"],
                "spec": r["spec"],
                "law": r["law"],
                "observer": r["observer"] or "",
                "tuning": r["tuning"] or "",
                "lambda_scale": "" if r["lambda_scale"] is None else f"{r['lambda_scale']:g}",
                "classical": r["classical"],
                "on_front": r["on_front"],
                **{metric(n).column: f"{r[n]:.6e}" for n in NORMS},
                "frontier_error_rad": f"{r['frontier_error']:.6e}",
                "failures": len(r["failures"]),
            }
        )
    return buf.getvalue()


def markdown_frontier(result: FrontierResult) -> str:
    """Per condition: the front, then the extras with their distance to it."""
    out: list[str] = []
    for c in result.conditions:
        panel = result.panel(c.label)
        out.append(f"### {c.label}: the classical Pareto front\n")
        out.append("| agent | RMS error (mrad) | RMS torque change / step (N*m) |")
        out.append("|---|---:|---:|")
        front = sorted((r for r in panel if r["on_front"]), key=lambda r: r["torque_step_norm_rms"])
        for r in front:
            out.append(
                f"| {r['agent']} | {1e3 * r['error_norm_rms']:.3f} | "
                f"{r['torque_step_norm_rms']:.4g} |"
            )
        failed = [r["agent"] for r in panel if r["failures"]]
        out.append(
            f"\n{len(panel)} agents, {sum(r['classical'] for r in panel)} classical, "
            f"{len(front)} on the front"
            + (f"; ended early (not in the front): {', '.join(failed)}" if failed else "")
            + "\n"
        )
        extras = [r for r in panel if not r["classical"]]
        if extras:
            out.append(
                "| agent | RMS error (mrad) | RMS torque change / step (N*m) | "
                "frontier's error at its activity (mrad) | beyond the frontier |"
            )
            out.append("|---|---:|---:|---:|---|")
            for r in extras:
                fe = r["frontier_error"]
                beyond = r["error_norm_rms"] < fe
                out.append(
                    f"| {r['agent']} | {1e3 * r['error_norm_rms']:.3f} | "
                    f"{r['torque_step_norm_rms']:.4g} | "
                    f"{'-' if not math.isfinite(fe) else f'{1e3 * fe:.3f}'} | "
                    f"{'yes' if beyond else 'no'} |"
                )
            out.append("")
    return "\n".join(out)


_COLOURS = {
    "smcspo": "tab:blue",
    "smc": "tab:orange",
    "ctm": "tab:green",
    "smcspo-ff": "tab:purple",
    "extra": "tab:red",
}
_MARKERS = {0.5: "v", 1.0: "o", 2.0: "^"}


def _draw_points(ax: Any, panel: list[dict[str, Any]]) -> None:
    """Every finite point of a panel: classical ones by law and factor, extras as stars."""
    seen: set[str] = set()
    for r in panel:
        x, y = r["torque_step_norm_rms"], 1e3 * r["error_norm_rms"]
        if not (math.isfinite(x) and math.isfinite(y) and x > 0 and y > 0):
            continue
        law = r["law"]
        label = {"extra": "other agents"}.get(law, law) if law not in seen else None
        seen.add(law)
        if law == "extra":
            ax.plot(x, y, "*", ms=14, color=_COLOURS[law], mec="k", label=None)
            ax.annotate(
                Path(r["spec"]).parent.name or r["spec"],
                (x, y),
                fontsize=7,
                xytext=(4, 4),
                textcoords="offset points",
            )
            continue
        ax.plot(
            x,
            y,
            _MARKERS.get(r["lambda_scale"], "o"),
            color=_COLOURS[law],
            alpha=0.7,
            ms=5,
            label=label,
            mfc="none" if r["tuning"] == "bandwidth" else None,
        )


def _draw_front(ax: Any, panel: list[dict[str, Any]]) -> None:
    """The front as its staircase (the best error at an activity of at most x), labelled."""
    front = sorted((r for r in panel if r["on_front"]), key=lambda r: r["torque_step_norm_rms"])
    if not front:
        return
    xs = [r["torque_step_norm_rms"] for r in front]
    ys = [1e3 * r["error_norm_rms"] for r in front]
    sx, sy = [xs[0]], [ys[0]]
    for x, y in zip(xs[1:], ys[1:], strict=True):
        sx += [x, x]
        sy += [sy[-1], y]
    sx.append(xs[-1] * 3)
    sy.append(ys[-1])
    ax.plot(sx, sy, "k-", lw=1.2, label="classical Pareto front")
    for r, x, y in zip(front, xs, ys, strict=True):
        ax.annotate(r["agent"], (x, y), fontsize=6, xytext=(3, -9), textcoords="offset points")


def plot_frontier(result: FrontierResult, path: str | Path) -> Path:
    """frontier.png: per condition, RMS error against RMS torque change per step, log axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(result.conditions)
    fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 5.2), squeeze=False)
    for ax, c in zip(axes[0], result.conditions, strict=True):
        panel = [r for r in result.panel(c.label) if not r["failures"]]
        _draw_points(ax, panel)
        _draw_front(ax, panel)
        if any(r["law"] == "extra" for r in panel):
            ax.plot([], [], "*", ms=10, color=_COLOURS["extra"], mec="k", label="--agents")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("RMS torque change per control step, N*m (norm over joints)")
        ax.set_ylabel("RMS tracking error, mrad (norm over joints)")
        ax.set_title(c.label, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.text(
        0.01,
        0.01,
        "marker: v x0.5, o x1, ^ x2 the paper's lambda_d; hollow: bandwidth tuning",
        fontsize=7,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    out = Path(path)
    write_bytes(out, buf.getvalue())
    return out


def write_frontier(
    result: FrontierResult,
    out_dir: str | Path,
    extra: Mapping[str, Any] | None = None,
    figure: bool = True,
) -> list[Path]:
    """Write frontier.csv, frontier.md, frontier.png (if ``figure``), then frontier.json."""
    out = Path(out_dir)
    doc = json_text(to_json(result, extra), path=out / "frontier.json")
    write_text(out / "frontier.csv", to_csv(result))
    write_text(out / "frontier.md", markdown_frontier(result) + "\n")
    files = [out / "frontier.json", out / "frontier.csv", out / "frontier.md"]
    if figure:
        files.append(plot_frontier(result, out / "frontier.png"))
    write_text(out / "frontier.json", doc)
    return files
