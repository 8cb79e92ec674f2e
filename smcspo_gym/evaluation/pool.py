"""``smcspo-eval``'s episodes on the machine's cores: independent episodes in worker processes.

Every episode of ``smcspo-eval`` (each run's seeds, each point of the eq. (47) sweep) is
independent of the others: it builds its env and agent from plain data (a
:class:`~smcspo_gym.evaluation.records.Run` or the sweep's options) and resets under its seed,
and an env's episode under a seed is exactly the same in a fresh env as in a reused one. So
:class:`Pool` runs them in ``workers`` processes started with ``spawn`` (no forked PyBullet
state), as the sweep's local backend does, and gives the results back in the order of the
tasks: the numbers are bit-identical to a run on one core (``tests/evaluation/test_pool.py``).

With ``workers=1`` nothing is started: the tasks run here, one after another.

Interruptions, as the sweep's local backend (:mod:`smcspo_gym.sweep.backends`, which uses the
two helpers below):

- a worker ignores SIGINT from its first instant (it is started under :func:`sigint_ignored`),
  so a Ctrl-C in the terminal, which reaches the whole process group, is answered by the parent
  alone: it kills its workers at once (it does not wait for their episodes) and reports once;
- a worker whose parent is gone (``kill -9``, a CI timeout) exits within a second
  (:func:`exit_with_parent`), instead of running its queue to the end at full CPU while it
  holds the parent's stdout and stderr open.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

__all__ = ["Pool", "available_cores", "exit_with_parent", "sigint_ignored"]

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while worker processes are started (in the main thread; elsewhere a no-op).

    A started process inherits an ignored signal, and Python keeps it ignored (it installs its
    ``KeyboardInterrupt`` handler only over the default), so a Ctrl-C during a worker's start-up
    does not print a traceback from its imports either.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def exit_with_parent(poll: float = 0.5) -> None:
    """In a worker process: exit at once when the parent process is gone.

    A daemon thread waits on the parent's sentinel (``multiprocessing.parent_process()``, a
    spawned child's handle on its parent) and ends the process with ``os._exit`` when it fires,
    whatever the main thread is running (an episode is not waited for: its row has no reader).
    Where there is no such sentinel it polls ``os.getppid()`` every ``poll`` seconds instead. A
    no-op in a process that was not started by :mod:`multiprocessing`.
    """
    import multiprocessing

    parent = multiprocessing.parent_process()
    if parent is None:
        return
    start = os.getppid()

    def watch() -> None:
        try:
            from multiprocessing.connection import wait

            wait([parent.sentinel])
        except (AttributeError, OSError, ValueError):  # no sentinel: poll the parent's pid
            import time

            while os.getppid() == start:
                time.sleep(poll)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _quiet_worker() -> None:
    """A worker ignores SIGINT (the parent answers a Ctrl-C alone) and dies with its parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with_parent()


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

    def __exit__(self, kind: object, *exc: object) -> None:
        self.close(now=kind is not None)

    def close(self, now: bool = False) -> None:
        """End the worker processes: after their tasks, or killed at once if ``now``.

        ``now`` is what leaving the ``with`` block on an exception does (a Ctrl-C): the workers'
        episodes are not waited for, so the parent exits within a second whatever they run.
        """
        if self._executor is None:
            return
        executor, self._executor = self._executor, None
        if now:
            # concurrent.futures has no public way to stop a running task (Python 3.14 adds
            # terminate_workers()); its processes are in _processes, pid -> Process.
            for process in list((getattr(executor, "_processes", None) or {}).values()):
                with contextlib.suppress(OSError, ValueError):
                    process.kill()
            executor.shutdown(wait=False, cancel_futures=True)
            return
        executor.shutdown(wait=True, cancel_futures=True)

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

            with sigint_ignored():  # the workers start at the submits: they inherit SIG_IGN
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

    def each(self, fn: Callable[[T], R], tasks: Sequence[T]) -> Iterator[tuple[int, R]]:
        """``(index, fn(tasks[index]))`` for every task, in the order they finish.

        For a caller that keeps each result as it arrives (``--suite frontier``'s rows, kept for
        ``--resume``); with one worker the tasks run here, in order. No progress bar: the caller
        counts what it wants (agents, not tasks).
        """
        tasks = list(tasks)
        if self.workers == 1 or len(tasks) <= 1:
            for index, task in enumerate(tasks):
                yield index, fn(task)
            return
        from concurrent.futures import as_completed

        with sigint_ignored():  # the workers start at the submits: they inherit SIG_IGN
            futures = {self._pool().submit(fn, task): i for i, task in enumerate(tasks)}
        try:
            for future in as_completed(futures):
                yield futures[future], future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
