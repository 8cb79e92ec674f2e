"""Agent factories for the bring-your-own tests (``smcspo-eval --agents tests.byo_agents:NAME``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents import CTM


class PlainCTM:
    """CTM on the ESO behind a plain ``predict(observation) -> torques`` (no SB3 keywords)."""

    def __init__(self, env: Any) -> None:
        self.inner = CTM.from_env(env, observer="eso")
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1
        self.inner.reset()

    def predict(self, observation: np.ndarray) -> np.ndarray:
        return self.inner.predict(observation)[0]

    @property
    def estimate(self) -> Any:
        return self.inner.estimate


def plain_ctm(env: Any) -> PlainCTM:
    """A working factory: CTM on the ESO, position-only."""
    return PlainCTM(env)


def sb3_adrc(env: Any) -> CTM:
    """A working factory returning the built-in agent itself (SB3's predict protocol)."""
    return CTM.from_env(env, observer="eso")


def raises(env: Any) -> Any:
    """A factory that fails."""
    raise RuntimeError("no agent for this env")


def no_predict(env: Any) -> object:
    """A factory whose result has no predict."""
    return object()


NOT_CALLABLE = 42


class _Bad:
    """An agent whose torques are ``action`` (NaN, or the wrong shape)."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = action

    def predict(self, observation: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, None]:
        return self.action, None


def nan_torques(env: Any) -> _Bad:
    """A factory whose agent commands NaN torques."""
    return _Bad(np.full(env.action_space.shape, np.nan))


def wrong_shape(env: Any) -> _Bad:
    """A factory whose agent commands one torque too many."""
    return _Bad(np.zeros(env.action_space.shape[0] + 1))
