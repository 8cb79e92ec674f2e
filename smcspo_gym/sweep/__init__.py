"""Sweeps: agents x conditions x seeds, one episode per cell, resumable, local or on Ray.

:func:`run_sweep` is what ``smcspo-sweep`` (:mod:`smcspo_gym.cli.sweep`) calls:

1. :meth:`~smcspo_gym.sweep.grid.SweepSpec.cells` validates every value and lists the cells,
   each keyed by a hash of its full spec (:func:`~smcspo_gym.sweep.cells.cell_key`);
2. the folder's ``sweep.json`` is written, or checked against the spec
   (:mod:`~smcspo_gym.sweep.store`), and the cells ``episodes.csv`` already holds are skipped;
3. a backend (:mod:`~smcspo_gym.sweep.backends`) runs the others, whole episodes per task, each
   through :func:`smcspo_gym.episodes.run_episode` and :func:`~smcspo_gym.episodes.summarise`
   (:func:`~smcspo_gym.sweep.cells.run_cell`); the parent appends each row as it arrives;
4. ``summary.csv`` and, with two or more grid axes, ``heatmap.png``
   (:mod:`~smcspo_gym.sweep.report`) are written atomically from every row.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smcspo_gym.sweep.cells import Cell, metric_columns, run_cell
from smcspo_gym.sweep.grid import SweepSpec, robot_of, value_text

__all__ = ["Cell", "SweepResult", "SweepSpec", "columns_of", "run_cell", "run_sweep"]

SUMMARY = "summary.csv"
HEATMAP = "heatmap.png"


def _joints(spec: SweepSpec) -> int:
    return max(robot_of(env_id).n_joints for env_id in spec.envs)


def columns_of(spec: SweepSpec) -> tuple[list[str], list[str], list[str]]:
    """``(episodes.csv columns, summary group columns, metric columns)`` of a sweep."""
    group = ["env", "agent", "nominal", *spec.condition_columns]
    metrics = metric_columns(_joints(spec))
    columns = [
        "key",
        *group,
        "seed",
        "status",
        "error",
        "termination",
        "steps",
        *metrics,
        "wall_seconds",
    ]
    return columns, group, metrics


@dataclass
class SweepResult:
    """What a sweep run did.

    Attributes:
        rows: Every row of ``episodes.csv`` (earlier runs' too), as text.
        new: Rows this run computed.
        skipped: Cells that were already recorded.
        files: Files written (summary, heatmap).
    """

    rows: list[dict[str, str]]
    new: int
    skipped: int
    files: list[Path] = field(default_factory=list)
    #: Why no heatmap was drawn although figures were asked for ("" if one was, or none asked).
    heatmap_skipped: str = ""

    @property
    def failed(self) -> int:
        """Rows whose episode failed."""
        return sum(row["status"] != "ok" for row in self.rows)


def check_heatmap(
    spec: SweepSpec, heatmap: tuple[str, str] | None, baseline: str | None
) -> tuple[tuple[str, str] | None, str]:
    """The heatmap's axes and baseline agent, checked against the spec.

    Without ``heatmap``, the first two grid axes (none with fewer); without ``baseline``,
    ``smcspo`` if it is swept, else the first agent.

    Raises:
        ValueError: For an axis that is not a grid axis, twice the same axis, or a baseline
            that is not one of the agents.
    """
    agents = [a.strip() for a in spec.agents]
    if baseline is None:
        baseline = "smcspo" if "smcspo" in agents else agents[0]
    elif baseline not in agents:
        raise ValueError(f"--baseline {baseline!r} is not one of the agents: {', '.join(agents)}")
    if heatmap is None:
        return (tuple(spec.axes[:2]) if len(spec.axes) >= 2 else None), baseline  # type: ignore[return-value]
    if len(heatmap) != 2 or heatmap[0] == heatmap[1]:
        raise ValueError(f"--heatmap takes two different grid axes X,Y, got {list(heatmap)}")
    for axis in heatmap:
        if axis not in spec.axes:
            axes = ", ".join(spec.axes) or "none"
            raise ValueError(f"--heatmap axis {axis!r} is not a grid axis; grid axes: {axes}")
    return (heatmap[0], heatmap[1]), baseline


def run_sweep(
    spec: SweepSpec,
    out: Path,
    *,
    backend: Any = None,
    heatmap: tuple[str, str] | None = None,
    baseline: str | None = None,
    figures: bool = True,
    progress: bool = False,
    on_start: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run the cells of ``spec`` that ``out/episodes.csv`` does not hold yet.

    Args:
        spec: The sweep.
        out: Its folder (created if missing).
        backend: A backend of :mod:`smcspo_gym.sweep.backends` (default: local, one worker a core).
        heatmap: Two grid axes for the heatmap (see :func:`check_heatmap`).
        baseline: The heatmap's reference agent.
        figures: Draw the heatmap.
        progress: A tqdm bar on stderr: done, failed, remaining and the ETA.
        on_start: Called with ``(cells to run, cells already recorded)`` before any episode.

    Raises:
        ValueError: For a bad spec value, heatmap or baseline (before any work), or a folder
            that holds another sweep.
    """
    from tqdm import tqdm

    from smcspo_gym.sweep import report, store
    from smcspo_gym.sweep.backends import LocalBackend

    cells: Sequence[Cell] = spec.cells()
    axes, baseline = check_heatmap(spec, heatmap, baseline)
    columns, group, metrics = columns_of(spec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store.check_spec(out, spec.to_json())
    log = store.EpisodeLog(out, columns)
    known = log.keys
    todo = [c for c in dict((c.key, c) for c in cells).values() if c.key not in known]
    skipped = len(cells) - len(todo)
    if on_start is not None:
        on_start(len(todo), skipped)
    backend = backend or LocalBackend()
    failed = sum(row["status"] != "ok" for row in log.rows)
    with tqdm(
        total=len(cells),
        initial=skipped,
        disable=not progress,
        unit="episode",
        desc="smcspo-sweep",
        dynamic_ncols=True,
    ) as bar:
        new = 0

        def on_row(row: dict[str, Any]) -> None:
            nonlocal new, failed
            if row["key"] in known:  # never a row twice
                return
            known.add(row["key"])
            log.append(row)
            new += 1
            failed += row["status"] != "ok"
            bar.set_postfix(done=skipped + new, failed=failed, left=len(todo) - new, refresh=False)
            bar.update()

        bar.set_postfix(done=skipped, failed=failed, left=len(todo), refresh=False)
        if todo:
            backend.run(todo, on_row)
    result = SweepResult(rows=list(log.rows), new=new, skipped=skipped)
    result.files.append(report.write_summary(out / SUMMARY, log.rows, group, metrics))
    if figures:
        _draw_heatmap(result, spec, out, axes, baseline)
    return result


def _draw_heatmap(
    result: SweepResult, spec: SweepSpec, out: Path, axes: tuple[str, str] | None, baseline: str
) -> None:
    """Draw ``heatmap.png`` into ``out``, or say in ``result.heatmap_skipped`` why there is none."""
    from smcspo_gym.sweep import report

    if axes is None:
        swept = ", ".join(spec.axes) or "none"
        result.heatmap_skipped = (
            f"it needs two grid axes (X by Y) and this sweep has {len(spec.axes)} ({swept}); "
            "summary.csv holds every condition"
        )
        return
    agents = [a.strip() for a in spec.agents]
    if all(a == baseline for a in agents):
        result.heatmap_skipped = (
            f"it shows each agent's error over {baseline}'s, and {baseline} is the only agent "
            "of this sweep; summary.csv holds every condition"
        )
        return
    values = {name: [value_text(v) for v in vals] for name, vals in spec.grid}
    result.files.append(
        report.heatmap(
            out / HEATMAP,
            result.rows,
            envs=list(spec.envs),
            agents=agents,
            baseline=baseline,
            axes=axes,
            axis_values=values,
        )
    )
