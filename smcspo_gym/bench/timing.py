"""Sections 2 to 4: the env loops (closed loop, replayed torques) and the agents' timers.

:func:`closed_loop` records an agent's closed loop (its torques and observations);
:func:`replay_rate` times ``env.step`` on recorded torques; :func:`predict_timing` and
:func:`update_timing` time a controller's ``predict`` and an observer's ``update`` on a recorded
stream.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO
from smcspo_gym.episodes import predict_step, run_episode
from smcspo_gym.sim.simulator import quiet_stdout as _quiet_stdout


@dataclass
class Recording:
    """What an agent's closed loop saw and did in its first episode.

    Attributes:
        actions: The torques of the first episode (at most ``steps`` of them).
        observations: Every observation handed to the agent, in order (all episodes).
        seconds: Wall time of the fastest repeat, resets excluded.
        steps: Control steps per repeat.
        dt: Control period, s.
    """

    actions: list[np.ndarray]
    observations: list[np.ndarray]
    seconds: float
    steps: int
    dt: float


def closed_loop(
    env_id: str,
    agent_cls: type[SMCSPO] | type[SMC] | type[CTM],
    steps: int,
    repeats: int,
    **env_kwargs: Any,
) -> Recording:
    """Time ``steps`` control steps of env + agent, and record the first repeat.

    The env is ``gym.make(env_id, **env_kwargs)`` reset with seed 0; at every episode end it and
    the agent are reset (outside the timing).

    Args:
        env_id: The env id.
        agent_cls: ``SMCSPO``, ``SMC`` or ``CTM``.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.
        **env_kwargs: Env options.

    Returns:
        The recording.
    """
    with _quiet_stdout():
        env = gym.make(env_id, **env_kwargs)
    try:
        agent = agent_cls.from_env(env)
        actions: list[np.ndarray] = []
        observations: list[np.ndarray] = []
        best = math.inf
        for repeat in range(repeats):
            first = repeat == 0
            first_episode = first
            obs, _ = env.reset(seed=0)
            agent.reset()
            elapsed = 0.0
            start = time.perf_counter()
            for _ in range(steps):
                action, _ = agent.predict(obs)
                if first:
                    observations.append(obs)
                    if first_episode:
                        actions.append(action)
                obs, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    elapsed += time.perf_counter() - start
                    obs, _ = env.reset()
                    agent.reset()
                    first_episode = False
                    start = time.perf_counter()
            elapsed += time.perf_counter() - start
            best = min(best, elapsed)
        return Recording(actions, observations, best, steps, float(env.unwrapped.dt))
    finally:
        env.close()


def replay_rate(
    env_id: str, actions: Sequence[np.ndarray], steps: int, repeats: int, **env_kwargs: Any
) -> float:
    """Steps/s of ``gym.make(env_id, **env_kwargs).step`` replaying recorded torques.

    The env is reset (outside the timing) at every episode end and whenever the recorded
    episode runs out, so each replayed episode starts where the recorded one did.

    Args:
        env_id: The env id.
        actions: One recorded episode of torques.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.
        **env_kwargs: Env options.

    Returns:
        Env steps per second.
    """
    with _quiet_stdout():
        env = gym.make(env_id, **env_kwargs)
    try:
        step = env.step
        best = math.inf
        for _ in range(repeats):
            env.reset(seed=0)
            index = 0
            elapsed = 0.0
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = step(actions[index])
                index += 1
                if terminated or truncated or index == len(actions):
                    elapsed += time.perf_counter() - start
                    env.reset(seed=0)
                    index = 0
                    start = time.perf_counter()
            elapsed += time.perf_counter() - start
            best = min(best, elapsed)
        return steps / best
    finally:
        env.close()


def predict_timing(
    make_agent: Callable[[], Any], observations: Sequence[np.ndarray], repeats: int
) -> tuple[float, float]:
    """Mean and p99 time of ``predict`` over recorded observations, us.

    Each repeat builds a fresh agent and replays every observation, each ``predict`` called as
    the evaluation loop calls it (:func:`smcspo_gym.episodes.predict_step`: ``episode_start``
    true at the first observation, false after, ``deterministic=True``, the state passed back);
    the repeat with the lowest mean is reported.

    Args:
        make_agent: Builds the agent.
        observations: The observations, in the order the agent saw them.
        repeats: Repeats.

    Returns:
        ``(mean_us, p99_us)``.
    """
    best: tuple[float, float] = (math.inf, math.inf)
    clock = time.perf_counter_ns
    for _ in range(repeats):
        agent = make_agent()
        samples = np.empty(len(observations))
        state = None
        for i, obs in enumerate(observations):
            start = clock()
            _, state = predict_step(agent, obs, state, i == 0)
            samples[i] = clock() - start
        mean = float(np.mean(samples)) / 1e3
        if mean < best[0]:
            best = (mean, float(np.percentile(samples, 99)) / 1e3)
    return best


def update_timing(
    make_observer: Callable[[], Any],
    positions: Sequence[np.ndarray],
    torques: Sequence[np.ndarray],
    repeats: int,
) -> float:
    """Mean time of an observer's ``update(q_meas, u)`` over a recorded stream, us.

    Each repeat builds a fresh observer, resets it at ``positions[0]`` and times
    ``update(positions[k], torques[k - 1])`` for every later sample (the protocol of
    :mod:`agents.observers`); the repeat with the lowest mean is reported.
    """
    best = math.inf
    clock = time.perf_counter_ns
    count = min(len(positions), len(torques) + 1)
    for _ in range(repeats):
        ob = make_observer()
        ob.reset(positions[0])
        update = ob.update
        samples = np.empty(count - 1)
        for k in range(1, count):
            q, u = positions[k], torques[k - 1]
            start = clock()
            update(q, u)
            samples[k - 1] = clock() - start
        best = min(best, float(np.mean(samples)) / 1e3)
    return best


#: The methods by which a law advances its observer one sample (``advance_accel``: the
#: SMC/CTM laws' fast path, no estimate built; ``update_accel``; ``update``).
UPDATE_METHODS = ("update", "update_accel", "advance_accel")


@dataclass
class EvalLoop:
    """The evaluation loop timed: ``run_episode`` with an agent, and the calls inside it.

    Attributes:
        seconds: Wall time of the fastest ``run_episode`` (reset and recording included), s.
        steps: Control steps of that episode.
        dt: Control period, s.
        predict_us: Every ``predict`` call of one more episode, us (timed as ``run_episode``
            makes it: the agent's own ``predict`` wrapped by a timer).
    """

    seconds: float
    steps: int
    dt: float
    predict_us: np.ndarray


class _Timed:
    """Wraps a bound method: times each outermost call (nested calls count once), in ns."""

    def __init__(self, method: Callable[..., Any], samples: list[int], depth: list[int]) -> None:
        self.method, self.samples, self.depth = method, samples, depth

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self.depth[0]:
            return self.method(*args, **kwargs)
        self.depth[0] = 1
        start = time.perf_counter_ns()
        try:
            return self.method(*args, **kwargs)
        finally:
            self.samples.append(time.perf_counter_ns() - start)
            self.depth[0] = 0


def time_calls(obj: Any, names: Sequence[str], run: Callable[[], Any]) -> np.ndarray:
    """The time of every call of ``obj``'s methods ``names`` made while ``run()`` runs, us.

    The methods are wrapped on the instance (so the caller's own calls are timed, with the
    arguments it passes) and restored after; a call of one inside another counts once.
    """
    samples: list[int] = []
    depth = [0]
    wrapped = [n for n in names if callable(getattr(obj, n, None))]
    for name in wrapped:
        setattr(obj, name, _Timed(getattr(obj, name), samples, depth))
    try:
        run()
    finally:
        for name in wrapped:
            delattr(obj, name)
    return np.asarray(samples, dtype=float) / 1e3


def _episode_env(env_id: str, steps: int, **env_kwargs: Any) -> gym.Env:
    """``gym.make(env_id)`` with episodes of ``steps`` control steps, default options else."""
    with _quiet_stdout():
        probe = gym.make(env_id)
        hz = float(probe.unwrapped.control_hz)
        probe.close()
        return gym.make(env_id, episode_seconds=steps / hz, **env_kwargs)


def eval_loop(
    env_id: str, make_agent: Callable[[gym.Env], Any], steps: int, repeats: int
) -> EvalLoop:
    """Time ``run_episode`` (the evaluation loop, every step recorded) with an agent.

    The env has its default options and episodes of ``steps`` control steps; each repeat is one
    ``run_episode(env, agent, seed=0)``, the fastest is reported; one more episode times every
    ``predict`` call inside it.
    """
    env = _episode_env(env_id, steps)
    try:
        agent = make_agent(env)
        best, count = math.inf, 0
        for _ in range(repeats):
            start = time.perf_counter()
            trace = run_episode(env, agent, 0)
            best = min(best, time.perf_counter() - start)
            count = trace.steps
        predict = time_calls(agent, ("predict",), lambda: run_episode(env, agent, 0))
        return EvalLoop(best, count, float(env.unwrapped.dt), predict)
    finally:
        env.close()


def observer_in_loop(
    env_id: str, make_agent: Callable[[gym.Env], Any], steps: int, repeats: int
) -> float:
    """Mean time of the agent's observer's ``update`` as the agent calls it in ``run_episode``, us.

    The observer's :data:`UPDATE_METHODS` (whichever the law calls, with the arguments it
    passes) are timed over one episode per repeat; the repeat with the lowest mean is reported.

    Raises:
        RuntimeError: If the agent called none of them (a law that advances its observer by
            another method, which this timer would then miss).
    """
    env = _episode_env(env_id, steps)
    try:
        agent = make_agent(env)
        best = math.inf
        for _ in range(repeats):
            samples = time_calls(agent.observer, UPDATE_METHODS, lambda: run_episode(env, agent, 0))
            if not len(samples):
                raise RuntimeError(
                    f"{type(agent).__name__} called none of its observer's {UPDATE_METHODS}"
                )
            best = min(best, float(np.mean(samples)))
        return best
    finally:
        env.close()
