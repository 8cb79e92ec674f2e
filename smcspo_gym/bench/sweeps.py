"""Section 6 (issue 14): what a sweep costs, in process, on the local backend and on Ray."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from smcspo_gym.bench.config import Row

#: The env of the sweep rows: the paper's Section 9 arm.
SWEEP_ENV = "PUMA560-v0"


def sweep_cells(episodes: int, episode_seconds: float) -> list[Any]:
    """``episodes`` SMCSPO cells on PUMA560-v0: payloads 0, 1, ... kg x seeds 0, 1, ...

    Four payloads (fewer for fewer episodes) and as many seeds as it takes, cut to ``episodes``.
    """
    from smcspo_gym.sweep import SweepSpec

    payloads = list(range(min(4, episodes)))
    seeds = list(range(math.ceil(episodes / len(payloads))))
    spec = SweepSpec.build(
        envs=[SWEEP_ENV],
        agents=["smcspo"],
        grid={"payload_kg": payloads},
        fixed={"episode_seconds": float(episode_seconds)},
        seeds=seeds,
        window_start=min(1.0, episode_seconds / 2),
    )
    return spec.cells()[:episodes]


def _time_backend(backend: Any, cells: Sequence[Any]) -> tuple[float, float]:
    """``(wall seconds for backend to run every cell, the sum of its rows' wall_seconds)``.

    Each row's ``wall_seconds`` is measured in its worker around the env's and agent's making
    and the episode; the difference is the backend's own cost (worker start-up, dispatch, the
    row's way back), measured in the same run and so under the same load.
    """
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    backend.run(cells, rows.append)
    elapsed = time.perf_counter() - start
    failed = [r for r in rows if r["status"] != "ok"]
    if len(rows) != len(cells) or failed:
        raise RuntimeError(f"the sweep benchmark had failed episodes: {failed[:1]}")
    return elapsed, float(sum(float(r["wall_seconds"]) for r in rows))


def sweep_rows(
    episodes: int = 16, episode_seconds: float = 8.0, log: Callable[[str], None] | None = None
) -> list[Row]:
    """Section 6 (issue 14): what a sweep costs, on ``episodes`` PUMA560-v0 SMCSPO episodes.

    - one episode in this process (env and agent made, run, measured: what a worker does per
      cell), the mean over the episodes, and what 1000 such episodes cost on one core;
    - ``smcspo-sweep``'s local backend with 1 and 2 workers: episodes/s, worker start-up
      included, the CPU time the workers got per wall second (on a shared machine, 2 workers
      can only scale as far as a second core is free), and the 1-worker backend's own overhead
      per episode;
    - Ray on a local instance of 1 CPU: its start (``ray.init``), and its overhead per episode,
      ``(Ray's wall time - the sum of the episodes' own wall times) / episodes`` (its worker's
      start-up amortised over the episodes), as a fraction of the mean episode.
    """
    from smcspo_gym.sweep.backends import LocalBackend, RayBackend
    from smcspo_gym.sweep.cells import run_cell

    log = log or (lambda message: None)
    cells = sweep_cells(episodes, episode_seconds)
    n = len(cells)
    rows: list[Row] = []
    log(f"sweep: {n} episodes of {episode_seconds:g} s in this process")
    start = time.perf_counter()
    for cell in cells:
        if run_cell(cell)["status"] != "ok":
            raise RuntimeError("the sweep benchmark had a failed episode")
    per_episode = (time.perf_counter() - start) / n
    label = f"one {episode_seconds:g} s episode (SMCSPO), in process"
    rows.append(Row(6, "sweep_episode", label, SWEEP_ENV, per_episode, "s"))
    rows.append(
        Row(6, "sweep_1000_episodes", "1000 such episodes on one core", SWEEP_ENV,
            per_episode * 1000 / 60, "min")
    )  # fmt: skip
    reference: float | None = None
    for workers in (1, 2):
        name = f"{workers} worker{'s' if workers > 1 else ''}"
        log(f"sweep: local backend, {name}")
        before = os.times()
        elapsed, inside = _time_backend(LocalBackend(workers), cells)
        after = os.times()
        cpu = (after.children_user + after.children_system) - (
            before.children_user + before.children_system
        )  # the workers' CPU time: they are reaped when the pool stops
        rate = n / elapsed
        reference = reference or rate
        rows.append(
            Row(6, f"sweep_local_{workers}", f"smcspo-sweep local, {name}, {n} episodes",
                SWEEP_ENV, rate, "episodes/s", rate / reference, "1 worker")
        )  # fmt: skip
        rows.append(
            Row(6, f"sweep_local_{workers}_cores", f"  cores the {name} got (CPU s / wall s)",
                SWEEP_ENV, cpu / elapsed, "cores")
        )  # fmt: skip
        if workers == 1:
            own = (elapsed - inside) / n
            rows.append(
                Row(6, "sweep_local_overhead", "local backend: overhead per episode, 1 worker",
                    SWEEP_ENV, own * 1000, "ms", own / (inside / n), "episode")
            )  # fmt: skip
    ray = RayBackend.import_ray()
    log("sweep: Ray, a local instance of 1 CPU")
    start = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, logging_level="ERROR", log_to_driver=False,
             object_store_memory=128 * 1024 * 1024)  # fmt: skip
    init = time.perf_counter() - start
    try:
        elapsed, inside = _time_backend(RayBackend(1), cells)
    finally:
        ray.shutdown()
    overhead = (elapsed - inside) / n
    rows.append(Row(6, "sweep_ray_init", "Ray: ray.init of a local instance", SWEEP_ENV, init, "s"))
    rows.append(
        Row(6, "sweep_ray_overhead", "Ray: overhead per episode, 1 CPU", SWEEP_ENV,
            overhead * 1000, "ms", overhead / (inside / n), "episode")
    )  # fmt: skip
    return rows
