"""A training run's configuration, resolved once: :class:`TrainPlan` and :func:`resolve_run`.

``smcspo-train`` reads its configuration in one place. :func:`resolve_run` checks everything
that can be checked before any file is written (the algorithm, the protocol trained on, the
checkpoints of ``out``, a pure-RL run pointed to, the env options), calibrates ``smcspo-ff``
once, and returns one frozen :class:`TrainPlan`; the training envs, the model, the training
loop and the evaluation then each read that object (:mod:`smcspo_gym.rl.train`), and nothing
re-reads ``config.json``.

Also here: the warnings a plan can give before or after training (:func:`ppo_rollout_warning`,
:func:`learning_starts_warning`, :func:`short_episodes_warning`) and where its TensorBoard logs
go (:func:`tensorboard_folder`).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from smcspo_gym.rl.algos import algo_class
from smcspo_gym.rl.checkpoints import latest_checkpoint, legacy_replay_buffer
from smcspo_gym.rl.config import TrainConfig, default_hyperparameters, residual_settings
from smcspo_gym.rl.envs import training_episode_steps
from smcspo_gym.rl.evaluate import (
    Reference,
    evaluation_references,
    robot_reference,
    start_pose,
)
from smcspo_gym.rl.run_dir import CHECKPOINT_DIR, EPISODES_NAME, TENSORBOARD_DIR, SavedRun


@dataclass(frozen=True)
class TrainPlan:
    """Everything a training run reads, resolved once from its :class:`TrainConfig`.

    Attributes:
        config: The configuration, complete (``base_kwargs`` holds ``smcspo-ff``'s calibration);
            a copy: the caller's is left as it was.
        hyperparameters: The SB3 hyperparameters (the defaults, then the config's own).
        residual: The :class:`~smcspo_gym.envs.wrappers.ResidualAction` settings
            (``config.json``'s ``residual``), ``None`` for pure RL.
        start: The start pose of the robot's reference, rad.
        episode_steps: Agent steps of one whole training episode.
        checkpoint: ``(model, replay buffer or None, steps)`` to resume from, or ``None``.
        tensorboard: Where SB3 writes its TensorBoard logs, or ``None``.
        references: The evaluation references; the first is the robot's own (the learning
            curve's).
        pure_rl_run: The pure-RL run ``config.pure_rl`` points to (read once), or ``None``.
        episodes: What ``config.json`` records of a protocol's training episodes
            (``config.protocol``; :mod:`smcspo_gym.rl.episode_sources`), or ``None``.
    """

    config: TrainConfig
    hyperparameters: Mapping[str, Any]
    residual: Mapping[str, Any] | None
    start: tuple[float, ...]
    episode_steps: int
    checkpoint: tuple[str, str | None, int] | None
    tensorboard: str | None
    references: tuple[Reference, ...]
    pure_rl_run: SavedRun | None = None
    episodes: Mapping[str, Any] | None = None

    @property
    def start_pose(self) -> np.ndarray:
        """:attr:`start` as an array."""
        return np.array(self.start, dtype=float)


def resolve_run(config: TrainConfig) -> TrainPlan:
    """Check ``config`` against ``config.out`` and resolve it into a :class:`TrainPlan`.

    Raises:
        ValueError: For a bad env option, an unknown protocol or an arm it does not hold,
            ``resume`` without a checkpoint, a fresh run into a
            directory holding checkpoints, a pickled replay buffer to resume from, or a pure-RL
            run to compare with that is missing or unreadable.
        ImportError: If stable-baselines3 (or, for ``config.tensorboard``, tensorboard) is
            missing.
    """
    algo_class(config.algo)
    episodes = None
    if config.protocol is not None:  # an unknown protocol or arm: refused before any work
        from smcspo_gym.rl.episode_sources import episode_source

        episodes = MappingProxyType(episode_source(config.protocol).describe(config.env_id))
    pure = None
    if config.residual and config.pure_rl not in (None, "train"):
        pure = SavedRun.open(config.pure_rl)  # checked now, not after the whole training run
    checkpoint = _checkpoint(config)
    start = start_pose(config.env_id, config.env_kwargs)  # checks the env options
    if config.residual and not config.base_kwargs:  # smcspo-ff: calibrate once, record it
        from smcspo_gym.rl import bases

        levels = bases.base_kwargs(config.base, config.env_id, config.env_kwargs)
        config = dataclasses.replace(config, base_kwargs=levels)
    else:
        config = dataclasses.replace(config)
    hyper = default_hyperparameters(config.algo, config.n_envs, config.timesteps)
    hyper |= config.hyperparameters
    assert config.amplitude_range is not None and config.period_range is not None
    references = evaluation_references(
        robot_reference(config.env_id, len(start)),
        len(start),
        config.amplitude_range,
        config.period_range,
        config.payload_range,
    )
    residual = residual_settings(config)
    return TrainPlan(
        config=config,
        hyperparameters=MappingProxyType(hyper),
        residual=None if residual is None else MappingProxyType(residual),
        start=tuple(float(x) for x in start),
        episode_steps=training_episode_steps(config),
        checkpoint=checkpoint,
        tensorboard=tensorboard_folder(config),
        references=tuple(references),
        pure_rl_run=pure,
        episodes=episodes,
    )


def _checkpoint(config: TrainConfig) -> tuple[str, str | None, int] | None:
    """The checkpoint ``config`` resumes from, after the checks of :func:`resolve_run`."""
    if not config.resume and latest_checkpoint(config.out) is not None:
        raise ValueError(
            f"{config.out} holds checkpoints of an earlier run: continue it with --resume, or "
            "choose another --out"
        )
    found = latest_checkpoint(config.out) if config.resume else None
    if config.resume and found is None:
        raise ValueError(f"--resume: no checkpoint in {os.path.join(config.out, CHECKPOINT_DIR)}")
    old = legacy_replay_buffer(config.out, found[2]) if found and found[1] is None else None
    if old is not None:
        raise ValueError(
            f"--resume: the replay buffer {old} is a pickle written by an earlier smcspo-gym, and "
            "loading a pickle can run any code in it, so it is not loaded; delete it to resume "
            "with an empty replay buffer"
        )
    return found


def default_buffer_size(config: TrainConfig) -> int:
    """The default replay buffer of a run of ``config.timesteps`` (0 for PPO, which has none)."""
    hyper = default_hyperparameters(config.algo, config.n_envs, config.timesteps)
    return int(hyper.get("buffer_size", 0))


def tensorboard_folder(config: TrainConfig) -> str | None:
    """Where SB3 writes its TensorBoard logs: ``config.tensorboard``, else ``out/tensorboard``.

    Without ``config.tensorboard`` the logs are written only when the tensorboard package is
    installed (it is in the ``[rl]`` extra).

    Raises:
        ImportError: If ``config.tensorboard`` is set and tensorboard is not installed.
    """
    installed = importlib.util.find_spec("tensorboard") is not None
    if config.tensorboard is not None:
        if not installed:
            raise ImportError(
                "--tensorboard needs the tensorboard package: pip install tensorboard (it is in "
                "smcspo-gym's [rl] extra)"
            )
        return config.tensorboard
    return os.path.join(config.out, TENSORBOARD_DIR) if installed else None


def ppo_rollout_warning(config: TrainConfig, hyper: Mapping[str, Any], done: int = 0) -> str | None:
    """The warning for a PPO run shorter than (or not a multiple of) one rollout, or None.

    PPO collects ``n_steps * n_envs`` agent steps between updates and SB3 stops only after a
    whole rollout, so it trains ``ceil(remaining / rollout)`` rollouts.
    """
    if config.algo != "ppo":
        return None
    rollout = int(hyper["n_steps"]) * config.n_envs
    remaining = config.timesteps - done
    if remaining <= 0 or remaining % rollout == 0:
        return None
    trained = math.ceil(remaining / rollout) * rollout
    return (
        f"PPO collects n_steps x n_envs = {rollout} agent steps per update, so "
        f"{remaining} timesteps train {trained} steps; pass --timesteps as a multiple of "
        f"{rollout}, or a smaller n_steps"
    )


def learning_starts_warning(config: TrainConfig, hyper: Mapping[str, Any]) -> str | None:
    """The warning for a SAC or TD3 run that ends before its first gradient step, or None.

    SB3's off-policy algorithms collect ``learning_starts`` agent steps before they train
    (they train once ``num_timesteps > learning_starts``; the default here is 2000), so a run
    of ``timesteps <= learning_starts`` in total, a resumed one included, takes no gradient
    step: its policy is the initial one, which for a residual is zero (the base alone).
    """
    starts = hyper.get("learning_starts")
    if starts is None or config.timesteps > int(starts):
        return None
    what = "the base alone (a zero residual)" if config.residual else "its random initial policy"
    return (
        f"{config.algo.upper()} takes its first gradient step after learning_starts = "
        f"{int(starts)} agent steps, so --timesteps {config.timesteps} trains nothing: the "
        f"policy saved and evaluated is {what}; pass --timesteps above {int(starts)}"
    )


def short_episodes_warning(
    config: TrainConfig, lengths: list[int], episode_steps: int
) -> str | None:
    """The warning for training episodes that end early on average, or None.

    Training episodes that average under a tenth of a whole episode (``episode_steps`` agent
    steps) show the policy little of the task: the exploration itself ends them, as a residual
    scale too large for a light joint does (issue 25: the Panda's earlier default, two agent
    steps per episode).

    Args:
        config: The run.
        lengths: The agent steps of each training episode of this session.
        episode_steps: The agent steps of a whole training episode.
    """
    if not lengths or sum(lengths) / len(lengths) >= episode_steps / 10:
        return None
    mean = sum(lengths) / len(lengths)
    scale = ", ".join(f"{s:g}" for s in config.scale or ())
    what = f"the residual scale ({scale} N*m per unit action)" if config.residual else "the policy"
    return (
        f"training episodes averaged {mean:.0f} agent steps of the {episode_steps} of a whole "
        f"episode ({len(lengths)} episodes): they end early (see each episode's length in "
        f"{EPISODES_NAME}), so the policy sees little of the task; {what} may drive a joint past "
        "its velocity limit: pass a smaller --scale"
    )
