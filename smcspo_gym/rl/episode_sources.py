"""Where ``smcspo-train --protocol NAME`` gets its training episodes: a registry of sources.

The RL layer sits below the benchmark (docs/architecture.md), so it does not import a protocol;
the benchmark registers one source per protocol when :mod:`smcspo_gym.benchmark` is imported
(:mod:`smcspo_gym.benchmark.training`; ``smcspo-train`` imports it). A source builds the raw
training env of a run (before the residual wrapper and SB3's ``Monitor``), says the env options
of its episodes (their length) and describes itself for ``config.json``.
"""

from __future__ import annotations

from typing import Any, Protocol

import gymnasium as gym
import numpy as np

__all__ = ["EpisodeSource", "episode_source", "register_episode_source", "source_names"]


class EpisodeSource(Protocol):
    """What a protocol gives the training: its envs, episode options and description."""

    def make(self, env_id: str, env_kwargs: dict[str, Any], start: np.ndarray) -> gym.Env:
        """The raw training env (reference, condition and payload drawn at every reset)."""
        ...

    def episode_options(self) -> dict[str, Any]:
        """The env options every training episode has (``episode_seconds``)."""
        ...

    def describe(self, env_id: str) -> dict[str, Any]:
        """What ``config.json`` records of the training episodes."""
        ...


_SOURCES: dict[str, EpisodeSource] = {}


def register_episode_source(name: str, source: EpisodeSource) -> None:
    """Register the training-episode source of protocol ``name`` (the last one wins)."""
    _SOURCES[name] = source


def source_names() -> tuple[str, ...]:
    """The registered protocols."""
    return tuple(_SOURCES)


def episode_source(name: str) -> EpisodeSource:
    """The source of protocol ``name``.

    Raises:
        ValueError: For a protocol with no registered source, naming those there are.
    """
    if name not in _SOURCES:
        known = ", ".join(_SOURCES) or "none (import smcspo_gym.benchmark to register track-v1)"
        raise ValueError(f"unknown training protocol {name!r}; protocols are: {known}")
    return _SOURCES[name]
