"""The configuration of a ``smcspo-train`` run: :class:`TrainConfig`, its defaults, its JSON.

Defaults that depend on the arm come from the arm's :class:`~smcspo_gym.envs.robots.RobotSpec`
(:func:`robot_defaults`), so that ``smcspo-train --env SCARA-v0`` works as
``--env PUMA560-v0`` does:

- ``scale``: the robot's ``residual_scale`` (PUMA 560: 30, 15, 8 N*m, comparable to its Corke
  Coulomb levels 24.7/-27.2, 13.6/-7.7, 7.1/-5.6 N*m; SCARA: 10, 10 N*m; the Panda and any arm
  of ``RobotSpec.from_urdf``: derived from its joints by
  :func:`smcspo_gym.envs.residual_scale.default_residual_scale`);
- ``amplitude_range`` and ``period_range`` of the randomised training references (and of the
  held-out evaluation references, :mod:`smcspo_gym.rl.evaluate`): ``(0.15, 0.37)`` rad and
  ``(2.5, 6.0)`` s for the PUMA's eq. (57) reference (amplitude ``A = 0.34`` rad, period
  ``T = 4`` s; 0.37 keeps PUMA joint 3, whose limit is 0.785 rad, inside its range), scaled for
  another arm by its own default reference: amplitudes by ``A_robot / 0.34`` with ``A_robot``
  the largest amplitude of the robot's reference, periods by ``T_robot / 4``. On the SCARA
  (eq. (52): ``A = pi/18`` rad, ``T = 4`` s) that is ``(0.077, 0.190)`` rad and ``(2.5, 6.0)`` s.
  A robot whose default reference is not a :class:`~smcspo_gym.envs.trajectories.Harmonic`
  gets the PUMA ranges unscaled.

This module imports neither Stable-Baselines3 nor torch (only :func:`run_config` does, for
their versions).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.envs.robots import ROBOTS, RobotSpec
from smcspo_gym.rl.algos import ALGOS
from smcspo_gym.rl.run_dir import CONFIG_NAME, read_config

#: The reference the default training ranges were chosen for: eq. (57), A = 0.34 rad, T = 4 s.
REFERENCE_AMPLITUDE = 0.34
REFERENCE_PERIOD = 4.0
#: Training amplitude (rad) and period (s) ranges for that reference; see the module docstring.
AMPLITUDE_RANGE = (0.15, 0.37)
PERIOD_RANGE = (2.5, 6.0)
#: The SB3 default replay buffer of this task; a shorter run gets one of its own length.
BUFFER_SIZE = 200_000


def robot_spec(env_id: str) -> RobotSpec:
    """The :class:`RobotSpec` behind a registered smcspo-gym env id.

    Raises:
        ValueError: For an id that is not registered, or not a smcspo-gym arm.
    """
    try:
        spec = gym.spec(env_id)
    except gym.error.Error:
        from smcspo_gym import ALL_ENV_IDS

        raise ValueError(f"unknown env {env_id!r}; envs are: {', '.join(ALL_ENV_IDS)}") from None
    robot = (spec.kwargs or {}).get("robot")
    if robot not in ROBOTS:
        raise ValueError(f"{env_id} is not a smcspo-gym arm (no robot in its registration)")
    return ROBOTS[robot]


def robot_defaults(env_id: str) -> dict[str, Any]:
    """``scale``, ``amplitude_range`` and ``period_range`` of a robot (see the module docstring)."""
    spec = robot_spec(env_id)
    ref = spec.reference()
    k_amplitude, k_period = 1.0, 1.0
    if isinstance(ref, trajectories.Harmonic):
        k_amplitude = float(np.max(np.abs(np.asarray(ref.amplitude, float)))) / REFERENCE_AMPLITUDE
        k_period = 2.0 * math.pi / float(np.max(np.asarray(ref.omega, float))) / REFERENCE_PERIOD
    return {
        "scale": tuple(float(s) for s in spec.residual_scale),
        "amplitude_range": (AMPLITUDE_RANGE[0] * k_amplitude, AMPLITUDE_RANGE[1] * k_amplitude),
        "period_range": (PERIOD_RANGE[0] * k_period, PERIOD_RANGE[1] * k_period),
    }


@dataclass
class TrainConfig:
    """Everything a training run depends on. The defaults are the documented default config.

    Attributes:
        env_id: Registered env id.
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``.
        timesteps: Agent steps to train for (see :mod:`smcspo_gym.rl.train`).
        seed: Seed of the model and the training envs.
        out: Run directory.
        residual: Residual policy on SMCSPO (True) or pure RL (False).
        n_envs: Training envs (in one process: the machine budget is one core).
        env_kwargs: Env options for training and evaluation (``--set``).
        train_env_kwargs: Env options for training only, under ``env_kwargs``: the reward scale.
        base: The controller the residual is added to (:mod:`smcspo_gym.rl.bases`):
            ``smcspo-ff`` (default: SMCSPO plus its identified Coulomb feedforward), ``smcspo``,
            ``smc``, ``ctm``, ``adrc``, ``LAW:OBSERVER`` or
            ``package.module:factory``. SMC and CTM get the tachometer (``env_kwargs`` gains
            ``velocity_sensor=True``).
        base_kwargs: What rebuilds the base exactly (``smcspo-ff``'s identified levels);
            filled by the training when empty (:func:`smcspo_gym.rl.bases.base_kwargs`).
        scale: Residual torque per unit action, N*m, one or one per joint; ``None``: the
            robot's ``residual_scale``.
        hold_steps: Control steps each residual action is held for (10: 60 Hz on PUMA).
        amplitude_range: Training reference amplitude range, rad; ``None``: the robot's.
        period_range: Training reference period range, s; ``None``: the robot's.
        payload_range: Training payload range, kg.
        hyperparameters: SB3 keyword arguments, over :func:`default_hyperparameters`.
        checkpoint_freq: Agent steps between checkpoints.
        eval_freq: Agent steps between learning-curve points (0: none).
        pure_rl: Pure-RL comparison of a residual run: ``None`` (none), ``"train"`` (train one in
            ``out/pure-rl`` in the same call, same algorithm and timesteps), or the path of a
            pure-RL run to evaluate.
        resume: Continue from the last checkpoint in ``out``.
        progress_bar: Show SB3's progress bar.
        verbose: Print progress lines.
        tensorboard: Folder of SB3's own TensorBoard logs (``tensorboard_log``); ``None``:
            ``out/tensorboard`` when the tensorboard package is installed, else none.
        protocol: Train on a benchmark protocol's episodes (``"track-v1"``: its reference
            families and conditions, with training seeds disjoint from its evaluation seeds;
            :mod:`smcspo_gym.benchmark.training`) instead of the randomised eq. (57) references
            and ``payload_range``; ``None``: those.
        base_lambda_scale: The factor on the base's ``lambda_d`` (the paper's design rule, x1);
            ``2.0``: a base at twice the bandwidth, as the frontier suite's ``smcspo x2``.
        action_tau: The time constant of a first-order low-pass on the residual action, s
            (0: none; :class:`~smcspo_gym.rl.shaping.LowPassResidual`).
        estimate_history: Earlier agent steps of the base's perturbation estimate in the
            observation (0: none; :class:`~smcspo_gym.rl.shaping.EstimateHistory`).

    Raises:
        ValueError: For an unknown env or algorithm, a bad count or range, or a ``scale`` that
            is neither one number nor one per joint.
    """

    env_id: str = "PUMA560-v0"
    algo: str = "sac"
    timesteps: int = 30_000
    seed: int = 0
    out: str = "runs/sac-residual"
    residual: bool = True
    n_envs: int = 1
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    train_env_kwargs: dict[str, Any] = field(
        default_factory=lambda: {"reward_error_scale": 0.03, "reward_shape": "quadratic"}
    )
    scale: tuple[float, ...] | None = None
    base: str = "smcspo-ff"
    base_kwargs: dict[str, Any] = field(default_factory=dict)
    hold_steps: int = 10
    amplitude_range: tuple[float, float] | None = None
    period_range: tuple[float, float] | None = None
    payload_range: tuple[float, float] = (0.0, 2.0)
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    checkpoint_freq: int = 10_000
    eval_freq: int = 5_000
    pure_rl: str | None = None
    resume: bool = False
    progress_bar: bool = True
    verbose: bool = True
    tensorboard: str | None = None
    protocol: str | None = None
    base_lambda_scale: float = 1.0
    action_tau: float = 0.0
    estimate_history: int = 0

    def __post_init__(self) -> None:
        if self.algo not in ALGOS:
            raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {self.algo!r}")
        for name in ("timesteps", "n_envs", "hold_steps", "checkpoint_freq"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)}")
        if self.eval_freq < 0:
            raise ValueError(f"eval_freq must be >= 0, got {self.eval_freq}")
        if not (math.isfinite(self.action_tau) and self.action_tau >= 0):
            raise ValueError(f"action_tau must be >= 0 s, got {self.action_tau}")
        if int(self.estimate_history) != self.estimate_history or self.estimate_history < 0:
            raise ValueError(
                f"estimate_history must be an integer >= 0, got {self.estimate_history}"
            )
        if (self.action_tau or self.estimate_history) and not self.residual:
            raise ValueError("action_tau and estimate_history shape a residual; pure RL has none")
        if not (math.isfinite(self.base_lambda_scale) and self.base_lambda_scale > 0):
            raise ValueError(f"base_lambda_scale must be > 0, got {self.base_lambda_scale}")
        from smcspo_gym.rl.bases import check_base, lambda_scalable, needs_velocity

        self.base = check_base(self.base)
        if self.base_lambda_scale != 1.0 and not (self.residual and lambda_scalable(self.base)):
            raise ValueError(
                f"base_lambda_scale is for a residual on a classical law, not on {self.base!r}"
                + ("" if self.residual else " (pure RL has no base)")
            )
        if self.residual and needs_velocity(self.base):
            self.env_kwargs = {**self.env_kwargs, "velocity_sensor": True}
        spec = robot_spec(self.env_id)
        defaults = robot_defaults(self.env_id)
        for name in ("scale", "amplitude_range", "period_range"):
            if getattr(self, name) is None:
                setattr(self, name, defaults[name])
        self.scale = tuple(float(s) for s in self.scale)  # type: ignore[union-attr]
        n = len(spec.joint_names)
        if len(self.scale) not in (1, n) or not all(
            math.isfinite(s) and s >= 0 for s in self.scale
        ):
            raise ValueError(
                f"scale must be one number or {n} numbers (one per joint of {self.env_id}), "
                f"each finite and >= 0; got {list(self.scale)}"
            )
        for name in ("amplitude_range", "period_range", "payload_range"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
                raise ValueError(f"{name} must be (low, high) with 0 <= low <= high")
            setattr(self, name, (float(low), float(high)))
        if self.period_range[0] <= 0:  # type: ignore[index]
            raise ValueError("period_range must be positive")


def default_hyperparameters(
    algo: str, n_envs: int = 1, timesteps: int | None = None
) -> dict[str, Any]:
    """The default SB3 keyword arguments of ``algo`` for this task.

    Modest networks (two layers of 64), a short horizon (``gamma = 0.96``, about 25 agent
    steps, 0.4 s at 60 Hz: the stick/slip transient after a velocity reversal lasts about 0.5 s)
    and, for SAC, a low initial entropy coefficient so the first episodes' exploration does not
    swamp the tracking signal. The replay buffer (SAC, TD3) holds ``min(200 000, timesteps)``
    transitions: a run never fills more than ``timesteps``, and SB3 allocates all of it at once
    (and writes all of it into every replay-buffer checkpoint). ``--resume`` with more
    timesteps grows a smaller buffer to this size, keeping its transitions
    (:func:`smcspo_gym.rl.checkpoints.grow_replay_buffer`).
    """
    common: dict[str, Any] = {"learning_rate": 5e-4, "gamma": 0.96, "net_arch": [64, 64]}
    buffer = BUFFER_SIZE if timesteps is None else max(1, min(BUFFER_SIZE, int(timesteps)))
    off_policy: dict[str, Any] = common | {
        "buffer_size": buffer,
        "learning_starts": 2_000,
        "batch_size": 128,
        "tau": 0.01,
        "train_freq": 1,
        "gradient_steps": 1,
    }
    if algo == "sac":
        return off_policy | {"ent_coef": "auto_0.1"}
    if algo == "td3":
        return off_policy | {"action_noise_sigma": 0.1}
    return common | {
        "learning_rate": 3e-4,
        "n_steps": max(64, 2048 // n_envs),
        "batch_size": 128,
        "n_epochs": 10,
        "gae_lambda": 0.95,
        "log_std_init": -1.0,
    }


def residual_settings(config: TrainConfig) -> dict[str, Any] | None:
    """The ``residual`` entry of ``config.json`` (None for pure RL)."""
    if not config.residual:
        return None
    from smcspo_gym.envs.wrappers import ESTIMATE_SCALES

    settings: dict[str, Any] = {
        "scale": list(config.scale or ()),
        "hold_steps": config.hold_steps,
        "estimate_scales": list(ESTIMATE_SCALES),
        "base": config.base,
        "base_kwargs": dict(config.base_kwargs),
    }
    # only where set: earlier runs' settings stay as they were
    if config.base_lambda_scale != 1.0:
        settings["lambda_scale"] = config.base_lambda_scale
    if config.estimate_history:
        settings["estimate_history"] = int(config.estimate_history)
    if config.action_tau:
        settings["action_tau"] = float(config.action_tau)
    return settings


def run_config(config: TrainConfig, hyper: dict[str, Any]) -> dict[str, Any]:
    """The ``config.json`` of a run: all that :func:`~smcspo_gym.rl.policies.load_trained` needs."""
    import stable_baselines3
    import torch

    from smcspo_gym import __version__

    data = dataclasses.asdict(config)
    data.pop("resume")
    data.pop("progress_bar")
    data.pop("verbose")
    data.pop("tensorboard")  # where logs go, not how the policy was trained
    defaults = (("protocol", None), ("base_lambda_scale", 1.0), ("action_tau", 0.0))
    for name, default in (*defaults, ("estimate_history", 0)):
        if data[name] == default:  # a default run's config.json is as it was before them
            data.pop(name)
    return data | {
        "format": 1,
        "hyperparameters": hyper,
        "residual": residual_settings(config),
        "residual_policy": config.residual,
        "versions": {
            "smcspo_gym": __version__,
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "python": sys.version.split()[0],
        },
    }


def saved_config(out: str, **overrides: Any) -> TrainConfig:
    """The :class:`TrainConfig` a run in ``out`` was started with (its ``config.json``).

    Args:
        out: The run directory.
        **overrides: Fields to replace, e.g. ``timesteps`` or ``resume``.

    Raises:
        ValueError: If ``out`` has no readable ``config.json``.
    """
    path = os.path.join(out, CONFIG_NAME)
    if not os.path.isfile(path):
        raise ValueError(f"no {CONFIG_NAME} in {out}: nothing to resume")
    data = read_config(path)
    names = {f.name for f in dataclasses.fields(TrainConfig)}
    kwargs = {k: v for k, v in data.items() if k in names}
    kwargs["residual"] = bool(data.get("residual_policy", data["residual"] is not None))
    if "base" not in kwargs:  # runs saved before --base learned on SMCSPO
        kwargs["base"] = (data["residual"] or {}).get("base", "smcspo")
    train_env = dict(kwargs.get("train_env_kwargs") or {})
    # Runs saved before the env's reward had a shape were trained on the quadratic one.
    kwargs["train_env_kwargs"] = {"reward_shape": "quadratic"} | train_env
    for name in ("scale", "amplitude_range", "period_range", "payload_range"):
        if kwargs.get(name) is not None:
            kwargs[name] = tuple(kwargs[name])
    try:
        return TrainConfig(**(kwargs | {"out": out} | overrides))
    except TypeError as exc:
        raise ValueError(f"{path} is not a valid run config: {exc}") from None
