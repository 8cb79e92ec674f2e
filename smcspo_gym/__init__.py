"""smcspo-gym: the SMCSPO paper's robot arms (Moura, Elmali and Olgac 1997) as Gymnasium envs.

Importing the package registers ``SCARA-v0`` (Section 8) and ``PUMA560-v0`` (Section 9).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

import gymnasium as gym

try:
    __version__ = version("smcspo-gym")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

ENV_IDS: tuple[str, ...] = ("SCARA-v0", "PUMA560-v0")


def make_tracking_env(robot: str, **kwargs: Any) -> gym.Env:
    """Entry point of the registered ids: an ArmTrackingEnv in a TimeLimit of its episode."""
    from gymnasium.wrappers import TimeLimit

    from smcspo_gym.envs.tracking import ArmTrackingEnv

    env = ArmTrackingEnv(robot, **kwargs)
    return TimeLimit(env, max_episode_steps=env.max_episode_steps)


def register() -> None:
    """Register the ids with Gymnasium (idempotent)."""
    for env_id, robot in zip(ENV_IDS, ("SCARA", "PUMA560")):
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="smcspo_gym:make_tracking_env",
                kwargs={"robot": robot},
                disable_env_checker=False,
            )


register()

__all__ = ["ENV_IDS", "__version__", "make_tracking_env", "register"]
