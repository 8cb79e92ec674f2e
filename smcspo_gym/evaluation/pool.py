"""``smcspo-eval``'s episodes on the machine's cores: independent episodes in worker processes.

Every episode of ``smcspo-eval`` (each run's seeds, each point of the eq. (47) sweep) is
independent of the others: it builds its env and agent from plain data (a
:class:`~smcspo_gym.evaluation.records.Run` or the sweep's options) and resets under its seed,
and an env's episode under a seed is exactly the same in a fresh env as in a reused one. So
:class:`Pool` runs them in ``workers`` processes started with ``spawn`` (no forked PyBullet
state), as the sweep's local backend does, and gives the results back in the order of the
tasks: the numbers are bit-identical to a run on one core (``tests/evaluation/test_pool.py``).

With ``workers=1`` nothing is started: the tasks run here, one after another.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["Pool", "available_cores"]

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


def _quiet_worker() -> None:
    """A worker ignores SIGINT: the parent answers a Ctrl-C (and ends the workers) alone."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


class Pool:
    """Runs tasks on ``workers`` processes, results in task order; a tqdm bar if ``progress``.

    Use as a context manager: the processes are started at the first :meth:`map` with more
    than one task and ended on exit.
    """

    def __init__(self, workers: int | None = None, progress: bool = False) -> None:
        self.workers = available_cores() if workers is None else int(workers)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        self.progress = progress
        self._executor: Any = None

    def __enter__(self) -> Pool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End the worker processes (at once if an exception is on its way)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def _pool(self) -> Any:
        if self._executor is None:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            self._executor = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_quiet_worker,
            )
        return self._executor

    def map(self, fn: Callable[[T], R], tasks: Sequence[T], desc: str = "smcspo-eval") -> list[R]:
        """``[fn(t) for t in tasks]``, on the workers; ``fn`` must be a module-level function."""
        from tqdm import tqdm

        tasks = list(tasks)
        with tqdm(
            total=len(tasks),
            disable=not self.progress,
            unit="episode",
            desc=desc,
            dynamic_ncols=True,
        ) as bar:
            if self.workers == 1 or len(tasks) <= 1:
                results = []
                for task in tasks:
                    results.append(fn(task))
                    bar.update()
                return results
            from concurrent.futures import as_completed

            futures = [self._pool().submit(fn, task) for task in tasks]
            try:
                for future in as_completed(futures):
                    future.result()  # an episode's error stops the whole evaluation here
                    bar.update()
            except BaseException:
                for future in futures:
                    future.cancel()
                raise
            return [f.result() for f in futures]
