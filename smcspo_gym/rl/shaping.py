"""Two options of the residual's action and observation (issue 27's approaches).

- :class:`LowPassResidual` (``smcspo-train --action-tau TAU``): the residual action the policy
  gives is low-passed, first order with time constant ``TAU`` s at the agent's rate, before it
  reaches :class:`~smcspo_gym.envs.wrappers.ResidualAction` (a smoothed feedforward):
  ``y_k = y_(k-1) + alpha (a_k - y_(k-1))``, ``alpha = 1 - exp(-T / TAU)`` with ``T`` the agent's
  period (``hold_steps`` control periods). The filter's state ``y`` is appended to the
  observation, so the policy sees what it acts through; it starts at 0 at every reset.
- :class:`EstimateHistory` (``--estimate-history K``): the observation gains the base's
  perturbation estimate (``perturbation_hat``, scaled as ResidualAction scales it) of the last
  ``K`` agent steps before the current one, newest first; at a reset every slot holds the first.

Both wrap a :class:`~smcspo_gym.envs.wrappers.ResidualAction` and are applied by
:func:`smcspo_gym.rl.wrapping.wrap_env` from a run's residual settings (``action_tau``,
``estimate_history``), so a saved policy is rebuilt with them wherever it is loaded.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["EstimateHistory", "LowPassResidual"]


def _extend(space: spaces.Box, extra: int) -> spaces.Box:
    n = int(np.prod(space.shape))
    return spaces.Box(-np.inf, np.inf, shape=(n + extra,), dtype=np.float64)


class LowPassResidual(gym.Wrapper):
    """Low-pass the residual action (first order, time constant ``tau`` s); see the module.

    Args:
        env: A ResidualAction-wrapped env.
        tau: The time constant, s (> 0).
        hold_steps: Control steps per agent step (ResidualAction's).

    Raises:
        ValueError: For a ``tau`` that is not a positive finite number.
    """

    def __init__(self, env: gym.Env, tau: float, hold_steps: int) -> None:
        if not (math.isfinite(tau) and tau > 0):
            raise ValueError(f"the action filter's time constant must be > 0 s, got {tau!r}")
        super().__init__(env)
        period = float(hold_steps) * float(env.unwrapped.dt)
        self.tau = float(tau)
        self.alpha = 1.0 - math.exp(-period / self.tau)
        self.n = int(np.prod(env.action_space.shape))
        self.state = np.zeros(self.n)
        self.observation_space = _extend(env.observation_space, self.n)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and the filter (its state to 0)."""
        obs, info = self.env.reset(**kwargs)
        self.state = np.zeros(self.n)
        return np.concatenate([obs, self.state]), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Filter ``action``, step the env with the filtered one."""
        a = np.clip(np.asarray(action, dtype=float).reshape(self.n), -1.0, 1.0)
        self.state = self.state + self.alpha * (a - self.state)
        obs, reward, terminated, truncated, info = self.env.step(self.state.copy())
        return np.concatenate([obs, self.state]), reward, terminated, truncated, info


class EstimateHistory(gym.ObservationWrapper):
    """Append the last ``k`` perturbation estimates to the observation; see the module.

    Args:
        env: A ResidualAction-wrapped env (its observation: the env's, then ``qd_hat``,
            ``perturbation_hat`` and ``s_hat``, ``n`` each).
        k: How many earlier agent steps (>= 1).

    Raises:
        ValueError: For ``k < 1``, or an env without ResidualAction's layout.
    """

    def __init__(self, env: gym.Env, k: int) -> None:
        if isinstance(k, bool) or int(k) != k or k < 1:
            raise ValueError(f"the estimate history must be an integer >= 1, got {k!r}")
        super().__init__(env)
        inner = env
        while not hasattr(inner, "env_obs_size"):  # the ResidualAction below
            if not hasattr(inner, "env"):
                raise ValueError("EstimateHistory needs a ResidualAction-wrapped env")
            inner = inner.env
        self.n, self.k = int(inner.n), int(k)
        start = int(inner.env_obs_size) + self.n
        self.slice = slice(start, start + self.n)
        self.history: deque[np.ndarray] = deque(maxlen=self.k)
        self.observation_space = _extend(env.observation_space, self.k * self.n)

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env; every slot of the history holds the first estimate."""
        obs, info = self.env.reset(**kwargs)
        self.history.clear()
        first = np.asarray(obs, float)[self.slice].copy()
        self.history.extend([first] * self.k)
        return self._with(obs), info

    def _with(self, obs: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(obs, float), *reversed(self.history)])

    def observation(self, observation: np.ndarray) -> np.ndarray:
        """The observation, then the last ``k`` estimates (newest first); then remember it."""
        out = self._with(observation)
        self.history.append(np.asarray(observation, float)[self.slice].copy())
        return out
