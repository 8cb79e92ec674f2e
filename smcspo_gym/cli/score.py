"""``smcspo-score``: argument parsing for the benchmark (:mod:`smcspo_gym.benchmark`).

Examples::

    smcspo-score run smcspo --out leaderboard/track-v1/smcspo --workers 2
    smcspo-score run mypkg.agents:make --information position-only --out my-entry
    smcspo-score check leaderboard/track-v1/smcspo --sample 1
    smcspo-score table leaderboard/track-v1/* --markdown docs/leaderboard.md --plot fig.png

``run`` resumes an entry folder that holds part of the same run (after Ctrl-C or ``kill -9``).
Bad input (an unknown agent or protocol, a folder of another entry, an invalid entry file,
mixed protocol versions) prints one line on stderr and exits with status 2. ``check`` exits 1
if an episode does not reproduce.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from smcspo_gym.agent_names import agent_help
from smcspo_gym.cli import positive_int
from smcspo_gym.cli._common import (
    OneLineParser,
    emit,
    folder_path,
    guard_streams,
    non_negative_int,
)

PROG = "smcspo-score"


def build_parser() -> argparse.ArgumentParser:
    """The ``smcspo-score`` argument parser (subcommands ``run``, ``table``, ``check``)."""
    p = OneLineParser(
        prog=PROG,
        description="The track-v1 benchmark: run an agent through the protocol into an entry "
        "folder, check an entry by re-simulating it, aggregate entries into the leaderboard.",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = sub.add_parser("run", help="run the protocol for one agent (resumable)")
    run.add_argument("agent", help=agent_help())
    run.add_argument("--protocol", default="track-v1", help="the protocol (default track-v1)")
    run.add_argument(
        "--out", type=folder_path, default=None, help="the entry folder (default: score-AGENT)"
    )
    run.add_argument(
        "--workers",
        type=non_negative_int,
        default=1,
        help="worker processes (default 1; 0: in this process)",
    )
    run.add_argument("--address", default=None, help="a Ray cluster's address: run on Ray")
    run.add_argument(
        "--quick",
        action="store_true",
        help="a tiny subset for CI and smoke tests: its score is NOT comparable",
    )
    run.add_argument(
        "--information",
        choices=("position-only", "velocity", "oracle"),
        default=None,
        help="what a MODULE:FACTORY agent uses (default: its "
        "factory's information attribute, else position-only)",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    table = sub.add_parser("table", help="aggregate entries into the leaderboard")
    table.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="entry folders")
    table.add_argument(
        "--markdown",
        type=Path,
        default=None,
        help="write the table here (into its generated block if it has one)",
    )
    table.add_argument("--plot", type=Path, default=None, help="write the figure here (PNG)")
    check = sub.add_parser("check", help="re-simulate episodes of an entry and compare")
    check.add_argument("dir", type=Path, metavar="DIR", help="the entry folder")
    check.add_argument(
        "--sample",
        type=positive_int,
        default=1,
        help="episodes to re-simulate, at random (default 1)",
    )
    check.add_argument(
        "--seed",
        type=non_negative_int,
        default=None,
        help="seed of the random choice (default: fresh)",
    )
    return p


def _fail(exc: object) -> int:
    print(f"{PROG}: error: {exc}", file=sys.stderr)
    return 2


def _default_out(agent: str) -> Path:
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in agent)
    return Path(f"score-{safe}")


def _run(args: argparse.Namespace) -> int:
    from smcspo_gym.benchmark.runner import QUICK_NOTE, run_entry

    bars: list = []  # made at the first episode: no bar before the input is checked

    def progress(done: int, planned: int) -> None:
        if args.quiet:
            return
        if not bars:
            from tqdm import tqdm

            bars.append(tqdm(total=planned, unit="episode", desc=args.agent, file=sys.stderr))
        bars[0].n = done
        bars[0].refresh()

    try:
        manifest = run_entry(
            args.agent,
            args.out or _default_out(args.agent),
            args.protocol,
            args.quick,
            args.workers,
            args.address,
            args.information,
            progress,
        )
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    finally:
        for bar in bars:
            bar.close()
    for line in manifest["lost"]:
        print(f"{PROG}: not run (rerun to resume): {line}", file=sys.stderr)
    emit(
        f"{manifest['agent']}: {manifest['episodes_done']}/{manifest['episodes_planned']} "
        f"episodes of {manifest['protocol']} ({manifest['information']}), "
        f"{manifest['cpu_seconds']:.1f} CPU-s in the episodes, {manifest['wall_seconds']:.1f} s "
        "wall" + (f"; {QUICK_NOTE}" if manifest["quick"] else "")
    )
    return 1 if manifest["lost"] else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smcspo-score``; returns the exit status."""
    guard_streams()
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "check":
            from smcspo_gym.benchmark.runner import check_entry

            problems = check_entry(args.dir, args.sample, args.seed)
            for line in problems:
                emit(f"differs: {line}")
            emit(
                f"{args.dir}: {'reproduces' if not problems else 'does NOT reproduce'} "
                f"({args.sample} episode(s) re-simulated)"
            )
            return 1 if problems else 0
        from smcspo_gym.benchmark.table import leaderboard, markdown, plot, write_markdown

        board = leaderboard(args.dirs)
        emit(markdown(board))
        if args.plot:
            plot(board, args.plot)
        if args.markdown:
            figure = None
            if args.plot:
                figure = os.path.relpath(args.plot.resolve(), args.markdown.resolve().parent)
            write_markdown(board, args.markdown, figure)
        return 0
    except (ValueError, FileNotFoundError, ImportError) as exc:
        return _fail(exc)
