"""smcspo-gym: the SMCSPO paper's robot arms (Moura, Elmali and Olgac 1997) as Gymnasium envs.

Importing the package registers ``SCARA-v0`` (Section 8) and ``PUMA560-v0`` (Section 9), and
serves the module paths that moved in 0.2 (``smcspo_gym.env``, ...) from one table,
:data:`smcspo_gym._deprecated.MOVED`, with a ``DeprecationWarning``.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version
from typing import Any

import gymnasium as gym

from smcspo_gym import _deprecated

try:
    __version__ = version("smcspo-gym")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

ENV_IDS: tuple[str, ...] = ("SCARA-v0", "PUMA560-v0")


def make_tracking_env(robot: str, **kwargs: Any) -> gym.Env:
    """Entry point of the registered ids: a bare ArmTrackingEnv.

    The episode's ``TimeLimit`` is added by ``gym.make`` as the spec's last wrapper,
    :class:`~smcspo_gym.envs.episode.EpisodeTimeLimit`, which reconciles ``gym.make``'s
    ``max_episode_steps`` with the env's ``episode_seconds``.
    """
    from smcspo_gym.envs.tracking import ArmTrackingEnv

    return ArmTrackingEnv(robot, **kwargs)


def register() -> None:
    """Register the ids with Gymnasium (idempotent).

    The specs carry no ``max_episode_steps`` of their own: the episode length is the env's
    (``episode_seconds``, default 8 s) unless ``gym.make(..., max_episode_steps=N)`` gives one;
    ``env.spec.max_episode_steps`` of a made env reports the length in force.
    """
    from smcspo_gym.envs.episode import wrapper_spec

    for env_id, robot in zip(ENV_IDS, ("SCARA", "PUMA560")):
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="smcspo_gym:make_tracking_env",
                kwargs={"robot": robot},
                disable_env_checker=False,
                additional_wrappers=(wrapper_spec(),),
            )


register()
_deprecated.install()

__all__ = ["ENV_IDS", "__version__", "make_tracking_env", "register"]
