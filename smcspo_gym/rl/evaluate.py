"""Evaluation of trained policies against SMCSPO on the robot's own and held-out references.

Used by :mod:`smcspo_gym.rl.train` at the end of every run (``evaluation.json``) and for its
learning curve (:mod:`smcspo_gym.rl.callbacks`). It takes what it needs explicitly (env id,
options, seed, references, models) and runs every episode through the one episode loop and
metrics of :mod:`smcspo_gym.episodes`, as ``smcspo-eval`` does.

The references (:func:`evaluation_references`):

- ``paper``: the robot's own default reference (``RobotSpec.reference``): eq. (57) with
  ``A = 0.34`` rad and ``T = 4`` s on the PUMA 560, eq. (52) on the SCARA; no payload;
- ``held-out-1`` .. ``held-out-5``: the eq. (57) shape ``q0 + A_j (1 - cos(2 pi t / T))`` from
  the start pose of the robot's reference, with per-joint amplitudes, one period and a payload
  drawn from the run's training ranges (which are the robot's own, see
  :mod:`smcspo_gym.rl.config`) by a generator seeded with :data:`EVAL_SEED`, which no training
  run uses (training draws come from the envs' ``np_random``, seeded by the run's seed).

The classical baselines beside SMCSPO alone (``smcspo``): ``smcspo_ff``, SMCSPO plus a Coulomb
feedforward whose levels are identified once, from one calibration episode on the ``paper``
reference (seed :data:`~smcspo_gym.evaluation.calibration.CALIBRATION_SEED`), and applied
unchanged on every reference, as a classical engineer would; and ``smcspo_ff_oracle``, the same
feedforward with the plant's true levels, an oracle (the upper reference, not a rival). See
:mod:`smcspo_gym.evaluation.calibration`.

Metrics, over every control step of one deterministic episode per reference
(:func:`smcspo_gym.episodes.summarise` with ``samples="after"``: the error is sampled at the
state each torque led to, window from 0 s), under the names of the one table
:data:`smcspo_gym.episodes.METRICS`: ``error_norm_rms = sqrt(mean_t sum_j (q_j - q_ref_j)^2)``
(rad, true ``q``), ``torque_norm_rms = sqrt(mean_t sum_j u_j^2)`` (N*m, the torque applied) and
the control activity ``torque_step_norm_rms = sqrt(mean_t sum_j (u_j(t) - u_j(t - dt))^2)``
(N*m per control step, the first step's change counted as 0), with their per-joint RMS
(``rms_error_per_joint``, ``rms_torque_per_joint``, ``rms_torque_step_per_joint``). The same
three norms are also written under their earlier keys ``rms_error``, ``rms_torque`` and
``rms_torque_step`` (:data:`LEGACY_NORMS`), which this module's tables still read. A set pools
its references' steps. A metric that is not finite (an episode whose state became non-finite)
is written as ``null``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.episodes import METRICS, run_episode, summarise
from smcspo_gym.rl.config import robot_spec
from smcspo_gym.rl.plots import plot_training_curve, plot_training_curves
from smcspo_gym.rl.policies import wrap_env
from smcspo_gym.rl.run_dir import CURVE_NAME, EPISODES_NAME, EVALUATION_NAME, read_csv

# The names the old path smcspo_gym.rl_evaluation (an alias of this module) had.
__all__ = [
    "CURVE_NAME",
    "EPISODES_NAME",
    "EVALUATION_NAME",
    "EVAL_SEED",
    "LEGACY_NORMS",
    "Reference",
    "evaluate_run",
    "evaluation_references",
    "plot_training_curve",
    "plot_training_curves",
    "policy_metrics",
    "read_csv",
    "robot_reference",
    "start_pose",
    "summary_table",
    "wrap_env",
]

#: Seed of the held-out evaluation references' generator; no training run draws from it.
EVAL_SEED = 20_240_917

#: evaluation.json's first keys of the norms, kept for the parsers of earlier versions: each
#: old key (left) is the metric of :data:`smcspo_gym.episodes.METRICS` on the right, which is
#: written beside it under its one name. (``rms_torque_step`` in results.json and the sweep is
#: per joint: here it is ``rms_torque_step_per_joint``.)
LEGACY_NORMS = {
    "rms_error": "error_norm_rms",
    "rms_torque": "torque_norm_rms",
    "rms_torque_step": "torque_step_norm_rms",
}
#: The per-joint metrics an episode's entry lists, as ``NAME_per_joint``.
PER_JOINT = ("rms_error", "rms_torque", "rms_torque_step")


def start_pose(env_id: str, env_kwargs: dict[str, Any]) -> np.ndarray:
    """The start pose of the env's default (the paper's) reference."""
    env = gym.make(env_id, **{k: v for k, v in env_kwargs.items() if k != "trajectory"})
    try:
        return np.asarray(env.unwrapped.trajectory(0.0)[0], dtype=float)
    finally:
        env.close()


@dataclass(frozen=True)
class Reference:
    """One evaluation reference.

    Attributes:
        name: ``"paper"`` or ``"held-out-<i>"``.
        amplitude: Per-joint amplitude, rad (of the robot's reference, if it is a harmonic).
        period: Period, s (likewise).
        payload_kg: Payload, kg.
        shape: ``"eq. (57)"`` (``q0 + A (1 - cos(2 pi t / T))`` from the start pose) or
            ``"robot default"`` (the env's own reference, e.g. eq. (52) on the SCARA).
    """

    name: str
    amplitude: tuple[float, ...] | None
    period: float | None
    payload_kg: float
    shape: str = "eq. (57)"

    def trajectory(self, start: np.ndarray) -> trajectories.Harmonic | None:
        """The reference from ``start``; ``None`` for the env's own default reference."""
        if self.shape == "robot default":
            return None
        assert self.amplitude is not None and self.period is not None
        a = np.asarray(self.amplitude)
        return trajectories.Harmonic(start + a, a, 2.0 * math.pi / self.period, -math.pi / 2)


def robot_reference(env_id: str, n_joints: int) -> Reference:
    """The ``paper`` reference: the env's own default reference, described by its numbers."""
    ref = robot_spec(env_id).reference()
    amplitude: tuple[float, ...] | None = None
    period: float | None = None
    if isinstance(ref, trajectories.Harmonic):
        amplitude = tuple(
            float(a) for a in np.broadcast_to(np.asarray(ref.amplitude, float), (n_joints,))
        )
        period = 2.0 * math.pi / float(np.max(np.asarray(ref.omega, float)))
    return Reference("paper", amplitude, period, 0.0, shape="robot default")


def evaluation_references(
    paper: Reference,
    n_joints: int,
    amplitude_range: tuple[float, float],
    period_range: tuple[float, float],
    payload_range: tuple[float, float],
    count: int = 5,
) -> list[Reference]:
    """``paper`` and ``count`` held-out references (see the module docstring)."""
    refs = [paper]
    rng = np.random.default_rng(EVAL_SEED)
    for i in range(count):
        amplitude = tuple(float(a) for a in rng.uniform(*amplitude_range, size=n_joints))
        period = float(rng.uniform(*period_range))
        payload = float(rng.uniform(*payload_range))
        refs.append(Reference(f"held-out-{i + 1}", amplitude, period, payload))
    return refs


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def policy_metrics(
    env_id: str,
    env_kwargs: dict[str, Any],
    ref: Reference,
    start: np.ndarray,
    seed: int,
    model: Any = None,
    residual: dict[str, Any] | None = None,
    feedforward: str | np.ndarray | None = None,
) -> dict[str, Any]:
    """Metrics of one deterministic episode of an agent on one reference.

    Args:
        env_id: The env.
        env_kwargs: Its options (``--set``).
        ref: The reference.
        start: The start pose of the references.
        seed: The episode's reset seed.
        model: An SB3 model (or any ``PolicyPredictor``); ``None`` for SMCSPO alone.
        residual: The ResidualAction settings ``model`` needs, or None for pure RL.
        feedforward: With ``model=None``: SMCSPO plus a Coulomb feedforward with these levels
            (shape (n, 2)), or ``"oracle"`` for the plant's true ones; ``None``: SMCSPO alone.
    """
    kwargs = dict(env_kwargs) | {"payload_kg": ref.payload_kg}
    trajectory = ref.trajectory(start)
    if trajectory is not None:
        kwargs["trajectory"] = trajectory
    env = gym.make(env_id, **kwargs)
    episode_steps = env.unwrapped.max_episode_steps
    try:
        if model is None and feedforward is None:
            from agents import SMCSPO

            predictor: Any = SMCSPO.from_env(env)
        elif model is None:
            from smcspo_gym.evaluation.calibration import feedforward_agent

            if isinstance(feedforward, str):
                if feedforward != "oracle":
                    raise ValueError(f"feedforward must be levels or 'oracle', got {feedforward!r}")
                predictor = feedforward_agent("smcspo-ff-oracle", env)
            else:
                predictor = feedforward_agent("smcspo-ff", env, levels=feedforward)
        else:
            env = wrap_env(env, residual)
            predictor = model
        trace = run_episode(env, predictor, seed)
    finally:
        env.close()
    s = summarise([trace], 0.0, samples="after")
    norms = {k: _finite(v) for k, v in s.norms().items()}
    joints = {k: [_finite(v) for v in vs] for k, vs in s.per_joint(PER_JOINT).items()}
    return {
        **{old: norms[new] for old, new in LEGACY_NORMS.items()},
        **{f"{name}_per_joint": values for name, values in joints.items()},
        "max_abs_error": _finite(float(np.max(s.max_error))),
        "steps": trace.steps,
        "completed": trace.steps == episode_steps and trace.failure is None,
        "failure": trace.failure,
        **norms,  # the one names of episodes.METRICS: error_norm_rms, torque_norm_rms, ...
    }


def _pooled(per_ref: list[dict[str, Any]]) -> dict[str, Any]:
    """RMS over all control steps of several references, from each one's RMS and step count.

    ``sqrt(sum_r n_r rms_r^2 / sum_r n_r)``: the RMS of :func:`smcspo_gym.episodes.norm_rms`
    over the pooled samples.
    """
    steps = np.array([m["steps"] for m in per_ref], dtype=float)
    pooled: dict[str, Any] = {}
    for key in ("rms_error", "rms_torque"):  # the old keys, as before (see LEGACY_NORMS)
        values = np.array([math.nan if m[key] is None else m[key] for m in per_ref])
        pooled[key] = _finite(float(np.sqrt(np.sum(values**2 * steps) / np.sum(steps))))
    pooled["completed"] = all(m["completed"] for m in per_ref)
    pooled["failures"] = [m["failure"] for m in per_ref if m.get("failure")]
    # The control activity (added later: after the older keys, so they keep their order).
    if all("rms_torque_step" in m for m in per_ref):
        values = np.array(
            [math.nan if m["rms_torque_step"] is None else m["rms_torque_step"] for m in per_ref]
        )
        pooled["rms_torque_step"] = _finite(
            float(np.sqrt(np.sum(values**2 * steps) / np.sum(steps)))
        )
        joints = np.array(
            [
                [math.nan if v is None else v for v in m["rms_torque_step_per_joint"]]
                for m in per_ref
            ]
        )
        pooled["rms_torque_step_per_joint"] = [
            _finite(float(v))
            for v in np.sqrt(np.sum(joints**2 * steps[:, None], axis=0) / np.sum(steps))
        ]
    for old, new in LEGACY_NORMS.items():  # the one names, the same numbers
        if old in pooled:
            pooled[new] = pooled[old]
    return pooled


def _comparison(
    results: dict[str, dict[str, Any]], policy: str, base_name: str = "smcspo"
) -> dict[str, Any] | None:
    if results.get(policy) is None or results.get(base_name) is None:
        return None
    base, pol = results[base_name], results[policy]
    if None in (base["rms_error"], base["rms_torque"], pol["rms_error"], pol["rms_torque"]):
        return {"error_reduction": None, "torque_increase": None}
    if not (base["completed"] and pol["completed"]):  # a run cut short is no win and no baseline
        return {"error_reduction": None, "torque_increase": None}
    return {
        "error_reduction": 1.0 - pol["rms_error"] / base["rms_error"],
        "torque_increase": pol["rms_torque"] / base["rms_torque"] - 1.0,
    }


def _set_summary(
    per_ref: dict[str, dict[str, Any]], members: Sequence[Reference]
) -> dict[str, Any]:
    """One set's agents pooled over its references, and the comparisons between them."""
    summary: dict[str, Any] = {}
    for name in ("smcspo", "smcspo_ff", "smcspo_ff_oracle", "residual", "pure_rl"):
        rows = [per_ref[r.name].get(name) for r in members]
        summary[name] = None if any(r is None for r in rows) else _pooled(rows)
    summary["residual_vs_smcspo"] = _comparison(summary, "residual")
    summary["pure_rl_vs_smcspo"] = _comparison(summary, "pure_rl")
    summary["smcspo_ff_vs_smcspo"] = _comparison(summary, "smcspo_ff")
    summary["smcspo_ff_oracle_vs_smcspo"] = _comparison(summary, "smcspo_ff_oracle")
    summary["residual_vs_smcspo_ff"] = _comparison(summary, "residual", "smcspo_ff")
    return summary


def _calibrate(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``smcspo_ff``'s levels from one calibration episode on the paper reference, and the true.

    The calibration episode runs the env's default length (its reference must reverse every
    joint, whatever the run's ``episode_seconds``), with the run's other options, no payload.
    """
    from smcspo_gym.evaluation.calibration import identify_coulomb

    drop = ("trajectory", "episode_seconds")
    kwargs = {k: v for k, v in env_kwargs.items() if k not in drop} | {"payload_kg": 0.0}
    env = gym.make(env_id, **kwargs)
    try:
        found = identify_coulomb(env)
        true = np.array(env.unwrapped.coulomb, dtype=float)
    finally:
        env.close()
    return {
        "reference": "paper",
        "seed": found.seed,
        "smcspo_ff_levels": found.levels.tolist(),
        "smcspo_ff_jump": found.jump.tolist(),
        "oracle_levels": true.tolist(),
        "oracle_jump": (true[:, 0] - true[:, 1]).tolist(),
        "units": "N*m, link side, (Tc+, Tc-) per joint; jump = Tc+ - Tc-",
    }


def evaluate_run(
    env_id: str,
    env_kwargs: dict[str, Any],
    seed: int,
    references: Sequence[Reference],
    model: Any,
    residual: dict[str, Any] | None,
    pure_rl_model: Any | None = None,
) -> dict[str, Any]:
    """Compare the policy, SMCSPO alone, SMCSPO with feedforward, and pure RL on the references.

    Each agent runs one deterministic episode (seeded with ``seed``) per reference. The first
    reference makes the ``paper`` set, the others the ``held_out`` set, whose figures pool their
    episodes. ``error_reduction = 1 - rms_error / SMCSPO's`` and
    ``torque_increase = rms_torque / SMCSPO's - 1``; ``residual_vs_smcspo_ff`` compares the
    policy with ``smcspo_ff`` in the same way; both are ``null`` when either agent's episodes of
    the set did not all run to the end (a run cut short is neither a win nor a baseline; its
    ``failures`` say why). ``smcspo_ff``'s levels are identified once, on a
    calibration episode of the ``paper`` reference (no payload), and written under
    ``calibration`` with the oracle's.

    Args:
        env_id: The env.
        env_kwargs: Its options.
        seed: The episodes' reset seed.
        references: :func:`evaluation_references`.
        model: The trained policy: residual if ``residual`` is given, else pure RL.
        residual: The run's ResidualAction settings (None for pure RL).
        pure_rl_model: A pure-RL policy to compare a residual one with, or None.

    Returns:
        The evaluation, JSON-ready.
    """
    start = start_pose(env_id, env_kwargs)
    own = "residual" if residual is not None else "pure_rl"
    agents: dict[str, tuple[Any, dict[str, Any] | None]] = {own: (model, residual)}
    if residual is not None and pure_rl_model is not None:
        agents["pure_rl"] = (pure_rl_model, None)
    calibration = _calibrate(env_id, env_kwargs)
    levels = calibration["smcspo_ff_levels"]
    per_ref: dict[str, dict[str, Any]] = {}
    for ref in references:
        row = {"smcspo": policy_metrics(env_id, env_kwargs, ref, start, seed)}
        row["smcspo_ff"] = policy_metrics(
            env_id, env_kwargs, ref, start, seed, feedforward=np.array(levels)
        )
        row["smcspo_ff_oracle"] = policy_metrics(
            env_id, env_kwargs, ref, start, seed, feedforward="oracle"
        )
        for name, (m, settings) in agents.items():
            row[name] = policy_metrics(env_id, env_kwargs, ref, start, seed, m, settings)
        per_ref[ref.name] = row
    sets = {
        set_name: _set_summary(per_ref, members)
        for set_name, members in (("paper", references[:1]), ("held_out", references[1:]))
    }
    return {
        "env_id": env_id,
        "env_kwargs": dict(env_kwargs),
        "seed": seed,
        "references": [dataclasses.asdict(r) for r in references],
        "calibration": calibration,
        "sets": sets,
        "per_reference": per_ref,
        "notes": (
            "rms_error in rad (norm over joints), rms_torque in N*m; rms_torque_step: RMS torque "
            "change per control step in N*m (norm over joints; 0 at the first step); "
            "one deterministic episode "
            f"per reference; held-out references drawn with seed {EVAL_SEED}; the paper "
            "reference is the robot's own default reference; smcspo_ff: Coulomb feedforward "
            "levels identified once on the paper reference; smcspo_ff_oracle: the plant's true "
            "levels (an oracle, not a rival)"
        ),
        # The one table of metrics (smcspo_gym.episodes.METRICS) and the earlier keys of the norms
        # (the "notes" above keep their words, for the saved runs' equality check).
        "metrics": {m.name: m.describe() for m in METRICS},
        "legacy_keys": dict(LEGACY_NORMS),
    }


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def summary_table(evaluation: dict[str, Any]) -> str:
    """A plain-text table of an evaluation's two sets (``smcspo_ff_oracle`` marked an oracle)."""
    lines = [
        f"{'set':<10}{'agent':<26}{'RMS error (mrad)':>18}{'RMS torque (N*m)':>18}"
        f"{'error vs SMCSPO':>17}{'torque vs SMCSPO':>18}{'RMS du/step (N*m)':>19}"
    ]
    labels = {"smcspo_ff_oracle": "smcspo_ff_oracle (oracle)"}
    for set_name, summary in evaluation["sets"].items():
        base = summary["smcspo"]
        for name in ("smcspo", "smcspo_ff", "smcspo_ff_oracle", "residual", "pure_rl"):
            m = summary.get(name)
            if m is None:
                continue
            lines.append(_table_line(set_name, labels.get(name, name), m, base))
    return "\n".join(lines)


def _ended_early(metrics: dict[str, Any]) -> str:
    """Why an agent's episodes of a set did not all run to the end (``""`` if they did)."""
    if metrics["completed"]:
        return ""
    failures = [f for f in metrics.get("failures", ()) if f]
    return failures[0] if failures else "episode ended early"


def _table_line(set_name: str, label: str, m: dict[str, Any], base: dict[str, Any]) -> str:
    """One agent's line of :func:`summary_table`.

    A run that ended early has no ratio ("failed" in its place, the reason beside it), and a
    baseline that ended early gives no ratio to any run.
    """
    if None in (m["rms_error"], m["rms_torque"]):
        reason = _ended_early(m)
        return f"{set_name:<10}{label:<26}{'not finite':>18}" + (f"  ({reason})" if reason else "")
    head = f"{set_name:<10}{label:<26}{1e3 * m['rms_error']:>18.3f}{m['rms_torque']:>18.2f}"
    step = f"{_number(m.get('rms_torque_step')):>19}"
    own, of_base = _ended_early(m), _ended_early(base)
    if own:
        return f"{head}{'failed':>17}{'failed':>18}{step}  ({own})"
    if of_base or None in (base["rms_error"], base["rms_torque"]):
        why = f"smcspo ended early: {of_base}" if of_base else "smcspo's metrics are not finite"
        return f"{head}{'-':>17}{'-':>18}{step}  (no ratio: {why})"
    de = m["rms_error"] / base["rms_error"] - 1.0
    du = m["rms_torque"] / base["rms_torque"] - 1.0
    return f"{head}{100 * de:>16.1f}%{100 * du:>17.1f}%{step}"
