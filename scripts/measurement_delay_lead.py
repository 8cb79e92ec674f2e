"""The figures of docs/conditions.md: SMC, SMCSPO and a measurement delay on PUMA560-v0.

For each delay ``d``, the RMS error of joint 1 and a least-squares fit of its error to the
reference velocity, ``e1 = c qd_ref1`` (a lag of ``-c`` seconds), for SMC as the env observes it,
for SMC with the reference delayed as much as the reading (:class:`MatchedReference`), and for
SMCSPO. Usage: ``python scripts/measurement_delay_lead.py [SECONDS] [DELAYS]`` (default 4 s and
0,1,2,4).
"""

from __future__ import annotations

import sys
from typing import Any

import gymnasium as gym
import numpy as np

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import SMC, SMCSPO
from smcspo_gym.episodes import Trace, run_episode, summarise

WINDOW_START = 1.0


class MatchedReference(gym.ObservationWrapper):
    """Delay the reference parts of the observation by ``d`` steps too, like the reading."""

    def __init__(self, env: gym.Env, d: int) -> None:
        super().__init__(env)
        self.d = d
        self.n = env.unwrapped.spec_robot.n_joints
        self._history: list[np.ndarray] = []

    def reset(self, **kwargs: Any) -> Any:
        self._history = []
        return super().reset(**kwargs)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        n = self.n
        self._history = [*self._history, observation[n : 4 * n].copy()][-(self.d + 1) :]
        out = observation.copy()
        out[n : 4 * n] = self._history[0]  # the reference of the reading's own instant
        return out


def lag_fit(trace: Trace, joint: int = 0) -> tuple[float, float]:
    """``(c, share)``: ``e = c qd_ref`` by least squares in the window, and the share of ``e^2``."""
    m = trace.time >= WINDOW_START
    e = trace.q[m, joint] - trace.q_ref[m, joint]
    v = trace.qd_ref[m, joint]
    c = float(np.dot(e, v) / np.dot(v, v))
    return c, 1.0 - float(np.mean((e - c * v) ** 2) / np.mean(e**2))


def episode(agent: str, delay: int, seconds: float, matched: bool = False) -> Trace:
    """One PUMA560-v0 episode (seed 0, nominal ``paper``) of ``smc`` or ``smcspo``."""
    smc = agent == "smc"
    env = gym.make(
        "PUMA560-v0", episode_seconds=seconds, measurement_delay=delay, velocity_sensor=smc
    )
    try:
        controller = (SMC if smc else SMCSPO).from_env(env, nominal="paper")
        wrapped = MatchedReference(env, delay) if matched and delay else env
        return run_episode(wrapped, controller, 0)
    finally:
        env.close()


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 4.0
    delays = [int(d) for d in sys.argv[2].split(",")] if len(sys.argv) > 2 else [0, 1, 2, 4]
    for agent, matched in (("smc", False), ("smc", True), ("smcspo", False)):
        cells = []
        for d in delays:
            trace = episode(agent, d, seconds, matched)
            rms = summarise([trace], WINDOW_START).rms_error[0]
            c, share = lag_fit(trace)
            cells.append(f"d={d}: {1e3 * rms:.2f} mrad, c={1e3 * c:+.2f} mrad/(rad/s) {share:.0%}")
        name = f"{agent}{' (reference delayed too)' if matched else ''}"
        print(f"{name:<32}" + " | ".join(cells))


if __name__ == "__main__":
    main()
