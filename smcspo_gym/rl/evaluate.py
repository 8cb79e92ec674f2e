"""Evaluation of trained policies against SMCSPO on the paper's and held-out references.

Used by :mod:`smcspo_gym.rl.train` at the end of every run (``evaluation.json``) and for its
learning curve. The references (:func:`evaluation_references`):

- ``paper``: eq. (57), ``A = 0.34`` rad on all three joints, ``T = 4`` s, no payload;
- ``held-out-1`` .. ``held-out-5``: the same shape with per-joint amplitudes, one period and a
  payload drawn from the training ranges by a generator seeded with :data:`EVAL_SEED`, which no
  training run uses (training draws come from the envs' ``np_random``, seeded by the run's seed).

Metrics, over every control step of one deterministic episode per reference:
``rms_error = sqrt(mean_t sum_j (q_j - q_ref_j)^2)`` (rad, true ``q``) and
``rms_torque = sqrt(mean_t sum_j u_j^2)`` (N*m, the torque applied).
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.rl.policies import wrap_env

if TYPE_CHECKING:
    from smcspo_gym.rl.train import TrainConfig

#: Seed of the held-out evaluation references' generator; no training run draws from it.
EVAL_SEED = 20_240_917
EVALUATION_NAME = "evaluation.json"
CURVE_NAME = "curve.csv"
EPISODES_NAME = "episodes.csv"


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
        amplitude: Per-joint amplitude, rad.
        period: Period, s.
        payload_kg: Payload, kg.
    """

    name: str
    amplitude: tuple[float, ...]
    period: float
    payload_kg: float

    def trajectory(self, start: np.ndarray) -> trajectories.Harmonic:
        """The eq. (57)-shaped reference from ``start``."""
        a = np.asarray(self.amplitude)
        return trajectories.Harmonic(start + a, a, 2.0 * math.pi / self.period, -math.pi / 2)


def evaluation_references(config: TrainConfig, n_joints: int, count: int = 5) -> list[Reference]:
    """The paper's reference and ``count`` held-out ones (see the module docstring)."""
    refs = [Reference("paper", (0.34,) * n_joints, 4.0, 0.0)]
    rng = np.random.default_rng(EVAL_SEED)
    for i in range(count):
        amplitude = tuple(float(a) for a in rng.uniform(*config.amplitude_range, size=n_joints))
        period = float(rng.uniform(*config.period_range))
        payload = float(rng.uniform(*config.payload_range))
        refs.append(Reference(f"held-out-{i + 1}", amplitude, period, payload))
    return refs


def _eval_env(config: TrainConfig, ref: Reference, start: np.ndarray) -> gym.Env:
    kwargs = config.env_kwargs | {"trajectory": ref.trajectory(start), "payload_kg": ref.payload_kg}
    return gym.make(config.env_id, **kwargs)


def _metrics(infos: list[dict[str, Any]], episode_steps: int) -> dict[str, Any]:
    err = np.array([i["q"] - i["q_ref"] for i in infos])
    torque = np.array([i["torque"] for i in infos])
    failure = next((i["failure"] for i in infos if "failure" in i), None)
    return {
        "rms_error": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "rms_error_per_joint": np.sqrt(np.mean(err**2, axis=0)).tolist(),
        "max_abs_error": float(np.max(np.abs(err))),
        "rms_torque": float(np.sqrt(np.mean(np.sum(torque**2, axis=1)))),
        "rms_torque_per_joint": np.sqrt(np.mean(torque**2, axis=0)).tolist(),
        "steps": len(infos),
        "completed": len(infos) == episode_steps and failure is None,
        "failure": failure,
    }


def rollout(env: gym.Env, predict: Callable[[np.ndarray], np.ndarray], seed: int) -> list[dict]:
    """Run one episode with ``predict(obs) -> action``; the infos of every control step."""
    obs, _ = env.reset(seed=seed)
    infos: list[dict[str, Any]] = []
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(predict(obs))
        infos.extend(info.get("step_infos", [info]))
        done = terminated or truncated
    return infos


def policy_metrics(
    config: TrainConfig,
    ref: Reference,
    start: np.ndarray,
    agent: str,
    model: Any = None,
    residual: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Metrics of one deterministic episode of an agent on one reference.

    Args:
        config: The run's config (env id, env options, seed).
        ref: The reference.
        start: The start pose of the references.
        agent: ``"smcspo"`` for SMCSPO alone; any other name runs ``model``.
        model: An SB3 model (or any ``PolicyPredictor``).
        residual: The ResidualAction settings ``model`` needs, or None for pure RL.
    """
    env = _eval_env(config, ref, start)
    steps = env.unwrapped.max_episode_steps
    try:
        if agent == "smcspo":
            from agents import SMCSPO

            base = SMCSPO.from_env(env)
            base.reset()
            infos = rollout(env, lambda o: base.predict(o)[0], config.seed)
        else:
            env = wrap_env(env, residual)
            infos = rollout(env, lambda o: model.predict(o, deterministic=True)[0], config.seed)
    finally:
        env.close()
    return _metrics(infos, steps)


def _pooled(per_ref: list[dict[str, Any]]) -> dict[str, Any]:
    """RMS over all control steps of several references."""
    steps = np.array([m["steps"] for m in per_ref], dtype=float)
    pooled = {}
    for key in ("rms_error", "rms_torque"):
        values = np.array([m[key] for m in per_ref])
        pooled[key] = float(np.sqrt(np.sum(values**2 * steps) / np.sum(steps)))
    pooled["completed"] = all(m["completed"] for m in per_ref)
    return pooled


def _comparison(results: dict[str, dict[str, Any]], policy: str) -> dict[str, Any] | None:
    if results.get(policy) is None:
        return None
    base, pol = results["smcspo"], results[policy]
    return {
        "error_reduction": 1.0 - pol["rms_error"] / base["rms_error"],
        "torque_increase": pol["rms_torque"] / base["rms_torque"] - 1.0,
    }


def evaluate_run(
    config: TrainConfig,
    model: Any,
    residual: dict[str, Any] | None,
    pure_rl_model: Any | None = None,
) -> dict[str, Any]:
    """Compare the policy, SMCSPO alone and pure RL on the paper's and five held-out references.

    Each agent runs one deterministic episode (seeded with ``config.seed``) per reference.
    ``rms_error`` is ``sqrt(mean_t sum_j (q_j - q_ref_j)^2)`` in rad (true q), ``rms_torque``
    is ``sqrt(mean_t sum_j u_j^2)`` in N*m (torque applied), over every control step. A held-out
    set's figures pool its five episodes. ``error_reduction = 1 - rms_error / SMCSPO's`` and
    ``torque_increase = rms_torque / SMCSPO's - 1``.

    Args:
        config: The run's config.
        model: The trained policy (residual or pure RL, as ``config.residual`` says).
        residual: The run's ResidualAction settings (None for pure RL).
        pure_rl_model: A pure-RL policy to compare a residual one with, or None.

    Returns:
        The evaluation, JSON-ready.
    """
    start = start_pose(config.env_id, config.env_kwargs)
    refs = evaluation_references(config, len(start))
    own = "residual" if config.residual else "pure_rl"
    agents: dict[str, tuple[Any, dict[str, Any] | None]] = {own: (model, residual)}
    if config.residual and pure_rl_model is not None:
        agents["pure_rl"] = (pure_rl_model, None)
    per_ref: dict[str, dict[str, Any]] = {}
    for ref in refs:
        row = {"smcspo": policy_metrics(config, ref, start, "smcspo")}
        for name, (m, residual) in agents.items():
            row[name] = policy_metrics(config, ref, start, name, m, residual)
        per_ref[ref.name] = row
    names = ["smcspo", "residual", "pure_rl"]
    sets: dict[str, dict[str, Any]] = {}
    for set_name, members in (("paper", refs[:1]), ("held_out", refs[1:])):
        summary: dict[str, Any] = {}
        for name in names:
            rows = [per_ref[r.name].get(name) for r in members]
            summary[name] = None if any(r is None for r in rows) else _pooled(rows)
        summary["residual_vs_smcspo"] = _comparison(summary, "residual")
        summary["pure_rl_vs_smcspo"] = _comparison(summary, "pure_rl")
        sets[set_name] = summary
    return {
        "env_id": config.env_id,
        "env_kwargs": dict(config.env_kwargs),
        "seed": config.seed,
        "references": [dataclasses.asdict(r) for r in refs],
        "sets": sets,
        "per_reference": per_ref,
        "notes": (
            "rms_error in rad (norm over joints), rms_torque in N*m; one deterministic episode "
            f"per reference; held-out references drawn with seed {EVAL_SEED}"
        ),
    }


def summary_table(evaluation: dict[str, Any]) -> str:
    """A plain-text table of an evaluation's two sets."""
    lines = [
        f"{'set':<10}{'agent':<10}{'RMS error (mrad)':>18}{'RMS torque (N*m)':>18}"
        f"{'error vs SMCSPO':>17}{'torque vs SMCSPO':>18}"
    ]
    for set_name, summary in evaluation["sets"].items():
        base = summary["smcspo"]
        for name in ("smcspo", "residual", "pure_rl"):
            m = summary.get(name)
            if m is None:
                continue
            de = m["rms_error"] / base["rms_error"] - 1.0
            du = m["rms_torque"] / base["rms_torque"] - 1.0
            flag = "" if m["completed"] else "  (episode ended early)"
            lines.append(
                f"{set_name:<10}{name:<10}{1e3 * m['rms_error']:>18.3f}{m['rms_torque']:>18.2f}"
                f"{100 * de:>16.1f}%{100 * du:>17.1f}%{flag}"
            )
    return "\n".join(lines)


def plot_training_curve(out: str) -> str | None:
    """Plot one run's learning curve to ``out/training_curve.png``; see plot_training_curves."""
    return plot_training_curves([out], os.path.join(out, "training_curve.png"))


def plot_training_curves(runs: Sequence[str], path: str) -> str | None:
    """Plot the learning curves of one or more runs (e.g. seeds) to a PNG.

    Left: the deterministic policy's RMS tracking error on the paper's reference every
    ``eval_freq`` steps (``curve.csv``), the final model's (a star, from ``evaluation.json``),
    SMCSPO alone and the -30 % goal. Right: the mean reward per agent step of the training
    episodes (``episodes.csv``), a 10-episode running mean.

    Returns:
        ``path``, or None when matplotlib is missing or no run has a ``curve.csv``.
    """
    runs = [r for r in runs if os.path.exists(os.path.join(r, CURVE_NAME))]
    if importlib.util.find_spec("matplotlib") is None or not runs:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    base = None
    for i, run in enumerate(runs):
        color = f"C{i}"
        label = _run_label(run) if len(runs) > 1 else "policy"
        curve = read_csv(os.path.join(run, CURVE_NAME))
        steps = [float(r["timesteps"]) for r in curve]
        errors = [1e3 * float(r["rms_error"]) for r in curve]
        axes[0].plot(steps, errors, "o-", color=color, label=label)
        evaluation = os.path.join(run, EVALUATION_NAME)
        if os.path.exists(evaluation):
            with open(evaluation, encoding="utf-8") as f:
                data = json.load(f)
            paper = data["sets"]["paper"]
            own = paper.get("residual") or paper.get("pure_rl")
            base = paper["smcspo"]["rms_error"]
            axes[0].plot(
                data["training"]["timesteps"], 1e3 * own["rms_error"], "*", color=color, ms=12
            )
        episodes = read_csv(os.path.join(run, EPISODES_NAME))
        if episodes:
            x = np.array([float(r["timesteps"]) for r in episodes])
            y = np.array([float(r["return"]) / float(r["length"]) for r in episodes])
            axes[1].plot(x, y, ".", color=color, alpha=0.25)
            k = min(10, len(y))
            axes[1].plot(
                x[k - 1 :],
                np.convolve(y, np.ones(k) / k, mode="valid"),
                "-",
                color=color,
                label=label,
            )
    if base is not None:
        axes[0].axhline(1e3 * base, color="k", ls="--", label="SMCSPO alone")
        axes[0].axhline(0.7e3 * base, color="g", ls=":", label="-30 % goal")
    axes[0].set(
        xlabel="agent steps",
        ylabel="RMS tracking error (mrad)",
        title="Paper reference (eq. 57); * = final model",
    )
    axes[0].legend(loc="lower left", fontsize="small")
    axes[1].set(
        xlabel="agent steps",
        ylabel="mean reward per agent step",
        title="Training episodes (randomised references)",
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _run_label(run: str) -> str:
    try:
        with open(os.path.join(run, "config.json"), encoding="utf-8") as f:
            config = json.load(f)
        return f"{config['algo']} seed {config['seed']}"
    except (OSError, ValueError, KeyError):
        return os.path.basename(os.path.normpath(run))


def read_csv(path: str) -> list[dict[str, str]]:
    """The rows of a CSV file, or none if it does not exist."""
    if not os.path.exists(path):
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
