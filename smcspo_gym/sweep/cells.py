"""One cell of a sweep (an env, its options, an agent and a seed), its key and its row.

:func:`run_cell` is what a worker runs, whole: it makes the env and the agent as
``smcspo-eval`` does (:func:`smcspo_gym.evaluation.run.build_agent`, or a factory), runs one
episode with the one episode loop :func:`smcspo_gym.episodes.run_episode`, and measures it with
the one metrics definition :func:`smcspo_gym.episodes.summarise` (the error sampled ``"before"``
each torque, as ``smcspo-eval``). Nothing but the cell goes in and the row comes out: no
per-step traffic, and no PyBullet client crosses a process (they do not pickle).

An episode that raises is a row with ``status="failed"`` and its error; the sweep goes on.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from typing import Any

from smcspo_gym.episodes import metric

__all__ = [
    "METRICS",
    "ROW_METRICS",
    "Cell",
    "cell_key",
    "failed_row",
    "metric_columns",
    "run_cell",
]

#: The metrics a row holds, by their names in :data:`smcspo_gym.episodes.METRICS` (which says
#: what each is, its unit and whether it is per joint), in the order of the columns.
ROW_METRICS = (
    "rms_error",
    "error_norm_rms",
    "max_error",
    "rms_torque",
    "torque_norm_rms",
    "rms_torque_step",
    "torque_step_norm_rms",
)
#: The metrics of a row: ``(column, Summary field, per joint)``, from the one table. Per-joint
#: columns end in ``_j1``, ``_j2``, ... (the paper's joint numbers).
METRICS: tuple[tuple[str, str, bool], ...] = tuple(
    (name, name, metric(name).per_joint) for name in ROW_METRICS
)


def metric_columns(joints: int) -> list[str]:
    """The metric columns of a table whose envs have at most ``joints`` joints."""
    columns: list[str] = []
    for name, _, each in METRICS:
        if each:
            columns += [f"{name}_j{j + 1}" for j in range(joints)]
        else:
            columns.append(name)
    return columns


def cell_key(
    version: str,
    env_id: str,
    env_options: dict[str, Any],
    agent: str,
    nominal: str | None,
    seed: int,
    window_start: float,
    model: str | None = None,
) -> str:
    """A cell's key: a hash of its full spec.

    The package version, the env id, every resolved env option (``EnvOptions.as_kwargs``, the
    defaults filled in, the agent's sensing included), the agent spec, its nominal model, the
    seed and the metrics window. Two cells that would run the same episode have the same key;
    ``payload_kg=0`` and ``payload_kg=0.0`` are one cell.

    Args:
        version: The package version.
        env_id: The env id.
        env_options: The resolved env options.
        agent: The agent spec as written.
        nominal: The classical agent's nominal model, else ``None``.
        seed: The reset seed.
        window_start: Start of the metrics window, s.
        model: For a trained agent (``residual:PATH``, ``rl:PATH``), the content hash of its
            files (:func:`smcspo_gym.sweep.agent_specs.model_digest`): a model retrained at the
            same path is a new cell. ``None`` for the others (their keys do not change).
    """
    doc = {
        "version": version,
        "env": env_id,
        "options": env_options,
        "agent": agent,
        "nominal": nominal,
        "seed": seed,
        "window_start": window_start,
    }
    if model is not None:
        doc["model"] = model
    text = json.dumps(doc, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:20]


@dataclass(frozen=True)
class Cell:
    """One episode of a sweep, as plain data (it is sent to the workers).

    Attributes:
        key: :func:`cell_key`.
        env_id: The env id (``smcspo_gym.ENV_IDS``).
        agent: The agent spec as written.
        nominal: The classical agent's nominal model, ``None`` for others.
        options: The env options of the cell (grid values and fixed options), as given.
        seed: The reset seed.
        window_start: Start of the metrics window, s.
        columns: The condition columns of its row (values as JSON text).
        episode_seconds: The episode's simulated length, s (resolved; it sets the default
            episode timeout of :mod:`smcspo_gym.sweep.backends`).
    """

    key: str
    env_id: str
    agent: str
    nominal: str | None
    options: dict[str, Any]
    seed: int
    window_start: float
    columns: dict[str, str] = field(default_factory=dict)
    episode_seconds: float = 8.0

    def head(self) -> dict[str, Any]:
        """The row's identifying columns."""
        return {
            "key": self.key,
            "env": self.env_id,
            "agent": self.agent,
            "nominal": self.nominal or "",
            **self.columns,
            "seed": self.seed,
        }


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def failed_row(cell: Cell, error: str, wall_seconds: float) -> dict[str, Any]:
    """The row of a cell that did not finish: its error, no metrics."""
    return {
        **cell.head(),
        "status": "failed",
        "error": _one_line(error) or "failed",
        "termination": "",
        "steps": "",
        "wall_seconds": round(wall_seconds, 3),
    }


def _build(cell: Cell) -> tuple[Any, Any]:
    """The cell's env and agent, made in this process, as ``smcspo-eval`` builds them."""
    import gymnasium as gym

    from smcspo_gym.evaluation.records import Condition, Run
    from smcspo_gym.evaluation.run import build_agent
    from smcspo_gym.sweep.agent_specs import resolve_agent

    agent = resolve_agent(cell.agent)
    run = Run(Condition.of(cell.env_id, cell.options), agent.eval_spec, cell.nominal)
    env = None
    if agent.factory:  # the qualified id registers the envs in any worker
        env = gym.make(
            f"smcspo_gym:{cell.env_id}", **cell.options, velocity_sensor=agent.velocity_sensor
        )
    try:
        return build_agent(run, env)
    except BaseException:
        if env is not None:
            env.close()
        raise


def run_cell(cell: Cell) -> dict[str, Any]:
    """Run one cell's episode and return its row (``status`` ``ok`` or ``failed``)."""
    from smcspo_gym.episodes import run_episode, summarise
    from smcspo_gym.sim.simulator import quiet_stdout

    start = time.perf_counter()
    env = None
    try:
        with quiet_stdout():
            env, predictor = _build(cell)
        trace = run_episode(env, predictor, cell.seed)
        summary = summarise([trace], cell.window_start, samples="before")
    except Exception as exc:  # recorded as a failed row; the sweep goes on
        return failed_row(cell, f"{type(exc).__name__}: {exc}", time.perf_counter() - start)
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:  # a failing close must not lose the row
                pass
    row: dict[str, Any] = {
        **cell.head(),
        "status": "ok",
        "error": "",
        "termination": _one_line(trace.failure or ""),
        "steps": trace.steps,
    }
    row.update(summary.columns(ROW_METRICS))
    row["wall_seconds"] = round(time.perf_counter() - start, 3)
    return row
