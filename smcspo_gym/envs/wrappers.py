"""Residual RL: a learned torque correction on top of a classical controller.

:class:`ResidualAction` turns a smcspo-gym env into one whose action is a bounded residual
torque added to a base controller's (by default the paper's SMCSPO). The base controller runs
at every control step, is reset on every ``reset()``, and its observer estimates are appended
to the observation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from agents.validation import per_joint_array

#: Default normalising scales of the base estimates appended to the observation:
#: ``qd_hat`` in rad/s, ``perturbation_hat`` in rad/s^2, ``s_hat`` in rad/s. On PUMA560-v0
#: along the paper's reference, SMCSPO's estimates peak at about 0.6 rad/s, 60 rad/s^2 and
#: 1.1 rad/s (RMS 0.4, 13-32 and 0.1-0.3), so each scaled estimate is of order one.
ESTIMATE_SCALES: tuple[float, float, float] = (1.0, 50.0, 0.5)


class ResidualAction(gym.Wrapper):
    """Add a learned, bounded torque residual to a base controller's torque.

    The wrapped env's action ``a`` lives in ``[-1, 1]^n``. At every control step the base
    controller computes its torque ``u_base`` from the env's latest observation, and the env
    receives ``u_base + scale * a`` (then clipped to the env's torque limits, as always). With
    ``hold_steps = k`` one action is held for ``k`` control steps; the base still runs at every
    one of them. ``scale = 0`` reproduces the base controller's torques exactly.

    The base controller (any object with ``predict(obs) -> (torque, state)``, ``reset()`` and
    an ``estimate`` with ``qd_hat``, ``perturbation_hat`` and ``s_hat``, like
    :class:`agents.SMCSPO`) is reset on every ``reset()``, so no observer state leaks from one
    episode into the next.

    ## Action Space
    ``Box(-1, 1, (n,), float32)``; the residual torque is ``scale * clip(a, -1, 1)`` N*m.

    ## Observation Space
    ``Box(-inf, inf, (d + 3n,), float64)`` where ``d`` is the env's observation size
    (``4n``: ``[q_measured, q_ref, qd_ref, qdd_ref]``, unchanged) followed by the base's
    estimates after it has read that observation, each divided by its scale
    (``estimate_scales``, default :data:`ESTIMATE_SCALES`)::

        [ env obs (d) | qd_hat / 1 rad/s | perturbation_hat / 50 rad/s^2 | s_hat / 0.5 rad/s ]

    For PUMA560-v0 (n = 3): indices 0-11 are the env's, 12-14 ``qd_hat``, 15-17
    ``perturbation_hat``, 18-20 ``s_hat``.

    ## Rewards
    The sum of the env's rewards over the ``hold_steps`` control steps taken.

    ## Info
    The info of the last control step taken, plus ``residual`` (the residual torque, N*m),
    ``base_torque`` (the base's torque at that step, N*m) and ``step_infos``: the infos of all
    control steps taken for this action, each with its own ``residual`` and ``base_torque``,
    so per-control-step metrics stay exact when ``hold_steps > 1``.

    ## Example
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> import smcspo_gym
    >>> from agents import SMCSPO
    >>> from smcspo_gym.envs.wrappers import ResidualAction
    >>> env = ResidualAction(gym.make("PUMA560-v0"), scale=(30.0, 15.0, 8.0), hold_steps=10)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (21,)
    >>> obs, reward, terminated, truncated, info = env.step(np.array([0.5, 0.0, -1.0]))
    >>> info["residual"]
    array([15.,  0., -8.])
    >>> len(info["step_infos"])
    10
    >>> env.close()

    Args:
        env: A smcspo-gym env (or any env with a Box action space of joint torques).
        base: The base controller. Default: ``SMCSPO.from_env(env)`` with the paper's gains.
        scale: Residual torque per unit action, N*m (one, or one per joint; >= 0).
        hold_steps: Control steps each action is held for (>= 1).
        estimate_scales: Scales of ``qd_hat``, ``perturbation_hat`` and ``s_hat``.

    Raises:
        ValueError: For a negative or non-finite scale, ``hold_steps < 1``, or a
            non-positive estimate scale.
    """

    def __init__(
        self,
        env: gym.Env,
        base: Any | None = None,
        scale: float | Sequence[float] = 10.0,
        hold_steps: int = 1,
        estimate_scales: Sequence[float] = ESTIMATE_SCALES,
    ) -> None:
        super().__init__(env)
        if base is None:
            from agents import SMCSPO

            base = SMCSPO.from_env(env)
        self.base = base
        n = int(np.prod(env.action_space.shape))
        self.n = n
        self.scale = per_joint_array("scale", scale, n, "non-negative")
        if isinstance(hold_steps, bool) or int(hold_steps) != hold_steps or hold_steps < 1:
            raise ValueError(f"hold_steps must be an integer >= 1, got {hold_steps!r}")
        self.hold_steps = int(hold_steps)
        scales = np.asarray(estimate_scales, dtype=float)
        if scales.shape != (3,) or not np.all(np.isfinite(scales)) or np.any(scales <= 0):
            raise ValueError(
                f"estimate_scales must be three positive numbers (qd_hat, perturbation_hat, "
                f"s_hat), got {estimate_scales!r}"
            )
        self.estimate_scales = tuple(float(s) for s in scales)
        self._inv_scales = np.repeat(1.0 / scales, n)
        d = int(np.prod(env.observation_space.shape))
        self.env_obs_size = d
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(d + 3 * n,), dtype=np.float64)
        self._base_torque = np.zeros(n)
        self._zeros = np.zeros(n)

    @property
    def config(self) -> dict[str, Any]:
        """The wrapper's settings as JSON-ready values (saved beside a trained model)."""
        return {
            "scale": self.scale.tolist(),
            "hold_steps": self.hold_steps,
            "estimate_scales": list(self.estimate_scales),
            "base": type(self.base).__name__,
        }

    def _observe(self, obs: np.ndarray) -> np.ndarray:
        """Run the base on ``obs`` (caching its torque) and append its scaled estimates."""
        torque, _ = self.base.predict(obs)
        self._base_torque = np.asarray(torque, dtype=float)
        try:
            est = self.base.estimate
        except AttributeError:  # a base without an observer (SMC, CTM on measured velocity)
            est = None
        zeros = self._zeros
        parts = [getattr(est, key, None) for key in ("qd_hat", "perturbation_hat", "s_hat")]
        extra = np.concatenate([zeros if p is None else p for p in parts]) * self._inv_scales
        return np.concatenate([np.asarray(obs, dtype=float), extra])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and the base controller; see the class docstring for the observation."""
        obs, info = self.env.reset(seed=seed, options=options)
        self.base.reset()
        return self._observe(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold the residual for ``hold_steps`` control steps, the base running at each."""
        a = np.asarray(action, dtype=float)
        if a.shape != (self.n,):
            raise ValueError(f"action must have shape ({self.n},) in [-1, 1], got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        residual = self.scale * np.clip(a, -1.0, 1.0)
        total_reward = 0.0
        step_infos: list[dict[str, Any]] = []
        for _ in range(self.hold_steps):
            base_torque = self._base_torque
            obs, reward, terminated, truncated, info = self.env.step(base_torque + residual)
            info.update(residual=residual.copy(), base_torque=base_torque.copy())
            step_infos.append(info)
            total_reward += float(reward)
            wrapped = self._observe(obs)
            if terminated or truncated:
                break
        info = dict(step_infos[-1], step_infos=step_infos)
        return wrapped, total_reward, terminated, truncated, info
