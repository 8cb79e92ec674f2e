"""The leaderboard's learned figures: the approaches against the classical front; their training.

One panel per arm that learned entries cover (``board["learned_classical"]``): the classical
``position-only`` entries restricted to that arm's cells (grey, their IQM interval as a bar),
their Pareto front of (IQM score, median activity) as a dashed step, and each learned approach
(``board["learned_approaches"]``, its seeds pooled) in colour with its interval. Axes as the
main figure's: median normalized activity (log) against the IQM score.

:func:`plot_approach_curves` draws each approach's training curves, its seeds together
(:func:`smcspo_gym.rl.plots.plot_training_curves`), titled with the steps and the median wall
and CPU time of one seed's training (``budget.json``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from smcspo_gym.benchmark.learned import approach_name
from smcspo_gym.benchmark.score import pareto_front

__all__ = ["plot_approach_curves", "plot_learned"]

#: Classical entries always named in the figure (the rest only where on the front).
NAMED = ("smcspo", "smcspo-ff")


def _bar(ax: Any, x: float, row: dict[str, Any], **style: Any) -> None:
    err = [[row["iqm"] - row["iqm_low"]], [row["iqm_high"] - row["iqm"]]]
    ax.errorbar(x, row["iqm"], yerr=err, capsize=3, **style)


def plot_learned(board: dict[str, Any], path: Path) -> None:
    """Write the learned figure (PNG) of :func:`~smcspo_gym.benchmark.table.leaderboard`'s board.

    Args:
        board: The leaderboard, with ``learned_approaches`` and ``learned_classical``.
        path: The PNG to write (atomically).
    """
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from smcspo_gym import io

    arms = list(board["learned_classical"])
    fig, axes = plt.subplots(1, len(arms), figsize=(6.5 * len(arms), 4.8), dpi=110, squeeze=False)
    for ax, arm in zip(axes[0], arms):
        classical = {
            n: c
            for n, c in board["learned_classical"][arm].items()
            if math.isfinite(c["iqm"]) and math.isfinite(c["activity"])
        }
        front = pareto_front({n: (c["iqm"], c["activity"]) for n, c in classical.items()})
        tied: dict[tuple[float, float], list[str]] = {}
        for name, c in sorted(classical.items()):
            _bar(ax, c["activity"], c, fmt="o", color="0.6", mfc="none", ms=5)
            # entries at the same point to 4 significant figures share one label
            point = (float(f"{c['activity']:.4g}"), float(f"{c['iqm']:.4g}"))
            tied.setdefault(point, []).append(name)
        for (x, y), names in sorted(tied.items()):
            if not any(n in front or n in NAMED for n in names):
                continue
            shown = next((n for n in NAMED if n in names), names[0])
            more = f" (+{len(names) - 1} same)" if len(names) > 1 else ""
            ax.annotate(
                shown + more,
                (x, y),
                fontsize=7,
                color="0.35",
                xytext=(4, -9),
                textcoords="offset points",
            )
        steps = sorted((classical[n]["activity"], classical[n]["iqm"]) for n in front)
        if steps:
            xs, ys = zip(*steps)
            ax.step(xs, ys, where="post", color="0.45", lw=1, ls="--", label="classical front")
        mine = [r for r in board["learned_approaches"] if ", ".join(r["arms"]) == arm]
        for i, r in enumerate(mine):
            if not (math.isfinite(r["iqm"]) and math.isfinite(r["activity"])):
                continue
            label = f"{r['name']} ({len(r['seeds'])} seeds)"
            _bar(ax, r["activity"], r, fmt="D", color=f"C{i}", ms=6, label=label)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("median control activity (torque change per step / torque limit)")
        ax.set_ylabel("IQM score on the arm's cells (0: pd-fd, 100: SMCSPO)")
        ax.set_title(f"{board['protocol']}, {arm}: learned approaches (colour) and classical")
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    with io.atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png", metadata={"Software": None})
    plt.close(fig)


def plot_approach_curves(models: Path, out: Path) -> dict[str, Path]:
    """One training-curve PNG per approach among the kept run folders in ``models``.

    Args:
        models: A folder of run folders (``<approach>-s<seed>``, each with its ``curve.csv``,
            ``episodes.csv``, ``evaluation.json`` and ``budget.json``).
        out: The folder of the PNGs, ``<approach>.png``.

    Returns:
        The PNG of each approach that has a learning curve, by approach name.
    """
    from smcspo_gym.rl.budget import read_budget
    from smcspo_gym.rl.plots import plot_training_curves

    groups: dict[str, list[Path]] = {}
    for run in sorted(p for p in Path(models).iterdir() if (p / "curve.csv").is_file()):
        groups.setdefault(approach_name(run.name), []).append(run)
    Path(out).mkdir(parents=True, exist_ok=True)
    written = {}
    for approach, runs in groups.items():
        budgets = [b for b in (read_budget(r) for r in runs) if b is not None]
        title = f"{approach}: {len(runs)} seeds"
        if budgets:
            steps = int(np.median([b["timesteps"] for b in budgets]))
            wall = float(np.median([b["wall_s"] for b in budgets])) / 60
            cpu = float(np.median([b["cpu_s"] for b in budgets])) / 60
            title += f", {steps} steps, {wall:.1f} min wall and {cpu:.1f} CPU-min per seed"
        path = Path(out) / f"{approach}.png"
        if plot_training_curves([str(r) for r in runs], str(path), title) is not None:
            written[approach] = path
    return written
