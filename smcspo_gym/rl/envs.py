"""The training envs of ``smcspo-train``: randomised references and payloads, the wrapper.

Randomisation of training episodes (defaults in :mod:`smcspo_gym.rl.config`, per robot): per
episode, the eq. (57) shape ``q_j = q0_j + A_j (1 - cos(2 pi t / T))`` with ``A_j`` drawn per
joint from ``amplitude_range`` (PUMA: ``(0.15, 0.37)`` rad) and one period ``T`` from
``period_range`` (``(2.5, 6.0)`` s) (:func:`training_trajectory`); a wrist payload drawn from
``payload_range = (0, 2)`` kg (:class:`RandomPayload`). Each env is wrapped as the run's
residual settings say (:func:`smcspo_gym.rl.wrapping.wrap_env`) and in SB3's ``Monitor``.

With ``config.protocol`` the episodes are the protocol's instead (its registered source,
:mod:`smcspo_gym.rl.episode_sources`): its reference families and conditions, drawn at every
reset with training seeds disjoint from its evaluation seeds, each episode the protocol's
length; ``amplitude_range``, ``period_range`` and ``payload_range`` are then unused.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.rl.config import TrainConfig, residual_settings
from smcspo_gym.rl.wrapping import wrap_env


def training_trajectory(config: TrainConfig, start: np.ndarray) -> trajectories.RandomHarmonic:
    """The randomised eq. (57)-shaped training reference (redrawn at every env reset)."""
    assert config.amplitude_range is not None and config.period_range is not None
    return trajectories.RandomHarmonic(
        base=tuple(start), amplitude_range=config.amplitude_range, period_range=config.period_range
    )


class RandomPayload(gym.Wrapper):
    """Draw the payload (kg) afresh before every reset, uniformly from ``(low, high)``.

    The payload goes to the env as its ``payload_kg`` reset option; the simulator rebuilds its
    world, payload included, at every reset. Draws come from the wrapper's own generator, seeded
    by ``reset(seed=...)``.

    Args:
        env: A smcspo-gym env.
        low: Lowest payload, kg.
        high: Highest payload, kg.
    """

    def __init__(self, env: gym.Env, low: float, high: float) -> None:
        super().__init__(env)
        self.low, self.high = float(low), float(high)
        self._rng = np.random.default_rng()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Draw a payload, then reset the env; ``info["payload_kg"]`` says which."""
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])
        mass = float(self._rng.uniform(self.low, self.high))
        obs, info = self.env.reset(seed=seed, options={**(options or {}), "payload_kg": mass})
        return obs, info | {"payload_kg": mass}


def make_training_env(config: TrainConfig, start: np.ndarray) -> gym.Env:
    """One training env: randomised reference and payload, wrapped as the run needs."""
    from stable_baselines3.common.monitor import Monitor

    kwargs = config.env_kwargs | config.train_env_kwargs
    if config.protocol is not None:
        from smcspo_gym.rl.episode_sources import episode_source

        source = episode_source(config.protocol)
        raw = source.make(config.env_id, kwargs | source.episode_options(), start)
        return Monitor(wrap_env(raw, residual_settings(config)))
    kwargs["trajectory"] = training_trajectory(config, start)
    env = RandomPayload(gym.make(config.env_id, **kwargs), *config.payload_range)
    return Monitor(wrap_env(env, residual_settings(config)))


def vec_env(config: TrainConfig, start: np.ndarray) -> Any:
    """SB3's ``DummyVecEnv`` of ``config.n_envs`` training envs (:func:`make_training_env`)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: make_training_env(config, start)] * config.n_envs)


def training_episode_steps(config: TrainConfig) -> int:
    """The agent steps of one whole training episode.

    A residual agent's step holds ``hold_steps`` control steps; a pure-RL agent's is one.
    """
    kwargs = config.env_kwargs | config.train_env_kwargs
    if config.protocol is not None:
        from smcspo_gym.rl.episode_sources import episode_source

        kwargs |= episode_source(config.protocol).episode_options()
    env = gym.make(config.env_id, **kwargs)
    try:
        steps = int(env.unwrapped.max_episode_steps)
    finally:
        env.close()
    return math.ceil(steps / config.hold_steps) if config.residual else steps
