"""``smcspo-sweep``: argument parsing for :func:`smcspo_gym.sweep.run_sweep`.

Examples::

    smcspo-sweep --env PUMA560-v0 --agents smcspo smc ctm --seeds 0 1 2 --workers 8
        --grid coulomb_friction=false,true payload_kg=0,1,2 --out sweeps/payload   # one line
    smcspo-sweep --spec sweep.toml --backend ray --address auto

A TOML spec holds the same keys (``env``, ``agents``, ``seeds``, ``nominal``, ``window_start``,
``out``, ``backend``, ``workers``, ``address``, ``episode_timeout``, ``baseline``, ``heatmap``,
and the tables ``[grid]`` of lists and ``[set]`` of values); options given on the command line
override it.

Bad input (an unknown env, agent, option or backend, a bad value in any cell, a bad seed, a
heatmap axis that is not swept, an output folder that cannot be written or that holds another
sweep, a Ray ``--address`` where no cluster answers or that Ray cannot join) prints one line
on stderr and exits with status 2 before any episode runs and before any file is written.
Exit status 1 if any episode failed (each is a row with its error), 0 if all ran.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smcspo_gym import __version__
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

PROG = "smcspo-sweep"
DEFAULT_AGENTS = ("smcspo", "smc", "ctm")
DEFAULT_OUT = Path("sweep")


def build_parser() -> argparse.ArgumentParser:
    """The ``smcspo-sweep`` argument parser (defaults ``None``: a TOML spec may fill them)."""
    p = OneLineParser(
        prog=PROG,
        description="Run agents x conditions x seeds, one episode per cell, on a local process "
        "pool or Ray; write episodes.csv (one row per episode, resumable), summary.csv and a "
        "heatmap of the error ratio against a baseline agent.",
    )
    p.add_argument("--spec", type=Path, default=None, help="a TOML sweep spec")
    p.add_argument("--env", nargs="+", default=None, metavar="ENV_ID", help="env ids")
    p.add_argument(
        "--agents",
        nargs="+",
        default=None,
        metavar="AGENT",
        help=agent_help(DEFAULT_AGENTS),
    )
    p.add_argument(
        "--grid",
        nargs="+",
        default=None,
        metavar="OPTION=V1,V2",
        help="grid axes: an env option and its values, e.g. payload_kg=0,1,2",
    )
    p.add_argument(
        "--set",
        action="append",
        default=None,
        metavar="KEY=VALUE",
        help="an env option for every cell, repeatable, e.g. --set episode_seconds=4",
    )
    p.add_argument(
        "--seeds", nargs="+", type=non_negative_int, default=None, help="seeds (default: 0)"
    )
    p.add_argument("--nominal", default=None, help="classical agents' nominal model (paper)")
    p.add_argument(
        "--window-start",
        type=non_negative_float,
        default=None,
        metavar="SECONDS",
        help="metrics window start, s (default: 1, as smcspo-eval)",
    )
    p.add_argument(
        "--backend", choices=("local", "ray"), default=None, help="local (default) or ray"
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        help=f"local worker processes, or a local Ray's CPUs (default: {os.cpu_count()})",
    )
    p.add_argument("--address", default=None, help="a Ray cluster's address, e.g. auto")
    p.add_argument(
        "--episode-timeout",
        type=non_negative_float,
        default=None,
        metavar="SECONDS",
        help="local backend: kill an episode that runs longer than this wall time and record "
        "it as a failed row; 0 for no limit (default: 60 s + 20 s per simulated second, 220 s "
        "for an 8 s episode, about 100 times what an honest episode takes)",
    )
    p.add_argument(
        "--out", type=folder_path, default=None, help=f"output folder (default: {DEFAULT_OUT})"
    )
    p.add_argument(
        "--baseline", default=None, help="the heatmap's reference agent (default: smcspo)"
    )
    p.add_argument(
        "--heatmap",
        default=None,
        metavar="X,Y",
        help="two grid axes for the heatmap (default: the first two)",
    )
    p.add_argument("--no-figures", action="store_true", help="write no heatmap")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no notes on stderr")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return p


def _fail(message: object, status: int = 2) -> int:
    text = " ".join(str(message).split()) or type(message).__name__
    print(f"{PROG}: error: {text}", file=sys.stderr)
    return status


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """The spec file's settings with the command line's on top."""
    from smcspo_gym.cli.set_options import parse_set_options
    from smcspo_gym.sweep.grid import load_toml, parse_axis

    data: dict[str, Any] = load_toml(args.spec) if args.spec else {}
    if isinstance(data.get("heatmap"), str):
        data["heatmap"] = [a.strip() for a in data["heatmap"].split(",")]
    given = {
        "env": args.env,
        "agents": args.agents,
        "seeds": args.seeds,
        "nominal": args.nominal,
        "window_start": args.window_start,
        "backend": args.backend,
        "workers": args.workers,
        "address": args.address,
        "out": args.out,
        "baseline": args.baseline,
        "heatmap": None if args.heatmap is None else [a.strip() for a in args.heatmap.split(",")],
        "episode_timeout": args.episode_timeout,
    }
    data.update({k: v for k, v in given.items() if v is not None})
    if args.grid is not None:
        axes = [parse_axis(item) for item in args.grid]
        names = [n for n, _ in axes]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"--grid gives axis {twice[0]!r} twice")
        data["grid"] = dict(axes)
    if args.set is not None:
        data["set"] = {**data.get("set", {}), **parse_set_options(args.set)}
    return data


def _check_types(data: dict[str, Any]) -> None:
    for key in ("workers",):
        value = data.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise ValueError(f"{key} must be a whole number, got {value!r}")
        if value is not None and value < 1:
            raise ValueError(f"{key} must be >= 1, got {value!r}")
    for key in ("nominal", "address", "baseline", "backend"):
        value = data.get(key)
        if value is not None and not isinstance(value, str):
            raise ValueError(f"{key} must be a string, got {value!r}")
    seeds = data.get("seeds")
    if seeds is not None and not isinstance(seeds, list):
        raise ValueError(f"seeds must be a list of integers, got {seeds!r}")


@dataclass(frozen=True)
class _Plan:
    """A checked sweep, before any file is written: its settings, cells and backend."""

    data: dict[str, Any]
    spec: Any  # smcspo_gym.sweep.grid.SweepSpec
    cells: list[Any]
    heatmap: tuple[str, ...] | None
    backend: Any


def _plan(args: argparse.Namespace) -> _Plan:
    """The sweep that ``args`` ask for, every value checked.

    Raises:
        ValueError, TypeError, FileNotFoundError, ImportError: For bad input (one line each).
    """
    from smcspo_gym.sweep import check_heatmap
    from smcspo_gym.sweep.backends import make_backend
    from smcspo_gym.sweep.grid import SweepSpec

    data = _settings(args)
    _check_types(data)
    spec = SweepSpec.build(
        envs=data.get("env", ["PUMA560-v0"]),
        agents=data.get("agents", list(DEFAULT_AGENTS)),
        grid=data.get("grid", {}),
        fixed=data.get("set", {}),
        seeds=data.get("seeds", [0]),
        **{k: data[k] for k in ("nominal", "window_start") if k in data},
    )
    cells = spec.cells()  # every value checked here, before any work
    heatmap = data.get("heatmap")
    check_heatmap(spec, tuple(heatmap) if heatmap else None, data.get("baseline"))
    backend = make_backend(
        data.get("backend", "local"),
        data.get("workers"),
        data.get("address"),
        data.get("episode_timeout"),
    )
    return _Plan(data, spec, cells, tuple(heatmap) if heatmap else None, backend)


def _out_problem(args: argparse.Namespace, out_name: Any) -> str | None:
    """Why the sweep cannot write to ``out_name`` (or draw its figures), or ``None``."""
    if not str(out_name).strip():
        return "out must be a folder name, got '' (it would write into the current folder)"
    out = Path(out_name)
    if out.exists() and not out.is_dir():
        return f"--out {out} exists and is not a folder"
    if not args.no_figures:
        import importlib.util

        if importlib.util.find_spec("matplotlib") is None:
            return 'matplotlib is missing: install the eval extra, pip install ".[eval]"'
    return None


def _run(args: argparse.Namespace, plan: _Plan, out: Path, created: list[Path]) -> int:
    """Join the backend, run the sweep into ``out`` and report; the exit status."""
    from smcspo_gym.sweep import run_sweep
    from smcspo_gym.sweep.store import SpecMismatchError

    backend = plan.backend
    connect = getattr(backend, "connect", None)
    if connect is not None:  # join Ray's cluster before sweep.json and episodes.csv exist
        try:
            connect()
        except (ValueError, ImportError) as exc:
            remove_folders(created)
            return _fail(exc)
    try:
        result = run_sweep(
            plan.spec,
            out,
            backend=backend,
            heatmap=plan.heatmap,
            baseline=plan.data.get("baseline"),
            figures=not args.no_figures,
            progress=not args.quiet,
        )
    except SpecMismatchError as exc:
        remove_folders(created)
        return _fail(exc)
    except KeyboardInterrupt:
        return _fail("interrupted; the rows written so far are kept, rerun to resume", 130)
    except OSError as exc:
        return _fail(f"cannot write to {out}: {exc}", 1)
    finally:
        close = getattr(backend, "close", None)
        if close is not None:
            close()
    if not args.quiet and not args.no_figures and result.heatmap_skipped:
        print(f"{PROG}: note: no heatmap: {result.heatmap_skipped}", file=sys.stderr)
    emit(
        f"{len(plan.cells)} cells: {result.new} run now, {result.skipped} already recorded, "
        f"{result.failed} failed; wrote {out / 'episodes.csv'}, "
        + ", ".join(str(p) for p in result.files)
    )
    return 1 if result.failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``smcspo-sweep``; returns the exit status."""
    guard_streams()
    args = build_parser().parse_args(argv)
    try:
        plan = _plan(args)
    except (ValueError, TypeError, FileNotFoundError, ImportError) as exc:
        return _fail(exc)
    problem = _out_problem(args, plan.data.get("out", DEFAULT_OUT))
    if problem is not None:
        return _fail(problem)
    out = Path(plan.data.get("out", DEFAULT_OUT))
    try:
        created = prepare_out_folder(out, PROG)
    except OSError as exc:
        return _fail(f"--out {out} cannot be created or written: {exc.strerror or exc}")
    return _run(args, plan, out, created)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
