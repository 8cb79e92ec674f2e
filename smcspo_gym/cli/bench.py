"""``smcspo-bench``: argument parsing for :mod:`smcspo_gym.bench` (the speed benchmark).

Examples:
    smcspo-bench                        # both envs, 2000 steps per loop, best of 3
    smcspo-bench --json bench.json      # the same figures as JSON too (written atomically)
    smcspo-bench --quick                # a tiny run: a smoke test, not a measurement
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from smcspo_gym import __version__
from smcspo_gym.cli import positive_int as _positive_int
from smcspo_gym.cli._common import emit, guard_streams, prepare_out_folder, remove_folders
from smcspo_gym.io import write_json

#: ``--quick`` sizes, unless ``--steps`` / ``--repeats`` are given too.
QUICK_STEPS = 30
QUICK_REPEATS = 1


def build_parser() -> argparse.ArgumentParser:
    """The ``smcspo-bench`` argument parser."""
    from smcspo_gym.bench import ENV_ROBOTS, BenchConfig

    defaults = BenchConfig()
    parser = argparse.ArgumentParser(
        prog="smcspo-bench",
        description=(
            "Benchmark env steps and controller cost against a raw PyBullet loop; print one table."
        ),
    )
    parser.add_argument(
        "--steps",
        type=_positive_int,
        default=None,
        help=f"control steps per timed loop (default {defaults.steps}; --quick: {QUICK_STEPS})",
    )
    parser.add_argument(
        "--repeats",
        type=_positive_int,
        default=None,
        help=f"repeats of every timed loop, best reported (default {defaults.repeats}; "
        f"--quick: {QUICK_REPEATS})",
    )
    parser.add_argument(
        "--quick", action="store_true", help="a tiny size: checks that it runs, measures nothing"
    )
    parser.add_argument(
        "--env",
        dest="env_ids",
        action="append",
        choices=sorted(ENV_ROBOTS),
        default=None,
        help="env id to benchmark (repeatable; default all)",
    )
    parser.add_argument(
        "--json", metavar="PATH", default=None, help="also write the figures to PATH as JSON"
    )
    parser.add_argument("--progress", action="store_true", help="print progress messages to stderr")
    parser.add_argument(
        "--eval",
        action="store_true",
        help="add section 7: the default smcspo-eval run (wall and CPU time, load average) on "
        "1 worker and on every available core (--quick: one short episode)",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument(
        "--sweep",
        action="store_true",
        help="add section 6, smcspo-sweep's speed: 16 PUMA 8 s episodes on 1 and 2 local "
        "workers and on Ray (--quick: 4 episodes of 0.05 s)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark, print the table, optionally write JSON.

    Args:
        argv: Arguments without the program name (default ``sys.argv[1:]``).

    Returns:
        The exit status: 0 on success, also when the reader of stdout went away early
        (``smcspo-bench | head``: the rest of the table is dropped quietly, the JSON still
        written); 1 if the JSON file cannot be written (checked before the run where possible:
        its folder is created if missing, and must be a folder that can be written).
    """
    guard_streams()
    from smcspo_gym import bench

    args = build_parser().parse_args(argv)
    steps = args.steps or (QUICK_STEPS if args.quick else bench.BenchConfig.steps)
    repeats = args.repeats or (QUICK_REPEATS if args.quick else bench.BenchConfig.repeats)
    env_ids = tuple(dict.fromkeys(args.env_ids)) if args.env_ids else tuple(bench.ENV_ROBOTS)
    sweep = {}
    if args.sweep:
        sweep = (
            {"sweep_episodes": 4, "sweep_seconds": 0.05} if args.quick else {"sweep_episodes": 16}
        )
    evaluation = {}
    if args.eval:
        from smcspo_gym.evaluation.pool import available_cores

        evaluation = {"eval_workers": tuple(dict.fromkeys((1, available_cores())))}
    config = bench.BenchConfig(
        steps=steps, repeats=repeats, env_ids=env_ids, quick=args.quick, **sweep, **evaluation
    )
    created: list[Path] = []
    if args.json:  # fail before the run, not after it; a missing folder is made, as eval's
        parent = Path(args.json).parent
        problem = _json_problem(Path(args.json))
        if problem is None:
            try:
                created = prepare_out_folder(parent, "smcspo-bench")
            except OSError as exc:
                problem = f"its folder {parent} cannot be created or written: {exc.strerror or exc}"
        if problem is not None:
            print(f"smcspo-bench: cannot write {args.json}: {problem}", file=sys.stderr)
            return 1

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    result = bench.run(config, log=log if args.progress else None)
    emit(bench.format_table(result))  # a closed pipe (`| head`) mutes it; the JSON is still written
    if args.json:
        try:
            write_json(args.json, bench.to_json(result))
        except OSError as exc:
            remove_folders(created)
            print(f"smcspo-bench: cannot write {args.json}: {exc}", file=sys.stderr)
            return 1
    return 0


def _json_problem(path: Path) -> str | None:
    """Why ``--json PATH`` cannot be written, as far as can be told before the run; else None."""
    if path.is_dir():
        return "it is a folder"
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                return f"{parent} is a file, not a folder"
            return None
    return None


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
