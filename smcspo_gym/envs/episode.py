"""EpisodeTimeLimit: the one TimeLimit of the registered ids, agreeing with ``episode_seconds``.

``gym.make`` takes the episode length in two places that it never compares: its own
``max_episode_steps`` argument (a ``TimeLimit`` it adds outside the env) and the env's
``episode_seconds`` keyword (given to the env). The registered ids add this wrapper last (as
the spec's ``additional_wrappers``), so it sees both and leaves one ``TimeLimit``:

- neither given: the env's default episode (8 s);
- ``max_episode_steps=N`` only: ``N`` steps, and the env's ``episode_seconds`` becomes
  ``N / control_hz``;
- ``episode_seconds=s`` only: ``round(s * control_hz)`` steps;
- both, agreeing: that length; disagreeing: ``ValueError`` naming both.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import EnvSpec, WrapperSpec
from gymnasium.wrappers import TimeLimit

from smcspo_gym.envs.tracking import ArmTrackingEnv

ENTRY_POINT = "smcspo_gym.envs.episode:EpisodeTimeLimit"


def wrapper_spec() -> WrapperSpec:
    """The spec entry that makes ``gym.make`` add :class:`EpisodeTimeLimit`."""
    return WrapperSpec(name="EpisodeTimeLimit", entry_point=ENTRY_POINT, kwargs={})


class EpisodeTimeLimit(TimeLimit):
    """A ``TimeLimit`` at the env's episode length, replacing one that ``gym.make`` added.

    Args:
        env: The env as ``gym.make`` built it: an :class:`ArmTrackingEnv` under Gymnasium's
            wrappers, outermost possibly a ``TimeLimit`` from ``max_episode_steps``.

    Raises:
        ValueError: If ``max_episode_steps`` and ``episode_seconds`` were both given and
            disagree (the env is closed first).
        TypeError: If ``env`` is not an :class:`ArmTrackingEnv` under its wrappers.
    """

    def __init__(self, env: gym.Env) -> None:
        base = env.unwrapped
        if not isinstance(base, ArmTrackingEnv):
            raise TypeError(f"EpisodeTimeLimit wraps an ArmTrackingEnv, got {base!r}")
        if isinstance(env, TimeLimit):  # gym.make(..., max_episode_steps=N)
            steps = int(env._max_episode_steps)
            env = env.env
            kwargs = base.spec.kwargs if base.spec is not None else {}
            if "episode_seconds" in kwargs and steps != base.max_episode_steps:
                base.close()
                raise ValueError(
                    f"max_episode_steps={steps} and episode_seconds={kwargs['episode_seconds']!r} "
                    f"disagree: at control_hz {base.control_hz:g} Hz, "
                    f"{kwargs['episode_seconds']!r} s is {base.max_episode_steps} steps and "
                    f"{steps} steps are {steps / base.control_hz:g} s; pass only one of them"
                )
            base._set_episode_steps(steps)
        super().__init__(env, max_episode_steps=base.max_episode_steps)
        self._saved_kwargs: dict[str, Any] = {}  # recreated from the spec as EpisodeTimeLimit(env)

    @property
    def spec(self) -> EnvSpec | None:
        """The env's spec with this episode length and this wrapper: ``gym.make`` can redo it."""
        if self._cached_spec is None:
            spec = super().spec
            if spec is not None and wrapper_spec() not in spec.additional_wrappers:
                spec.additional_wrappers = (*spec.additional_wrappers, wrapper_spec())
            self._cached_spec = spec
        return self._cached_spec
