"""The recorded SMCSPO episode: its ``(q_meas, u)`` stream and the truth (:class:`Stream`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from agents import SMCSPO
from smcspo_gym.episodes import Trace, run_episode


class _Recorder:
    """Wraps an agent; records the measured positions of every observation it is given."""

    def __init__(self, agent: Any, n: int) -> None:
        self.agent = agent
        self.n = n
        self.q_meas: list[np.ndarray] = []
        self.lambda_d = agent.lambda_d

    def reset(self) -> None:
        self.q_meas.clear()
        self.agent.reset()

    def predict(self, observation: np.ndarray, **kwargs: Any) -> Any:
        self.q_meas.append(np.array(observation[: self.n], dtype=float))
        return self.agent.predict(observation, **kwargs)

    @property
    def estimate(self) -> Any:
        return self.agent.estimate


@dataclass
class Stream:
    """A recorded SMCSPO episode: the ``(q_meas, u)`` stream and the truth, T control steps.

    Attributes:
        label: The condition's label.
        env_id: The env id.
        options: Its env options.
        trace: The episode's :class:`~smcspo_gym.episodes.Trace` (true ``q``, ``qd``,
            ``torque`` = ``u_k``, ``perturbation`` = ``Psi_k``, at / over ``t_k``).
        q_meas: The measured positions of the observations at ``t_k``, shape (T, n).
        model: The paper's nominal model (what the observers may know).
        dt: Control period, s.
        lambda_d: SMCSPO's (the paper's) pole location per joint, rad/s.
        resolution: The encoder resolution per joint, rad, or ``None`` (ideal positions).
        joint_names: The joints' names.
    """

    label: str
    env_id: str
    options: dict[str, Any]
    trace: Trace
    q_meas: np.ndarray
    model: Any
    dt: float
    lambda_d: np.ndarray
    resolution: np.ndarray | None
    joint_names: list[str]
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def record(label: str, env_id: str, options: Mapping[str, Any], seed: int = 0) -> Stream:
    """One SMCSPO closed-loop episode, its measured positions recorded alongside."""
    env = gym.make(env_id, **dict(options))
    try:
        agent = SMCSPO.from_env(env)
        recorder = _Recorder(agent, agent.n)
        trace = run_episode(env, recorder, seed)
        base = env.unwrapped
        q_meas = np.array(recorder.q_meas[: trace.steps])
        resolution = base.encoder.resolution
        return Stream(
            label=label,
            env_id=env_id,
            options=dict(options),
            trace=trace,
            q_meas=q_meas,
            model=base.nominal_model,
            dt=float(base.dt),
            lambda_d=np.asarray(agent.lambda_d, float).copy(),
            resolution=None if resolution is None else np.asarray(resolution, float).copy(),
            joint_names=list(base.spec_robot.joint_names),
        )
    finally:
        env.close()
