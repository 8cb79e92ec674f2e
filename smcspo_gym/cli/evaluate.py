"""``smcspo-eval``: argument parsing for :func:`smcspo_gym.evaluation.evaluate`.

Examples::

    smcspo-eval                                   # both envs, all classical agents, seed 0
    smcspo-eval --env PUMA560-v0 --agents smcspo smc ctm --episodes 5 --seed 0 --out results/
    smcspo-eval --set payload_kg=2 --set coulomb_friction=false
    smcspo-eval --agents smcspo residual:runs/sac/model.zip
    smcspo-eval --agents smc:eso adrc ctm:dob         # the laws on observers, position-only
    smcspo-eval --agents mypackage.agents:make_agent  # bring your own: factory(env) -> agent
    smcspo-eval --suite observers --out results/observers   # the observer benchmark
    smcspo-eval --suite frontier --out results/frontier --agents residual:runs/sac/model.zip

``--suite observers`` runs :func:`smcspo_gym.evaluation.observers.run_suite` (its own envs and
agents: ``--env``, ``--agents`` and ``--nominal`` are refused with it) and writes
``observers.json``, ``observers.csv`` and its figures. ``--suite frontier`` runs
:func:`smcspo_gym.evaluation.frontier.run_frontier` (every law on every observer, tuning rule and
``lambda_d`` factor; ``--agents`` adds agents to its figure, ``--references held-out`` runs it on
smcspo-train's held-out references) and writes ``frontier.json``, ``frontier.csv``,
``frontier.md`` and ``frontier.png``; each finished agent's row is kept in
``frontier-rows.jsonl`` as it arrives, so that a run stopped with Ctrl-C (one line, exit status
130) goes on with ``--resume``.

Bad input (an unknown env, agent or option, a bad option value, a missing model file, a negative
seed, a metrics window that is negative, not a number or after the episodes' end, an output folder
that cannot be created or written) prints one line on stderr and exits with status 2 before any
episode runs and before any file is written. A reader that closes stdout early
(``smcspo-eval | head``) ends the printing quietly; the results files are still written.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import smcspo_gym.rl.policies  # noqa: F401 - registers the residual:PATH and rl:PATH loaders
from smcspo_gym import ENV_IDS, __version__
from smcspo_gym.agent_names import agent_help
from smcspo_gym.cli import positive_int
from smcspo_gym.cli._common import (
    OneLineParser,
    emit,
    folder_path,
    guard_streams,
    non_negative_float,
    non_negative_int,
    prepare_out_folder,
    remove_folders,
)
from smcspo_gym.evaluation.pool import available_cores
from smcspo_gym.evaluation.records import CLASSICAL_AGENTS
from smcspo_gym.evaluation.report import markdown_claims, markdown_tables, write_results
from smcspo_gym.evaluation.run import DEFAULT_WINDOW_START, evaluate

PROG = "smcspo-eval"
SUITES = ("observers", "frontier")
#: The references of ``--suite frontier``.
FRONTIER_REFERENCES = ("paper", "held-out")
DEFAULT_AGENTS = tuple(CLASSICAL_AGENTS)


def build_parser() -> argparse.ArgumentParser:
    """The ``smcspo-eval`` argument parser."""
    p = OneLineParser(
        prog=PROG,
        description="Run the paper's controllers (and trained policies) on the smcspo-gym envs, "
        "print per-joint error tables and the paper-vs-measured claims, and write "
        "results.json, results.csv and the paper's figures.",
    )
    p.add_argument(
        "--env",
        nargs="+",
        default=list(ENV_IDS),
        metavar="ENV_ID",
        help=f"env ids (default: {' '.join(ENV_IDS)})",
    )
    p.add_argument(
        "--agents",
        nargs="+",
        default=list(DEFAULT_AGENTS),
        metavar="AGENT",
        help=agent_help(DEFAULT_AGENTS),
    )
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=1,
        help="episodes per agent and env, seeds SEED..SEED+N-1 (default: 1)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="first seed, >= 0 (default: 0)")
    p.add_argument(
        "--out", type=folder_path, default=Path("results"), help="output folder (default: results/)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="env option, repeatable, e.g. --set payload_kg=2",
    )
    p.add_argument(
        "--nominal",
        nargs="+",
        default=None,
        metavar="MODEL",
        help="nominal models of the classical agents, e.g. paper paper+motor "
        "(default: every model each env has)",
    )
    p.add_argument(
        "--window-start",
        type=non_negative_float,
        default=DEFAULT_WINDOW_START,
        metavar="SECONDS",
        help="metrics window start, s, at least 0 and before the episodes' end "
        f"(default: {DEFAULT_WINDOW_START:g}, as the paper)",
    )
    p.add_argument(
        "--no-claims",
        action="store_true",
        help="skip the paper-vs-measured claims and the extra runs they need",
    )
    _add_frontier_options(p)
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help="processes that run the episodes (of the default run and of --suite frontier), "
        "each on a core; the results do not depend on it, and the frontier's CPU time counts "
        f"every worker's (default: the cores available, {available_cores()} here)",
    )
    p.add_argument("--no-figures", action="store_true", help="write no PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return p


def _add_frontier_options(p: argparse.ArgumentParser) -> None:
    """``--suite`` and the options of ``--suite frontier`` alone."""
    p.add_argument(
        "--suite",
        choices=SUITES,
        default=None,
        help="run a benchmark suite instead: 'observers' scores every perturbation observer "
        "against the true Psi (passive and in closed loop; observers.json, observers.csv); "
        "'frontier' runs every law on every observer, tuning rule and lambda_d factor and draws "
        "RMS error against RMS torque change per step with the Pareto front (frontier.json, "
        "frontier.csv, frontier.md, frontier.png); --agents adds agents to its figure",
    )
    p.add_argument(
        "--classical",
        nargs="+",
        default=None,
        metavar="LABEL",
        help="--suite frontier only: run only these of its classical agents, by their label in "
        "frontier.csv (e.g. 'ctm:tde poles x1' smcspo-ff); default: all",
    )
    p.add_argument(
        "--references",
        choices=FRONTIER_REFERENCES,
        default="paper",
        help="--suite frontier only: 'paper' (default: PUMA560-v0 with the Corke friction and "
        "SCARA-v0 on their own references, window from --window-start) or 'held-out' "
        "(PUMA560-v0 on smcspo-train's five held-out references, pooled, every step from 0 s "
        "with the error after each torque, as evaluation.json's held_out set)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="--suite frontier only: keep the rows an interrupted run of the same settings left "
        "in --out (frontier-rows.jsonl) and run only the missing agents",
    )


def _missing_eval_extra(figures: bool) -> str | None:
    """The first module of the [eval] extra that cannot be imported, if any."""
    import importlib.util

    for name in ("scipy", "tqdm", *(("matplotlib",) if figures else ())):
        if importlib.util.find_spec(name) is None:
            return name
    return None


def _fail(message: object, status: int = 2) -> int:
    text = " ".join(str(message).split()) or type(message).__name__
    print(f"{PROG}: error: {text}", file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smcspo-eval``; returns the exit status."""
    guard_streams()
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.references != "paper" and args.suite != "frontier":
        parser.error("--references is for --suite frontier")
    if args.classical is not None and args.suite != "frontier":
        parser.error("--classical is for --suite frontier")
    if args.resume and args.suite != "frontier":
        parser.error("--resume is for --suite frontier")
    if args.suite is not None:
        given = [
            flag
            for flag, value, default in (
                ("--env", args.env, list(ENV_IDS)),
                ("--agents", args.agents, list(DEFAULT_AGENTS)),
                ("--nominal", args.nominal, None),
            )
            if value != default and not (flag == "--agents" and args.suite == "frontier")
        ]
        if given:
            parser.error(f"--suite {args.suite} runs its own envs and agents; drop {given[0]}")
    if args.out.exists() and not args.out.is_dir():
        return _fail(f"--out {args.out} exists and is not a folder")
    missing = _missing_eval_extra(figures=not args.no_figures)
    if missing:
        return _fail(f'{missing} is missing: install the eval extra, pip install ".[eval]"')
    try:
        created = prepare_out_folder(args.out, PROG)
    except OSError as exc:
        return _fail(f"--out {args.out} cannot be created or written: {exc.strerror or exc}")
    status = 1
    try:
        status = _run(args, argv)
    finally:
        if status != 0:  # take back the folders made above, if nothing was written to them
            remove_folders(created)
    return status


def _run_observer_suite(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    from smcspo_gym.cli.set_options import parse_set_options
    from smcspo_gym.evaluation.observers import (
        markdown_observer_tables,
        run_suite,
        write_observer_results,
    )

    start = time.perf_counter()
    try:
        suite = run_suite(
            seeds=range(args.seed, args.seed + args.episodes),
            window_start=args.window_start,
            options=parse_set_options(args.set),
            progress=not args.quiet,
        )
    except (ValueError, FileNotFoundError, ImportError) as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        return _fail("interrupted; no results written", 130)
    emit(markdown_observer_tables(suite))
    try:
        figures: list[Path] = []
        if not args.no_figures:
            from smcspo_gym.evaluation.observer_figures import write_observer_figures

            figures = write_observer_figures(suite, args.out)
        extra = {
            "command": [PROG, *(sys.argv[1:] if argv is None else argv)],
            "wall_seconds": round(time.perf_counter() - start, 2),
        }
        results = write_observer_results(suite, args.out, extra)
    except OSError as exc:
        return _fail(f"cannot write to {args.out}: {exc}", 1)
    except KeyboardInterrupt:
        return _fail("interrupted; observers.json not written", 130)
    written = [*(str(p) for p in results), f"{len(figures)} figures"]
    emit(f"wrote {', '.join(written)} in {time.perf_counter() - start:.1f} s")
    return 0


def frontier_conditions(
    references: str, options: dict[str, object], window_start: float
) -> list[object]:
    """The frontier's conditions: the paper's references, or smcspo-train's held-out ones."""
    from smcspo_gym.evaluation.frontier import CONDITIONS, FrontierCondition

    if references == "paper":
        return [
            FrontierCondition(
                c.label, c.env_id, {**c.options, **options}, window_start=window_start
            )
            for c in CONDITIONS
        ]
    from smcspo_gym.rl.config import TrainConfig, robot_defaults
    from smcspo_gym.rl.evaluate import evaluation_references, robot_reference, start_pose

    env_id = "PUMA560-v0"
    base = {"coulomb_friction": True, **options}
    start = start_pose(env_id, base)
    defaults = robot_defaults(env_id)
    refs = evaluation_references(
        robot_reference(env_id, len(start)),
        len(start),
        defaults["amplitude_range"],
        defaults["period_range"],
        TrainConfig.payload_range,  # smcspo-train's default training ranges, as its runs
    )[1:]
    return [
        FrontierCondition(
            "PUMA560-v0, Corke Coulomb, held-out references",
            env_id,
            base,
            references=tuple(
                {"payload_kg": r.payload_kg, "trajectory": r.trajectory(start)} for r in refs
            ),
            window_start=0.0,
            samples="after",
        )
    ]


def _run_frontier_suite(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    from smcspo_gym.cli.set_options import parse_set_options
    from smcspo_gym.evaluation.frontier import (
        ROWS_FILE,
        classical_agents,
        markdown_frontier,
        run_frontier,
        write_frontier,
    )

    extra = [] if args.agents == list(DEFAULT_AGENTS) else list(args.agents)
    agents = classical_agents()
    if args.classical is not None:
        known = {a.label: a for a in agents}
        unknown = [label for label in args.classical if label not in known]
        if unknown:
            return _fail(f"unknown classical agent {unknown[0]!r}; labels are as in frontier.csv")
        agents = [known[label] for label in dict.fromkeys(args.classical)]
    try:
        conditions = frontier_conditions(
            args.references, parse_set_options(args.set), args.window_start
        )
        result = run_frontier(
            conditions,  # type: ignore[arg-type]
            agents,
            extra=extra,
            seeds=range(args.seed, args.seed + args.episodes),
            progress=not args.quiet,
            workers=available_cores() if args.workers is None else args.workers,
            rows_file=args.out / ROWS_FILE,
            resume=args.resume,
        )
    except (ValueError, FileNotFoundError, ImportError) as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        return _fail(
            f"interrupted; the finished agents are kept in {args.out / ROWS_FILE}: rerun with "
            "--resume to run only the others",
            130,
        )
    emit(markdown_frontier(result))
    try:
        info = {
            "command": [PROG, *(sys.argv[1:] if argv is None else argv)],
            "references": args.references,
        }
        files = write_frontier(result, args.out, info, figure=not args.no_figures)
    except OSError as exc:
        return _fail(f"cannot write to {args.out}: {exc}", 1)
    emit(
        f"wrote {', '.join(str(p) for p in files)}; {len(result.rows)} agents x conditions in "
        f"{result.cpu_seconds:.1f} s of CPU ({result.wall_seconds:.1f} s wall)"
    )
    return 0


def _run(args: argparse.Namespace, argv: Sequence[str] | None) -> int:
    from smcspo_gym.cli.set_options import parse_set_options  # imports the env, hence pybullet

    if args.suite == "observers":
        return _run_observer_suite(args, argv)
    if args.suite == "frontier":
        return _run_frontier_suite(args, argv)
    start = time.perf_counter()
    try:
        ev = evaluate(
            args.env,
            args.agents,
            options=parse_set_options(args.set),
            seeds=range(args.seed, args.seed + args.episodes),
            nominals=args.nominal,
            window_start=args.window_start,
            claims=not args.no_claims,
            progress=not args.quiet,
            workers=args.workers,
        )
    except (ValueError, FileNotFoundError, ImportError) as exc:
        return _fail(exc)
    except KeyboardInterrupt:
        return _fail("interrupted; no results written", 130)
    # A reader that went away (`| head`) mutes stdout; the files below are still written.
    emit(markdown_tables(ev))
    if ev.claims:
        emit(markdown_claims(ev))
    try:
        figures: list[Path] = []
        if not args.no_figures:
            from smcspo_gym.evaluation.figures import write_figures

            if not args.quiet:
                print(f"{PROG}: drawing the figures into {args.out}", file=sys.stderr, flush=True)
            figures, skipped = write_figures(ev, args.out)
            for note in skipped:
                print(f"skipped {note}", file=sys.stderr)
        extra = {
            "command": [PROG, *(sys.argv[1:] if argv is None else argv)],
            "wall_seconds": round(time.perf_counter() - start, 2),
        }
        results = write_results(ev, args.out, extra)
    except OSError as exc:
        return _fail(f"cannot write to {args.out}: {exc}", 1)
    except KeyboardInterrupt:
        return _fail("interrupted; results.json not written", 130)
    written = [*(str(p) for p in results), f"{len(figures)} figures"]
    emit(f"wrote {', '.join(written)} in {time.perf_counter() - start:.1f} s")
    if ev.errors:  # the finished agents are written above; say which did not finish
        more = f" (and {len(ev.errors) - 1} more, see results.json)" if len(ev.errors) > 1 else ""
        return _fail(
            f"{ev.errors[0]['error']}{more}; the other agents' results are in {args.out}", 1
        )
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
