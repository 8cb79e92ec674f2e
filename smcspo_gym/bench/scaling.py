"""Section 5, scaling: an ``AsyncVectorEnv`` with 1 and 2 workers, and processes with an env each.

:func:`vector_rate` measures the vector env (its pipes included); :func:`process_rate` the
same replay in separate processes with no traffic per step: how the env itself scales.
"""

from __future__ import annotations

import functools
import math
import multiprocessing
import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym.bench.timing import replay_rate
from smcspo_gym.sim.simulator import quiet_stdout as _quiet_stdout


def _qualified(env_id: str) -> str:
    """``smcspo_gym:<id>``: makes the id resolvable in a worker under any start method."""
    return f"smcspo_gym:{env_id}"


def vector_rate(
    env_id: str, workers: int, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> float:
    """Env steps/s, all workers together, of a ``gymnasium.vector.AsyncVectorEnv``.

    Every worker replays the recorded episode. With the vector env's next-step autoreset, the
    step after an episode end resets that worker, and its replay starts over.

    Args:
        env_id: The env id.
        workers: Number of worker processes.
        actions: One recorded episode of torques.
        steps: Vector steps per repeat (each is ``workers`` env steps).
        repeats: Repeats; the fastest is reported.

    Returns:
        Env steps per second (``workers * steps / seconds``).
    """
    make = functools.partial(gym.make, _qualified(env_id))
    with _quiet_stdout():
        venv = gym.vector.AsyncVectorEnv([make] * workers)
    try:
        table = np.stack(list(actions))
        best = math.inf
        for _ in range(repeats):
            venv.reset(seed=0)
            index = np.zeros(workers, dtype=int)
            restart = np.zeros(workers, dtype=bool)
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = venv.step(table[index])
                # A worker whose last step ended its episode has just been reset.
                index = np.where(restart, 0, (index + 1) % len(table))
                restart = terminated | truncated
            best = min(best, time.perf_counter() - start)
        return workers * steps / best
    finally:
        venv.close()


def _replay_in_process(
    env_id: str,
    actions: list[np.ndarray],
    steps: int,
    repeats: int,
    barrier: Any,
    results: Any,
) -> None:
    """A worker of :func:`process_rate`: wait for the others, then time a replay."""
    barrier.wait()
    results.put(replay_rate(env_id, actions, steps, repeats))


def process_rate(
    env_id: str, workers: int, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> float:
    """Env steps/s, all processes together, of ``workers`` processes stepping envs of their own.

    Each process runs :func:`replay_rate` on its own env (no pipe traffic per step); a barrier
    starts their timed loops together. The sum of their rates is what the machine gives when
    the envs run side by side: the env's own scaling, without a vector env's inter-process
    round trip at every step.

    Args:
        env_id: The env id.
        workers: Number of processes.
        actions: One recorded episode of torques.
        steps: Control steps per repeat and process.
        repeats: Repeats; each process reports its fastest.

    Returns:
        Env steps per second, summed over the processes.
    """
    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(workers)
    results = context.Queue()
    processes = [
        context.Process(
            target=_replay_in_process,
            args=(env_id, list(actions), steps, repeats, barrier, results),
            daemon=True,
        )
        for _ in range(workers)
    ]
    for process in processes:
        process.start()
    try:
        rates = [results.get(timeout=600) for _ in processes]
    finally:
        for process in processes:
            process.join(timeout=60)
            if process.is_alive():
                process.kill()
    return float(sum(rates))
