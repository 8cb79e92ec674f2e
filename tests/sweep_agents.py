"""Agent factories for tests/evaluation/test_sweep.py (``sweep_agents:NAME``; tests/ on the path).

Not collected by pytest (no ``test_`` prefix); imported by the sweep's workers.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from agents import SMCSPO


def smcspo(env: Any) -> SMCSPO:
    """The paper's SMCSPO, built as smcspo-eval builds it: the same rows as agent ``smcspo``."""
    return SMCSPO.from_env(env, nominal="paper")


class _Faulty:
    """Zero torque for a few steps, then a fault."""

    def __init__(self, env: Any, fault: str) -> None:
        self.n = env.action_space.shape[0]
        self.fault = fault
        self.steps = 0

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic=True):
        self.steps += 1
        if self.steps > 3:
            if self.fault == "raise":
                raise RuntimeError("boom at step 4")
            if self.fault == "hang":
                while True:  # a hung agent: only a kill from outside ends it
                    time.sleep(1.0)
            os._exit(3)  # the worker process dies, as in a segfault
        return np.zeros(self.n), state


def raises(env: Any) -> _Faulty:
    """An agent whose ``predict`` raises at its fourth step."""
    return _Faulty(env, "raise")


def dies(env: Any) -> _Faulty:
    """An agent that kills its worker process (``os._exit(3)``) at its fourth step."""
    return _Faulty(env, "exit")


def hangs(env: Any) -> _Faulty:
    """An agent that hangs for ever at its fourth step."""
    return _Faulty(env, "hang")


def not_an_agent(env: Any) -> int:
    """A factory that returns something without ``predict``."""
    return 42


NOT_CALLABLE = 3
