"""A sweep's summary table (over seeds) and its heatmap (error ratio against a baseline agent).

- :func:`summary_rows`: one row per env, agent, nominal model and condition, with the number of
  episodes that ran (``episodes``), failed (``failed``: raised, or their worker died) and ended
  early (``ended_early``: ran, but the env terminated them before the end, e.g. past a velocity
  limit; their metrics cover fewer, earlier samples), and for every metric its mean, its
  sample standard deviation (``ddof=1``; empty for one episode) and its min and max over the
  seeds' episodes that ran. ``summary.csv`` is written atomically.
- :func:`heatmap`: for each env and agent other than the baseline, a panel over two condition
  axes of ``mean_seeds(error_norm_rms) / mean_seeds(baseline's)`` in each condition, averaged
  over the other axes if there are any. Below 1 the agent tracks better than the baseline. A
  condition in which either has an episode that ended early has no ratio ("ended early" on the
  panel): a run cut short is neither a win nor a baseline.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smcspo_gym import io as writer

__all__ = [
    "ended_early",
    "heatmap",
    "ratio_grid",
    "summary_columns",
    "summary_rows",
    "write_summary",
]

_STATS = ("mean", "std", "min", "max")


def _number(text: Any) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def summary_columns(group: Sequence[str], metrics: Sequence[str]) -> list[str]:
    """The columns of ``summary.csv``."""
    return [
        *group,
        "episodes",
        "failed",
        "ended_early",
        *(f"{m}_{s}" for m in metrics for s in _STATS),
    ]


def ended_early(row: Mapping[str, Any]) -> bool:
    """Whether an episode's row ran but was terminated before its end (``termination`` set)."""
    return row["status"] == "ok" and bool(str(row.get("termination") or "").strip())


def summary_rows(
    rows: Sequence[Mapping[str, Any]], group: Sequence[str], metrics: Sequence[str]
) -> list[dict[str, Any]]:
    """Group ``rows`` by the ``group`` columns (all but the seed) and summarise each metric."""
    groups: dict[tuple[str, ...], list[Mapping[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(str(row[c]) for c in group), []).append(row)
    out: list[dict[str, Any]] = []
    for values in sorted(groups):
        members = groups[values]
        ok = [r for r in members if r["status"] == "ok"]
        entry: dict[str, Any] = dict(zip(group, values))
        entry["episodes"] = len(ok)
        entry["failed"] = len(members) - len(ok)
        entry["ended_early"] = sum(ended_early(r) for r in ok)
        for metric in metrics:
            x = np.array([_number(r.get(metric)) for r in ok], dtype=float)
            x = x[~np.isnan(x)]
            entry[f"{metric}_mean"] = float(np.mean(x)) if len(x) else ""
            entry[f"{metric}_std"] = float(np.std(x, ddof=1)) if len(x) > 1 else ""
            entry[f"{metric}_min"] = float(np.min(x)) if len(x) else ""
            entry[f"{metric}_max"] = float(np.max(x)) if len(x) else ""
        out.append(entry)
    return out


def write_summary(
    path: Path, rows: Sequence[Mapping[str, Any]], group: Sequence[str], metrics: Sequence[str]
) -> Path:
    """Write ``summary.csv`` atomically (floats as ``repr``)."""
    table = [
        {k: repr(v) if isinstance(v, float) else v for k, v in r.items()}
        for r in summary_rows(rows, group, metrics)
    ]
    return writer.write_csv(path, table, summary_columns(group, metrics))


def ratio_grid(
    rows: Sequence[Mapping[str, Any]],
    env_id: str,
    agent: str,
    baseline: str,
    x_axis: str,
    y_axis: str,
    x_values: Sequence[str],
    y_values: Sequence[str],
    other_axes: Sequence[str],
    metric: str = "error_norm_rms",
) -> np.ndarray:
    """``agent``'s mean ``metric`` over ``baseline``'s, per condition, on the (y, x) grid.

    Each condition's ratio is the mean over its seeds' episodes that ran of ``agent`` over the
    same of ``baseline``; conditions that differ only in ``other_axes`` are averaged. NaN where
    either has no episode; ``inf`` where either has an episode that ended early
    (:func:`ended_early`) in a condition of that grid cell: no ratio is given for it.
    """
    means: dict[tuple[str, tuple[str, ...]], list[float]] = {}
    cut: set[tuple[str, ...]] = set()
    for row in rows:
        if row["env"] != env_id or row["status"] != "ok" or row["agent"] not in (agent, baseline):
            continue
        condition = tuple(str(row[a]) for a in (x_axis, y_axis, *other_axes))
        means.setdefault((row["agent"], condition), []).append(_number(row[metric]))
        if ended_early(row):
            cut.add(condition)
    ratios: dict[tuple[str, str], list[float]] = {}
    for (who, condition), values in means.items():
        if who != agent or (baseline, condition) not in means:
            continue
        if condition in cut:
            ratios.setdefault(condition[:2], []).append(math.inf)
            continue
        ratio = float(np.mean(values)) / float(np.mean(means[(baseline, condition)]))
        ratios.setdefault(condition[:2], []).append(ratio)
    grid = np.full((len(y_values), len(x_values)), np.nan)
    for i, y in enumerate(y_values):
        for j, x in enumerate(x_values):
            if (x, y) in ratios:
                grid[i, j] = float(np.mean(ratios[(x, y)]))
    return grid


def heatmap(
    path: Path,
    rows: Sequence[Mapping[str, Any]],
    *,
    envs: Sequence[str],
    agents: Sequence[str],
    baseline: str,
    axes: tuple[str, str],
    axis_values: Mapping[str, Sequence[str]],
) -> Path:
    """Draw the error-ratio heatmap to ``path`` (PNG, written atomically); returns the path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    x_axis, y_axis = axes
    others = [a for a in axis_values if a not in axes]
    xs, ys = list(axis_values[x_axis]), list(axis_values[y_axis])
    panels = [(e, a) for e in envs for a in agents if a != baseline]
    grids = [ratio_grid(rows, e, a, baseline, x_axis, y_axis, xs, ys, others) for e, a in panels]
    finite = np.concatenate([g[np.isfinite(g)] for g in grids] or [np.array([1.0])])
    low = min(float(np.min(finite)) if finite.size else 1.0, 0.99)
    high = max(float(np.max(finite)) if finite.size else 1.0, 1.01)
    fig = Figure(figsize=(3.6 * max(1, len(panels)) + 1.0, 3.4), layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(1, max(1, len(panels)), squeeze=False)[0]
    norm = TwoSlopeNorm(vmin=low, vcenter=1.0, vmax=high)
    image = None
    for ax, (env_id, agent), grid in zip(axs, panels, grids):
        shown = np.where(np.isinf(grid), np.nan, grid)  # "ended early": no colour either
        image = ax.imshow(shown, origin="lower", cmap="RdBu_r", norm=norm, aspect="auto")
        for i in range(len(ys)):
            for j in range(len(xs)):
                text = "n/a" if math.isnan(grid[i, j]) else f"{grid[i, j]:.2f}"
                if math.isinf(grid[i, j]):
                    text = "ended\nearly"
                ax.text(j, i, text, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(xs)), xs)
        ax.set_yticks(range(len(ys)), ys)
        ax.set_xlabel(x_axis)
        ax.set_ylabel(y_axis)
        ax.set_title(f"{env_id}: {agent} / {baseline}", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=list(axs), label="RMS error-norm ratio (mean over seeds)")
    note = f"; mean over {', '.join(others)}" if others else ""
    fig.suptitle(f"tracking error against {baseline}{note}", fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    return writer.write_bytes(path, buffer.getvalue())
