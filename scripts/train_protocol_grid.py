"""Issue 27's training grid: approaches x seeds of ``smcspo-train --protocol track-v1``, resumable.

    python scripts/train_protocol_grid.py --list                       # the commands, no run
    python scripts/train_protocol_grid.py --seeds 0 1 2 3 4 --workers 2
    python scripts/train_protocol_grid.py --approaches residual-ff base-2x --penalty 30 \\
        --env PUMA560-v0 --seeds 0 1 2 3 4 --address RAY_HEAD:6379
    python scripts/train_protocol_grid.py --env Panda-v0 --approaches base-2x --seeds 0 1 2 3 4
    python scripts/train_protocol_grid.py --approaches --penalty-from-front smcspo
    python scripts/train_protocol_grid.py --approaches --small-residual 0.1

Each job is one run folder ``ROOT/<approach>-<env>-s<seed>`` (default ROOT ``runs/track-v1``),
run on local spawned workers or a Ray cluster by the sweep's backends
(:mod:`smcspo_gym.benchmark.grid`). Rerunning the same command resumes: finished runs are
skipped, interrupted ones continue from their last checkpoint. Each folder then scores with
``smcspo-score run residual:FOLDER --out leaderboard/track-v1/<name>``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from smcspo_gym.benchmark.grid import (
    APPROACHES,
    command,
    front_approach,
    jobs,
    penalty_approach,
    run_grid,
    small_residual_approach,
)


def main(argv: list[str] | None = None) -> int:
    """Run (or list) the grid; exit 1 if a job failed."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--approaches", nargs="*", default=list(APPROACHES), choices=list(APPROACHES))
    p.add_argument(
        "--penalty",
        type=float,
        action="append",
        default=[],
        help="add the torque-change-penalty approach with this weight (repeatable)",
    )
    p.add_argument(
        "--penalty-from-front",
        action="append",
        default=[],
        metavar="ENTRY",
        help="add the penalty approach whose weight is the classical front's slope at ENTRY's "
        "activity (e.g. smcspo), read from --entries (repeatable)",
    )
    p.add_argument("--entries", default="leaderboard/track-v1", help="the committed entries")
    p.add_argument(
        "--small-residual",
        type=float,
        action="append",
        default=[],
        metavar="FACTOR",
        help="add the residual at FACTOR of the arm's default scale on smcspo-ff at 2x lambda_d "
        "(repeatable)",
    )
    p.add_argument("--env", default="PUMA560-v0")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    p.add_argument("--timesteps", type=int, default=30_000)
    p.add_argument("--root", default="runs/track-v1")
    p.add_argument("--workers", type=int, default=1, help="local workers (0: this process)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default=None,
        help="where the jobs run (default: ray with --address, else local; ray without "
        "--address starts a local Ray instance of --workers CPUs)",
    )
    p.add_argument("--address", default=None, help="a Ray cluster's address: run on Ray")
    p.add_argument("--list", action="store_true", help="print the commands and stop")
    args = p.parse_args(argv)
    chosen = [APPROACHES[a] for a in args.approaches] + [penalty_approach(w) for w in args.penalty]
    chosen += [small_residual_approach(args.env, f) for f in args.small_residual]
    if args.penalty_from_front:
        folders = sorted(p for p in Path(args.entries).iterdir() if p.is_dir())
        for at in args.penalty_from_front:
            approach, made = front_approach(folders, args.env, at)
            print(f"# {approach.name}: {approach.doc}; {json.dumps(made)}", flush=True)
            chosen.append(approach)
    todo = jobs(chosen, args.seeds, args.env, args.root, args.timesteps)
    if args.list:
        for job in todo:
            print(command(job))
        return 0
    failed = []

    def on_row(row: dict) -> None:
        print(json.dumps(row), flush=True)
        if row.get("status") not in ("done", "done already"):
            failed.append(row["key"])

    run_grid(todo, on_row, args.workers, args.address, args.backend)
    if failed:
        print(f"not finished (rerun to resume): {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
