"""``smcspo-train --protocol track-v1``'s training episodes: the protocol's cells, unseen seeds.

At every reset, :class:`ProtocolEpisodes` draws one of the protocol's conditions and one of its
reference families uniformly, and a training seed from
:data:`~smcspo_gym.benchmark.track_v1.TRAINING_SEEDS` (disjoint from the evaluation seeds), and
draws the reference with the protocol's own function
(:func:`~smcspo_gym.benchmark.references.draw_reference`), as an evaluation episode does
(:mod:`smcspo_gym.benchmark.episode`). The conditions that are construction options (the delay,
the lag, the noise) cannot change at a reset, so the wrapper holds one env per condition, made
at its first use, and steps the one drawn; the payload and the reference are reset options.
Every episode is the protocol's length (``episode_seconds``). The draws come from the wrapper's
own generator, seeded by ``reset(seed=...)``.

Importing this module registers the source of ``track-v1`` with the RL layer
(:func:`smcspo_gym.rl.episode_sources.register_episode_source`).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.benchmark.references import draw_reference
from smcspo_gym.benchmark.track_v1 import PROTOCOLS, TRAINING_SEEDS, Protocol
from smcspo_gym.rl.episode_sources import register_episode_source

__all__ = ["ProtocolEpisodes", "ProtocolSource", "training_draw"]


def training_draw(proto: Protocol, rng: np.random.Generator) -> tuple[str, str, int]:
    """``(condition, reference family, training seed)`` of one training episode."""
    condition = proto.conditions[int(rng.integers(len(proto.conditions)))].name
    family = proto.references[int(rng.integers(len(proto.references)))].name
    seed = int(rng.integers(TRAINING_SEEDS.start, TRAINING_SEEDS.stop))
    return condition, family, seed


class ProtocolEpisodes(gym.Wrapper):
    """A training env whose every episode is a fresh draw of the protocol's cells.

    Args:
        proto: The protocol.
        env_id: The arm (one of the protocol's).
        env_kwargs: Env options over each condition's (``--set``, the reward's options).
    """

    def __init__(self, proto: Protocol, env_id: str, env_kwargs: dict[str, Any]) -> None:
        proto.arm(env_id)  # an arm of the protocol, or ValueError
        self.proto, self.env_id, self.env_kwargs = proto, env_id, dict(env_kwargs)
        self._envs: dict[str, gym.Env] = {}
        super().__init__(self._env(proto.conditions[0].name))
        self._rng = np.random.default_rng()
        self.last_draw: tuple[str, str, int] | None = None

    def _env(self, condition: str) -> gym.Env:
        if condition not in self._envs:
            options = self.proto.env_options(self.env_id, condition)
            options.pop("payload_kg", None)  # a reset option: set at every reset
            self._envs[condition] = gym.make(self.env_id, **(self.env_kwargs | options))
        return self._envs[condition]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Draw a condition, a family and a training seed, then reset that condition's env.

        ``info["protocol_draw"]`` says which ``(condition, family, seed)``.
        """
        if seed is not None:
            self._rng = np.random.default_rng([seed, 2])
        condition, family, ref_seed = self.last_draw = training_draw(self.proto, self._rng)
        first = condition not in self._envs
        self.env = self._env(condition)
        base = self.env.unwrapped
        start = np.asarray(base.spec_robot.reference()(0.0)[0], float)
        ref = draw_reference(
            self.proto, self.env_id, family, ref_seed, start, base.sim.lower, base.sim.upper
        )
        payload = self.proto.env_options(self.env_id, condition).get("payload_kg", 0.0)
        chosen = {
            **(options or {}),
            "trajectory": base.spec_robot.reference() if ref is None else ref,
            "payload_kg": float(payload),
        }
        # A condition's env met for the first time gets a seed of the wrapper's draws.
        env_seed = seed if seed is not None else int(self._rng.integers(2**31)) if first else None
        obs, info = self.env.reset(seed=env_seed, options=chosen)
        return obs, info | {"protocol_draw": self.last_draw}

    def close(self) -> None:
        """Close every condition's env."""
        for env in self._envs.values():
            env.close()
        self._envs.clear()


class ProtocolSource:
    """A protocol's source of training episodes (an ``EpisodeSource`` of the RL layer)."""

    def __init__(self, proto: Protocol) -> None:
        self.proto = proto

    def make(self, env_id: str, env_kwargs: dict[str, Any], start: np.ndarray) -> gym.Env:
        """A :class:`ProtocolEpisodes` on ``env_id``."""
        return ProtocolEpisodes(self.proto, env_id, env_kwargs)

    def episode_options(self) -> dict[str, Any]:
        """The protocol's episode length."""
        return {"episode_seconds": self.proto.episode_seconds}

    def describe(self, env_id: str) -> dict[str, Any]:
        """The protocol, its families, conditions and training seeds, for ``config.json``."""
        self.proto.arm(env_id)
        return {
            "protocol": self.proto.version,
            "arm": env_id,
            "references": [r.name for r in self.proto.references],
            "conditions": [c.name for c in self.proto.conditions],
            "episode_seconds": self.proto.episode_seconds,
            "training_seeds": [TRAINING_SEEDS.start, TRAINING_SEEDS.stop],
            "evaluation_seeds": list(self.proto.seeds),
            "draw": "condition and family uniform per episode; training seed uniform in "
            "training_seeds (half-open), disjoint from evaluation_seeds",
        }


for _name, _proto in PROTOCOLS.items():
    register_episode_source(_name, ProtocolSource(_proto))
