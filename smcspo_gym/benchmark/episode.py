"""One episode of the protocol: its cell, and the row it becomes (what a worker runs).

:func:`run_episode_row` builds the env and the agent as ``smcspo-eval`` and the sweeps do
(:func:`smcspo_gym.evaluation.run.build_agent`; a trained policy through its registered loader),
gives the env the cell's reference at reset (its ``trajectory`` option), runs the one episode
loop :func:`smcspo_gym.episodes.run_episode` and measures it with the one metrics definition
:func:`smcspo_gym.episodes.summarise` (the error sampled ``"before"`` each torque, over the
protocol's window). The row's metrics are :class:`~smcspo_gym.episodes.Summary`'s fields, plus
two derived from them and the arm's data:

- ``activity``: the control activity normalized by the torque limits,
  ``sqrt(sum_j (rms_torque_step_j / limit_j)^2)`` (``Summary.rms_torque_step``);
- ``saturation_share``: the share of control steps with the torque at a limit on some joint.

An episode has failed (``failure`` says why, else ``null``) if:

- the agent or the env raised (a non-finite torque is refused by the env: ``non-finite torque``);
- it ended early: a joint or velocity limit was hit, or the state diverged (``limit: ...``);
- its largest joint error exceeds the protocol's ``divergence_rad`` (``diverged: ...``);
- its torque was at a limit for more than the protocol's ``saturation_share`` of the steps
  (``saturated: ...``);
- a metric is not finite (``non-finite metrics``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["EpisodeCell", "cell_id", "failed_episode_row", "run_episode_row"]


def cell_id(env_id: str, reference: str, condition: str, seed: int) -> str:
    """The id of an episode in its entry: ``env/reference/condition/seed``."""
    return f"{env_id}/{reference}/{condition}/{int(seed)}"


@dataclass(frozen=True)
class EpisodeCell:
    """One episode of a protocol, as plain data (it is sent to the workers).

    Attributes:
        key: :func:`cell_id`.
        protocol: The protocol's name (``track-v1``).
        quick: Whether it is the quick subset.
        agent: The agent spec.
        env_id, reference, condition, seed: The cell and the seed.
        episode_seconds: The episode's length, s (the backends' timeout reads it).
    """

    key: str
    protocol: str
    quick: bool
    agent: str
    env_id: str
    reference: str
    condition: str
    seed: int
    episode_seconds: float

    def head(self) -> dict[str, Any]:
        """The row's identifying fields (the backends' failed rows carry them)."""
        return {
            "key": self.key,
            "arm": self.env_id,
            "reference": self.reference,
            "condition": self.condition,
            "seed": self.seed,
        }


def failed_episode_row(cell: EpisodeCell, reason: str, wall: float, cpu: float) -> dict[str, Any]:
    """The row of an episode that did not finish: its reason, no metrics."""
    return {
        **cell.head(),
        "failure": " ".join(reason.split()) or "failed",
        "metrics": None,
        "wall_seconds": round(wall, 3),
        "cpu_seconds": round(cpu, 3),
    }


def _build(cell: EpisodeCell) -> tuple[Any, Any]:
    """The env and the agent of ``cell``, as ``smcspo-eval`` builds them."""
    import gymnasium as gym

    from smcspo_gym.benchmark.track_v1 import protocol
    from smcspo_gym.evaluation.records import Condition, Run
    from smcspo_gym.evaluation.run import build_agent
    from smcspo_gym.sweep.agent_specs import resolve_agent

    proto = protocol(cell.protocol, cell.quick)
    options = proto.env_options(cell.env_id, cell.condition)
    agent = resolve_agent(cell.agent)
    spec = agent.eval_spec
    if spec.kind in ("residual", "rl"):
        assert spec.loader is not None and spec.path is not None
        return spec.loader.load(spec.path, cell.env_id, options)
    env = gym.make(f"smcspo_gym:{cell.env_id}", **options, velocity_sensor=agent.velocity_sensor)
    nominal = proto.arm(cell.env_id).nominal if spec.classical else None
    try:
        return build_agent(Run(Condition.of(cell.env_id, options), spec, nominal), env)
    except BaseException:
        env.close()
        raise


def _set_reference(cell: EpisodeCell, env: Any) -> None:
    """Give ``env`` the cell's reference (its ``trajectory`` option, kept over later resets)."""
    from smcspo_gym.benchmark.references import draw_reference
    from smcspo_gym.benchmark.track_v1 import protocol

    base = env.unwrapped
    start = np.asarray(base.spec_robot.reference()(0.0)[0], float)
    proto = protocol(cell.protocol, cell.quick)
    ref = draw_reference(
        proto, cell.env_id, cell.reference, cell.seed, start, base.sim.lower, base.sim.upper
    )
    if ref is not None:
        env.reset(seed=cell.seed, options={"trajectory": ref})


def _metrics(summary: Any, trace: Any, limits: np.ndarray) -> dict[str, Any]:
    """The row's metrics from the summary of one episode."""
    torque = np.abs(np.asarray(trace.torque, float))
    at_limit = np.any(torque >= limits * (1.0 - 1e-12), axis=1) if len(torque) else np.zeros(0)
    step = np.asarray(summary.rms_torque_step, float)
    return {
        "error_norm_rms": float(summary.error_norm_rms),
        "max_error": float(np.max(summary.max_error)),
        "rms_error": [float(x) for x in summary.rms_error],
        "max_error_joints": [float(x) for x in summary.max_error],
        "torque_norm_rms": float(summary.torque_norm_rms),
        "torque_step_norm_rms": float(summary.torque_step_norm_rms),
        "activity": float(np.sqrt(np.sum((step / limits) ** 2))),
        "saturation_share": float(np.mean(at_limit)) if len(at_limit) else 0.0,
        "steps": int(trace.steps),
        "samples": int(summary.samples),
    }


def _finite(metrics: dict[str, Any]) -> bool:
    values = [v for v in metrics.values() if isinstance(v, float)]
    values += [x for v in metrics.values() if isinstance(v, list) for x in v]
    return all(math.isfinite(v) for v in values)


def _failure(metrics: dict[str, Any], trace: Any, cell: EpisodeCell) -> str | None:
    """Why the episode failed, by the module docstring's rules, or ``None``."""
    from smcspo_gym.benchmark.track_v1 import protocol

    proto = protocol(cell.protocol, cell.quick)
    if trace.failure:
        return f"limit: {trace.failure}"
    if not _finite(metrics):
        return "non-finite metrics"
    if metrics["max_error"] > proto.divergence_rad:
        return f"diverged: joint error {metrics['max_error']:.4g} rad > {proto.divergence_rad:g}"
    if metrics["saturation_share"] > proto.saturation_share:
        return (
            f"saturated: torque at a limit in {metrics['saturation_share']:.1%} of the steps "
            f"> {proto.saturation_share:.0%}"
        )
    return None


def run_episode_row(cell: EpisodeCell) -> dict[str, Any]:
    """Run one episode of ``cell`` and return its row (never raises for the agent's faults)."""
    from smcspo_gym.benchmark.track_v1 import protocol
    from smcspo_gym.episodes import run_episode, summarise
    from smcspo_gym.sim.simulator import quiet_stdout

    wall, cpu = time.perf_counter(), time.process_time()
    env = None
    try:
        with quiet_stdout():
            env, predictor = _build(cell)
            _set_reference(cell, env)
        trace = run_episode(env, predictor, cell.seed)
        window = protocol(cell.protocol, cell.quick).window_start
        summary = summarise([trace], window, samples="before")
        limits = np.asarray(env.unwrapped.torque_limit, float)
    except Exception as exc:  # the episode failed; the run goes on
        text = f"{type(exc).__name__}: {exc}"
        reason = "non-finite torque: " + text if "must be finite" in text else "error: " + text
        return failed_episode_row(
            cell, reason, time.perf_counter() - wall, time.process_time() - cpu
        )
    finally:
        if env is not None:
            try:
                env.close()
            except Exception:  # a failing close must not lose the row
                pass
    metrics = _metrics(summary, trace, limits)
    failure = _failure(metrics, trace, cell)
    if not _finite(metrics):  # an episode that ended before the window, or a NaN
        metrics = None
    return {
        **cell.head(),
        "failure": failure,
        "metrics": metrics,
        "wall_seconds": round(time.perf_counter() - wall, 3),
        "cpu_seconds": round(time.process_time() - cpu, 3),
    }
