"""Section 7 (issue 19, item 21): the default ``smcspo-eval`` run on 1 and on N workers.

The default run (both envs, the default agents, the claims with their extra runs and the
eq. (47) sweep) is timed whole, as :func:`smcspo_gym.evaluation.run.evaluate` does it, once per
worker count, with its CPU time (this process and its workers) and the load average at its
start: on a shared machine the wall time says little without them. Figures and files are not
written (drawing is the same on any number of workers).
"""

from __future__ import annotations

import os
import resource
import time
from collections.abc import Callable, Sequence
from typing import Any

from smcspo_gym.bench.config import Row

#: The env column of these rows: the run covers every env.
EVAL_ENV = "all"
#: The default ``smcspo-eval``'s wall time target on every core (issue 24, item 6).
EVAL_TARGET = "< 12 s"
#: ``--quick``: one short SCARA episode without the claims (a smoke test, not a measurement).
QUICK_EVAL: dict[str, Any] = {
    "env_ids": ["SCARA-v0"],
    "agents": ["smcspo"],
    "options": {"episode_seconds": 0.2},
    "window_start": 0.0,
    "claims": False,
}


def _cpu_seconds() -> float:
    """CPU time of this process and of its children that have ended (the pool's workers)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def eval_rows(
    workers: Sequence[int], quick: bool = False, log: Callable[[str], None] | None = None
) -> list[Row]:
    """The default ``smcspo-eval`` run timed on each worker count of ``workers``.

    Rows per count: the wall time (ratio to the first count's), the CPU time and the one-minute
    load average when it started.
    """
    from smcspo_gym.evaluation.run import evaluate

    log = log or (lambda message: None)
    kwargs: dict[str, Any] = dict(QUICK_EVAL) if quick else {}
    rows: list[Row] = []
    reference: tuple[float, str] | None = None
    for count in workers:
        name = f"{count} worker{'s' if count != 1 else ''}"
        log(f"smcspo-eval default run on {name}")
        load = os.getloadavg()[0]
        cpu, start = _cpu_seconds(), time.perf_counter()
        evaluate(**kwargs, workers=count)
        wall = time.perf_counter() - start
        cpu = _cpu_seconds() - cpu
        reference = reference or (wall, name)
        label = "smcspo-eval " + ("--quick stand-in" if quick else "default run")
        rows.append(
            Row(
                7,
                f"eval_wall_{count}",
                f"{label}, {name}",
                EVAL_ENV,
                wall,
                "s",
                wall / reference[0],
                reference[1],
                target=EVAL_TARGET if count == max(workers) and not quick else "",
            )
        )
        rows.append(Row(7, f"eval_cpu_{count}", f"{label}, {name}: CPU time", EVAL_ENV, cpu, "s"))
        rows.append(
            Row(7, f"eval_load_{count}", f"{label}, {name}: load at start", EVAL_ENV, load, "")
        )
    return rows
