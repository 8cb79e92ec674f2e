"""Issue 24 item 7: how each arm's default-eval metrics move with the physics substeps.

For SCARA-v0, PUMA560-v0 and Panda-v0, the default ``smcspo-eval`` tables of that arm (every
classical agent on every nominal model, seed 0, the metrics window from 1 s; no claims) are run
at ``physics_hz = n * control_hz`` for each ``n`` of ``--substeps`` (the env option
``physics_hz``; every other option at its default), and every metric of every row (per joint:
RMS, maximum and mean tracking error, RMS torque, RMS torque change per step; and the RMS
error norm) is compared with its value at the largest ``n`` (40 by default), as
``|x_n - x_40| / |x_40|``. The table gives, per arm and ``n``, the largest of these over the
rows and joints, per metric, and whether every metric but the mean error is within 1 %.

The mean error (the DC offset of Section 9) is a signed number near zero on most joints, so its
relative change is shown but not counted in the 1 % verdict; its absolute change is in the JSON.

    nice -n 10 python scripts/substeps_study.py --json substeps.json > substeps.md

The episodes run on ``--workers`` processes (default: the cores available), one (arm, n) each.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

ARMS = ("SCARA-v0", "PUMA560-v0", "Panda-v0")
SUBSTEPS = (40, 20, 10, 8, 5, 4, 2)
#: Per-joint metrics of a table row, then the one scalar.
JOINT_METRICS = ("rms_error", "max_error", "mean_error", "rms_torque", "rms_torque_step")
METRICS = (*JOINT_METRICS, "error_norm_rms")
#: The metrics the 1 % verdict counts (the mean error is a signed offset near zero).
COUNTED = tuple(m for m in METRICS if m != "mean_error")


def _control_hz(env_id: str) -> float:
    import gymnasium as gym

    import smcspo_gym  # noqa: F401 - registers the envs
    from smcspo_gym.envs.robots import ROBOTS

    return float(ROBOTS[gym.spec(env_id).kwargs["robot"]].control_hz)


def run_one(task: tuple[str, int]) -> dict[str, Any]:
    """The default-eval metrics of one arm at ``n`` substeps: ``{row: {metric: values}}``."""
    from smcspo_gym.evaluation.run import evaluate
    from smcspo_gym.sim.simulator import quiet_stdout

    env_id, n = task
    start = time.perf_counter()
    with quiet_stdout():
        ev = evaluate(
            [env_id], options={"physics_hz": n * _control_hz(env_id)}, claims=False, workers=1
        )
    rows: dict[str, dict[str, list[float]]] = {}
    for table in ev.tables:
        for run in table.runs:
            s = ev.runner.summaries[run]
            key = f"{run.agent.label} [{table.nominal}]"
            rows[key] = {m: [float(x) for x in getattr(s, m)] for m in JOINT_METRICS}
            rows[key]["error_norm_rms"] = [float(s.error_norm_rms)]
            rows[key]["failures"] = list(s.failures)  # type: ignore[assignment]
    return {"env": env_id, "substeps": n, "rows": rows, "seconds": time.perf_counter() - start}


def _relative(x: float, ref: float) -> float:
    if x == ref:
        return 0.0
    return abs(x - ref) / abs(ref) if ref != 0 else math.inf


def _failing(results: list[dict[str, Any]], env_id: str) -> set[str]:
    """The rows of ``env_id`` that end early at some substeps count."""
    return {
        key
        for r in results
        if r["env"] == env_id
        for key, metrics in r["rows"].items()
        if metrics["failures"]
    }


def compare(
    results: list[dict[str, Any]], reference: int, whole_only: bool = False
) -> list[dict[str, Any]]:
    """Per arm and substeps: the largest relative change of each metric vs ``reference``.

    ``whole_only``: only the rows (agent and model) that run the whole episode at every
    substeps count (an episode that ends early ends at another step for another count, and its
    metrics then compare different windows).
    """
    by = {(r["env"], r["substeps"]): r for r in results}
    out = []
    for env_id in dict.fromkeys(r["env"] for r in results):
        ref = by[(env_id, reference)]["rows"]
        if whole_only:
            ref = {k: v for k, v in ref.items() if k not in _failing(results, env_id)}
        for n in sorted({r["substeps"] for r in results if r["env"] == env_id}, reverse=True):
            rows = by[(env_id, n)]["rows"]
            worst: dict[str, float] = {}
            where: dict[str, str] = {}
            absolute_mean = 0.0
            for key, metrics in ref.items():
                for m in METRICS:
                    for j, (x, x0) in enumerate(zip(rows[key][m], metrics[m], strict=True)):
                        change = _relative(x, x0)
                        if m == "mean_error":
                            absolute_mean = max(absolute_mean, abs(x - x0))
                        if change > worst.get(m, -1.0):
                            worst[m], where[m] = change, f"{key}, joint {j + 1}"
            failures = sorted({f for k in ref for f in rows[k]["failures"]})
            out.append(
                {
                    "env": env_id,
                    "substeps": n,
                    "max_relative_change": worst,
                    "where": where,
                    "mean_error_max_abs_change_rad": absolute_mean,
                    "within_1_percent": all(worst[m] <= 0.01 for m in COUNTED) and not failures,
                    "failures": failures,
                    "rows": len(ref),
                    "rows_in_all": len(by[(env_id, reference)]["rows"]),
                    "seconds": by[(env_id, n)]["seconds"],
                }
            )
    return out


def markdown(rows: list[dict[str, Any]], reference: int) -> str:
    """The table of :func:`compare`."""

    def pct(x: float) -> str:
        return "inf" if math.isinf(x) else f"{100 * x:.3g} %"

    head = ["arm", "rows", "substeps", *METRICS, f"all but mean_error within 1 % of {reference}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["env"], f"{r['rows']} of {r['rows_in_all']}", str(r["substeps"])]
        cells += [pct(r["max_relative_change"][m]) for m in METRICS]
        verdict = "yes" if r["within_1_percent"] else "no"
        if r["failures"]:
            verdict += f" (failed: {'; '.join(r['failures'])})"
        lines.append("| " + " | ".join(cells + [verdict]) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the study; print the Markdown table (and write the JSON if asked)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", nargs="+", default=list(ARMS))
    p.add_argument("--substeps", nargs="+", type=int, default=list(SUBSTEPS))
    p.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    p.add_argument("--json", default=None, help="also write the results and tables here")
    p.add_argument(
        "--from-json",
        default=None,
        metavar="PATH",
        help="print the tables of a run's --json file instead of running the study",
    )
    args = p.parse_args(argv)
    if args.from_json:
        import json
        from pathlib import Path

        doc = json.loads(Path(args.from_json).read_text())
        results, run_line = doc["results"], doc["run"]
    else:
        tasks = sorted(((e, n) for e in args.env for n in args.substeps), key=lambda t: -t[1])
        start, load = time.perf_counter(), os.getloadavg()
        with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
            results = list(pool.map(run_one, tasks))
        run_line = (
            f"{len(tasks)} default evaluations (no claims) on {args.workers} workers in "
            f"{time.perf_counter() - start:.0f} s; load average at start "
            f"{' '.join(f'{x:.2f}' for x in load)}, at end "
            f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}"
        )
    reference = max(r["substeps"] for r in results)
    rows = compare(results, reference)
    whole = compare(results, reference, whole_only=True)
    print("Every row of the default tables:\n")
    print(markdown(rows, reference))
    print("\nThe rows that run the whole episode at every substeps count:\n")
    print(markdown(whole, reference))
    print(f"\n{run_line}")
    if args.json:
        from smcspo_gym.io import write_json

        document = {"reference_substeps": reference, "run": run_line, "rows": rows}
        write_json(args.json, {**document, "whole_rows": whole, "results": results})
    return 0


if __name__ == "__main__":
    sys.exit(main())
