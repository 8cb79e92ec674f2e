"""The env a policy acts in: the residual wrapper a run's settings ask for, and its spaces.

:func:`wrap_env` wraps a smcspo-gym env as a run's ``residual`` settings say (a
:class:`~smcspo_gym.envs.wrappers.ResidualAction` on its base controller, or nothing for pure
RL); :func:`trained_spaces` gives the observation and action spaces of the env a saved run
trained on, which is what loading its model needs (:mod:`smcspo_gym.rl.model_files`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym


def wrap_env(env: gym.Env, residual: Mapping[str, Any] | None) -> gym.Env:
    """Wrap ``env`` as a saved config says: in ResidualAction, or not at all for pure RL.

    Args:
        env: A smcspo-gym env.
        residual: The ``residual`` entry of a ``config.json`` (``scale``, ``hold_steps``,
            ``estimate_scales``, ``base``, ``base_kwargs``; ``lambda_scale`` where the
            base's ``lambda_d`` is scaled, ``estimate_history`` and ``action_tau`` where the
            observation and the action are shaped, :mod:`smcspo_gym.rl.shaping`), or ``None``
            for pure RL.

    Raises:
        ValueError: For an unknown base controller (:mod:`smcspo_gym.rl.bases`).
    """
    if residual is None:
        return env
    from smcspo_gym.envs.wrappers import ResidualAction
    from smcspo_gym.rl.bases import build_base

    base = build_base(
        residual.get("base", "smcspo"),
        env,
        lambda_scale=float(residual.get("lambda_scale", 1.0)),
        **residual.get("base_kwargs", {}),
    )
    wrapped: gym.Env = ResidualAction(
        env,
        base,
        scale=residual["scale"],
        hold_steps=residual["hold_steps"],
        estimate_scales=residual["estimate_scales"],
    )
    if residual.get("estimate_history"):
        from smcspo_gym.rl.shaping import EstimateHistory

        wrapped = EstimateHistory(wrapped, int(residual["estimate_history"]))
    if residual.get("action_tau"):
        from smcspo_gym.rl.shaping import LowPassResidual

        wrapped = LowPassResidual(wrapped, float(residual["action_tau"]), residual["hold_steps"])
    return wrapped


def trained_spaces(
    config: Mapping[str, Any], env_id: str, env_kwargs: Mapping[str, Any]
) -> tuple[gym.Space, gym.Space]:
    """``(observation_space, action_space)`` of the env a run trained on, from its config.json.

    The env is the one ``config.json`` names (``env_id``, ``env_kwargs``, the residual wrapper);
    a config without ``env_id`` (not written by smcspo-train) falls back to the env to act in.
    """
    trained_id = config.get("env_id") or env_id
    kwargs = config.get("env_kwargs") if "env_id" in config else env_kwargs
    env = wrap_env(gym.make(trained_id, **(kwargs or {})), config["residual"])
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()
