"""Where a sweep's cells run: a local process pool, or Ray (a local instance or a cluster).

Both run whole episodes per task (:func:`smcspo_gym.sweep.cells.run_cell`: the cell goes in,
its row comes out) and hand each row to ``on_row`` as it arrives, in the parent process, which
alone writes the files. Both give the same rows for the same cells (all but ``wall_seconds``).

- :class:`LocalBackend`: ``workers`` processes started with ``spawn`` (no forked PyBullet or
  thread state), each fed one cell at a time through its own pipe. The parent waits on the pipes
  and on the processes' sentinels, so it knows which cell each worker holds: a worker that dies
  (a segfault, ``os._exit``, the OOM killer) makes that cell a failed row with the exit code,
  and a new worker takes its place. This is why it is not ``concurrent.futures``, whose pool is
  broken as a whole by one dead worker, without telling which task killed it. A worker whose
  parent is gone (killed) finds its pipe closed and exits without writing anything. A worker
  that holds its cell longer than the episode timeout (:func:`episode_timeout`; a hung agent)
  is killed, and its cell is a failed row saying so.
- :class:`RayBackend`: one Ray task per cell (``num_cpus=1``, no retries); each task makes its
  own env and PyBullet connection in its worker. Ray is imported only here, with a clear error
  if the ``[sweep]`` extra is missing. A task whose worker dies is a failed row with Ray's error.
  A cluster ``address`` is probed with a plain TCP connect (:func:`probe_ray_address`, a few
  seconds at most) when the backend is made, and :meth:`RayBackend.connect` joins it before the
  sweep writes anything: a dead address is one error, not minutes of Ray's GCS retries after
  ``sweep.json`` and ``episodes.csv`` were written.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import socket
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from smcspo_gym.evaluation.pool import exit_with_parent, sigint_ignored
from smcspo_gym.sweep.cells import Cell, failed_row, run_cell

__all__ = [
    "BACKENDS",
    "TIMEOUT_BASE",
    "TIMEOUT_PER_SECOND",
    "LocalBackend",
    "RayBackend",
    "check_timeout",
    "episode_timeout",
    "make_backend",
    "probe_ray_address",
]

#: Seconds :func:`probe_ray_address` waits for the cluster's GCS port to accept a connection.
PROBE_TIMEOUT = 5.0

OnRow = Callable[[dict[str, Any]], None]
#: What runs one cell in a worker: a module-level function (it is pickled by name).
Task = Callable[[Any], dict[str, Any]]
#: What a local worker sends when it takes a cell, before its row.
STARTED = "started"

#: The default episode timeout is ``TIMEOUT_BASE + TIMEOUT_PER_SECOND * episode_seconds`` of
#: wall time: 220 s for the default 8 s episode. An honest episode is far from it: a PUMA
#: episode runs at about 0.15 s of wall time per simulated second with the C substeps and 0.35 s
#: with the Python ones (1.2 s and 2.7 s per 8 s episode), and the base covers a worker's
#: start-up and imports (a few seconds) on a loaded machine.
TIMEOUT_BASE = 60.0
TIMEOUT_PER_SECOND = 20.0


def episode_timeout(cell: Cell, timeout: float | None) -> float | None:
    """The wall-time limit of ``cell``'s episode, s, or ``None`` for no limit.

    ``timeout`` if given (``0``: no limit), else
    ``TIMEOUT_BASE + TIMEOUT_PER_SECOND * cell.episode_seconds``.
    """
    if timeout is None:
        return TIMEOUT_BASE + TIMEOUT_PER_SECOND * cell.episode_seconds
    return float(timeout) if timeout > 0 else None


def check_timeout(timeout: float | None) -> float | None:
    """``timeout`` checked: ``None`` (the default limit) or a finite number >= 0 (0: none).

    Raises:
        ValueError: For a negative, NaN, infinite or non-numeric timeout.
    """
    if timeout is None:
        return None
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)):
        raise ValueError(f"the episode timeout must be a number of seconds, got {timeout!r}")
    if not math.isfinite(timeout) or timeout < 0:
        raise ValueError(f"the episode timeout must be a finite number >= 0 s, got {timeout!r}")
    return float(timeout)


def _worker(conn: Connection, task: Task = run_cell) -> None:
    """A local worker: run the cells the parent sends, send back each row; stop on ``None``.

    ``task`` is what runs a cell (:func:`~smcspo_gym.sweep.cells.run_cell`, or another
    module-level function of a cell that returns a row, such as the benchmark's).

    It ignores SIGINT: a Ctrl-C in the terminal reaches the whole process group, and the parent
    alone answers it (it kills its workers and reports once), instead of every worker printing
    its own ``KeyboardInterrupt`` traceback.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with_parent()  # a parent killed mid-episode (kill -9): do not run the episode out
    # The imports every cell needs, before the first cell: its episode timeout starts when the
    # worker takes it, and on a loaded machine these alone take seconds.
    import smcspo_gym.evaluation.run  # noqa: F401  (gymnasium, the envs, the agents)

    while True:
        try:
            cell = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            return
        if cell is None:
            return
        try:
            conn.send(STARTED)  # the episode's clock starts now, not at the worker's spawn
        except (BrokenPipeError, OSError):
            return
        row = task(cell)
        try:
            conn.send(row)
        except (BrokenPipeError, OSError):  # the parent is gone: the row is lost, not written
            return


class _Slot:
    """One worker process and the cell it holds."""

    def __init__(self, context: Any, task: Task = run_cell) -> None:
        self.conn, child = context.Pipe(duplex=True)
        self.process = context.Process(target=_worker, args=(child, task), daemon=True)
        with sigint_ignored():  # inherited: the worker ignores SIGINT from its first instant
            self.process.start()
        child.close()
        self.cell: Cell | None = None
        self.started = 0.0

    def give(self, cell: Cell) -> None:
        self.cell, self.started = cell, time.perf_counter()
        self.conn.send(cell)

    def kill(self) -> None:
        """End the worker now (the sweep was interrupted: its episode is not waited for)."""
        self.process.kill()
        self.process.join()
        self.conn.close()

    def stop(self, timeout: float = 5.0) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout)
        self.conn.close()


class LocalBackend:
    """A pool of ``workers`` spawned processes (see the module docstring)."""

    name = "local"

    def __init__(
        self,
        workers: int | None = None,
        start_method: str = "spawn",
        episode_timeout: float | None = None,
        task: Task = run_cell,
    ) -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers!r}")
        self.task = task
        self.context = multiprocessing.get_context(start_method)
        self.episode_timeout = check_timeout(episode_timeout)

    def _deadline(self, slot: _Slot) -> float:
        """When ``slot``'s episode times out (``perf_counter`` time; ``inf`` for no limit)."""
        assert slot.cell is not None
        limit = episode_timeout(slot.cell, self.episode_timeout)
        return math.inf if limit is None else slot.started + limit

    def run(self, cells: Sequence[Cell], on_row: OnRow) -> None:
        """Run every cell; call ``on_row(row)`` in this process as each finishes."""
        queue = list(reversed(cells))
        slots = [_Slot(self.context, self.task) for _ in range(min(self.workers, len(cells)))]
        try:
            for slot in slots:
                if queue:
                    slot.give(queue.pop())
            while any(slot.cell is not None for slot in slots):
                busy = [s for s in slots if s.cell is not None]
                waitables: list[Any] = [s.conn for s in busy] + [s.process.sentinel for s in busy]
                first = min(self._deadline(s) for s in busy)
                left = None if first == math.inf else max(0.0, first - time.perf_counter())
                ready = set(wait(waitables, timeout=left))
                for index, slot in enumerate(slots):
                    if slot.cell is None:
                        continue
                    if (
                        slot.conn not in ready
                        and slot.process.sentinel not in ready
                        and time.perf_counter() >= self._deadline(slot)
                        and not slot.conn.poll()
                    ):
                        cell = slot.cell
                        limit = episode_timeout(cell, self.episode_timeout)
                        slot.process.kill()
                        slot.process.join()
                        slot.conn.close()
                        on_row(
                            failed_row(
                                cell,
                                f"timed out: the episode ran longer than {limit:g} s of wall "
                                "time (the episode timeout); its worker was killed",
                                time.perf_counter() - slot.started,
                            )
                        )
                        slots[index] = _Slot(self.context, self.task)
                        if queue:
                            slots[index].give(queue.pop())
                        continue
                    if slot.conn in ready or slot.conn.poll():
                        try:
                            row = slot.conn.recv()
                        except (EOFError, OSError):
                            row = None
                        if row == STARTED:
                            slot.started = time.perf_counter()
                            continue
                        if row is not None:
                            slot.cell = None
                            on_row(row)
                            if queue:
                                slot.give(queue.pop())
                            continue
                    if slot.process.sentinel in ready or not slot.process.is_alive():
                        slot.process.join()
                        cell, code = slot.cell, slot.process.exitcode
                        assert cell is not None
                        on_row(
                            failed_row(
                                cell,
                                f"worker process died (exit code {code}) during the episode",
                                time.perf_counter() - slot.started,
                            )
                        )
                        slot.conn.close()
                        slots[index] = _Slot(self.context, self.task)
                        if queue:
                            slots[index].give(queue.pop())
        except BaseException:  # Ctrl-C or an error in on_row: the workers go at once
            for slot in slots:
                slot.kill()
            raise
        for slot in slots:
            slot.stop()


def probe_ray_address(address: str | None, timeout: float = PROBE_TIMEOUT) -> None:
    """Check that something accepts TCP connections at a Ray cluster's ``host:port``.

    ``ray.init(address=...)`` retries an unreachable GCS for a minute or more; a plain connect
    answers in ``timeout`` seconds at most. ``None``, ``""``, ``"auto"`` and ``"local"`` are
    left to Ray (a local instance, or the cluster Ray finds itself: it fails fast when there is
    none); ``ray://host:port`` (Ray Client) probes ``host:port``.

    Raises:
        ValueError: For an address that is not ``host:port``, or one where nothing answers,
            naming it.
    """
    if address is None or address.strip() in ("", "auto", "local"):
        return
    text = address.strip()
    target = text.removeprefix("ray://")
    host, sep, port_text = target.rpartition(":")
    host = host.strip("[]")  # [::1]:6379
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise ValueError(
            f"--address {text!r} is not a Ray cluster address: give host:port (the head "
            "node's GCS port, 6379 by default), ray://host:port, or auto"
        )
    try:
        with socket.create_connection((host, int(port_text)), timeout=timeout):
            pass
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
        raise ValueError(
            f"no Ray cluster answers at --address {target} ({reason} after at most "
            f"{timeout:g} s): start one there (ray start --head --port {port_text}) or check the "
            "address"
        ) from None


class RayBackend:
    """One Ray task per cell, on a local instance or an existing cluster (``address``)."""

    name = "ray"

    def __init__(
        self, workers: int | None = None, address: str | None = None, task: Task = run_cell
    ) -> None:
        self.workers = int(workers or os.cpu_count() or 1)
        self.address = address
        self.task = task
        self._started_here = False

    def connect(self) -> None:
        """Join the cluster at ``address`` (or start a local instance), once.

        ``smcspo-sweep`` calls this before it writes anything, so that a cluster that cannot be
        joined is one error and no files. :meth:`run` connects if this was not called.

        Raises:
            ValueError: If Ray cannot start or join the cluster, with Ray's reason in one line.
        """
        ray = self.import_ray()
        if ray.is_initialized():
            return
        kwargs: dict[str, Any] = {"logging_level": "ERROR", "log_to_driver": False}
        try:
            if self.address:
                ray.init(address=self.address, **kwargs)
            else:
                ray.init(
                    num_cpus=self.workers,
                    include_dashboard=False,
                    object_store_memory=128 * 1024 * 1024,
                    **kwargs,
                )
        except Exception as exc:  # ConnectionError, RuntimeError, ... from Ray's start-up
            where = f"the Ray cluster at {self.address}" if self.address else "a local Ray"
            message = " ".join(str(exc).split())[:400] or type(exc).__name__
            raise ValueError(f"cannot start or join {where}: {message}") from None
        self._started_here = True

    def close(self) -> None:
        """Shut Ray down if :meth:`connect` started or joined it here."""
        if self._started_here:
            self._started_here = False
            self.import_ray().shutdown()

    @staticmethod
    def import_ray() -> Any:
        """Import Ray, or an ImportError that names the extra to install."""
        try:
            import ray
        except ImportError as exc:
            raise ImportError(
                f"--backend ray needs Ray: install the sweep extra, pip install '.[sweep]' ({exc})"
            ) from None
        return ray

    def run(self, cells: Sequence[Cell], on_row: OnRow) -> None:
        """Run every cell as a Ray task; call ``on_row(row)`` here as each finishes."""
        ray = self.import_ray()
        self.connect()
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(self.task)
            started = time.perf_counter()
            pending = {task.remote(cell): cell for cell in cells}
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    cell = pending.pop(ref)
                    try:
                        row = ray.get(ref)
                    except Exception as exc:  # the worker died, or Ray lost the task
                        message = " ".join(str(exc).split())[:500]
                        row = failed_row(
                            cell,
                            f"Ray task failed ({type(exc).__name__}): {message}",
                            time.perf_counter() - started,
                        )
                    on_row(row)
        finally:
            self.close()


#: The backends by ``--backend`` name.
BACKENDS = ("local", "ray")


def make_backend(
    name: str,
    workers: int | None = None,
    address: str | None = None,
    episode_timeout: float | None = None,
    task: Task = run_cell,
) -> Any:
    """The backend of ``--backend name``.

    Args:
        name: ``local`` or ``ray``.
        workers: Worker processes (local) or a local Ray's CPUs.
        address: A Ray cluster's address (Ray only).
        episode_timeout: The local backend's episode timeout, s (``None``: the default of
            :func:`episode_timeout`; ``0``: none).
        task: What runs one cell (default :func:`~smcspo_gym.sweep.cells.run_cell`).

    Raises:
        ValueError: For an unknown name, an ``address`` with the local backend, a bad timeout,
            a timeout with the Ray backend, or a Ray ``address`` where nothing answers
            (:func:`probe_ray_address`).
        ImportError: For ``ray`` without Ray installed.
    """
    if name == "local":
        if address:
            raise ValueError("--address is for --backend ray")
        return LocalBackend(workers, episode_timeout=episode_timeout, task=task)
    if episode_timeout is not None and name == "ray":
        raise ValueError(
            "--episode-timeout is for --backend local (a Ray task is not timed; stop a hung "
            "sweep with Ctrl-C and rerun it, which resumes)"
        )
    if name == "ray":
        RayBackend.import_ray()
        probe_ray_address(address)
        return RayBackend(workers, address, task)
    raise ValueError(f"unknown backend {name!r}; backends are: {', '.join(BACKENDS)}")
