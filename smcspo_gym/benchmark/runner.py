"""``smcspo-score run`` and ``check``: run a protocol for one agent into an entry folder; re-run it.

:func:`run_entry` runs every episode of the protocol that the folder does not hold yet, on the
sweep's backends (:mod:`smcspo_gym.sweep.backends`: local spawned workers, or Ray), and appends
each row as it arrives; a run stopped by Ctrl-C or ``kill -9`` resumes where it stopped, and
gives the same rows as one that was not stopped (the episodes are deterministic; only the
timing fields differ). :func:`check_entry` re-simulates episodes of an entry and compares every
metric with the file, the repeatability check of ARCH-COMP.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smcspo_gym.benchmark import entry
from smcspo_gym.benchmark.episode import (
    EpisodeCell,
    cell_id,
    run_episode_row,
)
from smcspo_gym.benchmark.track_v1 import Protocol, protocol

__all__ = ["CHECK_RTOL", "check_entry", "plan", "run_entry"]

#: ``check``'s tolerance: relative, on every metric (determinism is exact here).
CHECK_RTOL = 1e-9
QUICK_NOTE = "a --quick subset: its score is not comparable with the full protocol's"


def plan(proto: Protocol, agent: str, arms: Sequence[str]) -> list[EpisodeCell]:
    """The episodes of ``agent`` on the protocol's cells of ``arms``, in the protocol's order.

    An arm of the base protocol outside a quick subset's (a trained policy's own arm) gets the
    subset's references, conditions and seeds.
    """
    base = [a.env_id for a in protocol(proto.base_version).arms]
    ordered = [a for a in base if a in arms]
    return [
        EpisodeCell(
            cell_id(env_id, ref, cond, seed),
            proto.base_version,
            proto.quick,
            agent,
            env_id,
            ref,
            cond,
            seed,
            proto.episode_seconds,
        )
        for env_id in ordered
        for ref in (r.name for r in proto.references)
        for cond in (c.name for c in proto.conditions)
        for seed in proto.seeds
    ]


def _describe(agent: str, proto: Protocol, declared: str | None) -> dict[str, Any]:
    """The manifest's fields about the agent: its kind, class, arms, hyperparameters, training."""
    from smcspo_gym.sweep.agent_specs import resolve_agent

    spec = resolve_agent(agent).eval_spec
    arms = [a.env_id for a in proto.arms]
    hyper: dict[str, Any] = {}
    training = None
    if spec.kind in ("residual", "rl"):
        assert spec.path is not None
        hyper, training, env_id = entry.trained_details(spec.path)
        held = [a.env_id for a in protocol(proto.base_version).arms]
        if env_id and env_id not in held:
            raise ValueError(
                f"{agent!r} was trained on {env_id}, which {proto.version} does not hold "
                f"(its arms: {', '.join(held)})"
            )
        if env_id:  # a trained policy covers the arm it was trained on
            arms = [env_id]
    elif spec.classical:
        hyper = {
            "gains": "the defaults: the paper's design rule (eqs. (39), (43), (47))",
            "nominal": {a.env_id: a.nominal for a in proto.arms},
        }
    else:
        from smcspo_gym.factories import resolve_factory

        hyper = dict(getattr(resolve_factory(agent), "hyperparameters", None) or {})
    return {
        "agent_kind": spec.kind,
        "information": entry.information_class(agent, declared),
        "arms": arms,
        "hyperparameters": hyper,
        "training": training,
    }


def _manifest(proto: Protocol, agent: str, about: dict[str, Any], planned: int) -> dict[str, Any]:
    from smcspo_gym import __version__
    from smcspo_gym.bench.machine import machine_info

    doc = {
        "schema": 1,
        "protocol": proto.version,
        "base_protocol": proto.base_version,
        "quick": proto.quick,
        "comparable": not proto.quick,
        "agent": agent,
        **about,
        "package": {"version": __version__, "git_commit": entry.git_commit()},
        "machine": machine_info(),
        "episodes_planned": planned,
        "episodes_done": 0,
        "complete": False,
        "wall_seconds": 0.0,
        "cpu_seconds": 0.0,
    }
    if proto.quick:
        doc["note"] = QUICK_NOTE
    return doc


def _open_folder(out: Path, proto: Protocol, agent: str) -> dict[str, Any] | None:
    """The folder's manifest if it holds this run (to resume), ``None`` if new; else refuse."""
    if (out / entry.MANIFEST_NAME).exists():
        old = entry.read_manifest(out)
        if (old["protocol"], old["agent"]) != (proto.version, agent):
            raise ValueError(
                f"{out} holds the entry of {old['agent']!r} on {old['protocol']}, not of "
                f"{agent!r} on {proto.version}: choose another --out"
            )
        return old
    if out.exists() and any(out.iterdir()):
        raise ValueError(f"{out} is not empty and holds no entry: choose another --out")
    return None


def run_entry(
    agent: str,
    out: Path,
    protocol_name: str = "track-v1",
    quick: bool = False,
    workers: int = 1,
    address: str | None = None,
    information: str | None = None,
    progress: Callable[[int, int], Any] | None = None,
) -> dict[str, Any]:
    """Run the protocol for ``agent`` into ``out``, resuming what is there; the manifest.

    Args:
        agent: Any agent spec ``smcspo-eval`` accepts.
        out: The entry folder.
        protocol_name: The protocol (``track-v1``).
        quick: Run the quick subset (not comparable).
        workers: Worker processes (``0``: in this process), or a local Ray's CPUs.
        address: A Ray cluster's address (runs on Ray).
        information: A ``MODULE:FACTORY``'s declared information class.
        progress: Called with ``(done, planned)`` after each episode.

    Returns:
        The manifest as written, and under ``"lost"`` (not written) the episodes the backend
        lost (a worker that died, an episode past its timeout): they are not rows, so that a
        resume runs them again. An agent's own error is a row (a failed episode).

    Raises:
        ValueError: For a bad agent, protocol or folder.
    """
    proto = protocol(protocol_name, quick)
    out = Path(out)
    old = _open_folder(out, proto, agent)
    about = _describe(agent, proto, information)
    cells = plan(proto, agent, about["arms"])
    rows = entry.read_episodes(out, drop_torn=True) if old else []
    done = {row["key"] for row in rows}
    todo = [c for c in cells if c.key not in done]
    manifest = _manifest(proto, agent, about, len(cells))
    if old:
        manifest["wall_seconds"] = old["wall_seconds"]
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    count = [len(done)]
    entry.write_manifest(out, manifest)
    lost: list[str] = []

    def on_row(row: dict[str, Any]) -> None:
        if "status" in row:  # the backend lost the episode (a dead worker, a timeout): not a
            lost.append(f"{row['key']}: {row.get('error')}")  # result; a resume reruns it
            return
        entry.append_row(out, row)
        count[0] += 1
        if progress is not None:
            progress(count[0], len(cells))

    try:
        _execute(todo, on_row, workers, address)
    finally:
        _finish(out, manifest, len(cells), (old or {}).get("wall_seconds", 0.0), start)
    manifest["lost"] = lost
    return manifest


def _execute(
    todo: list[Any], on_row: Callable[[dict[str, Any]], None], workers: int, address: str | None
) -> None:
    """Run the episodes ``todo``: in this process (``workers == 0``), on local workers or Ray."""
    if workers == 0 and not address:
        for cell in todo:
            on_row(run_episode_row(cell))
    elif todo:
        from smcspo_gym.sweep.backends import make_backend

        backend = make_backend(
            "ray" if address else "local", workers or None, address, task=run_episode_row
        )
        backend.run(todo, on_row)


def _finish(
    out: Path, manifest: dict[str, Any], planned: int, earlier_wall: float, start: float
) -> None:
    """Write the manifest's totals from the episodes on disk (a resumed run's wall added)."""
    final = entry.read_episodes(out)
    manifest["episodes_done"] = len(final)
    manifest["complete"] = len(final) == planned
    manifest["cpu_seconds"] = round(sum(r["cpu_seconds"] for r in final), 3)
    manifest["wall_seconds"] = round(earlier_wall + time.perf_counter() - start, 3)
    entry.write_manifest(out, manifest)


def _close(a: Any, b: Any, rtol: float) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_close(x, y, rtol) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a == b or math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)
    return a == b


def check_entry(folder: Path, sample: int = 1, seed: int | None = None) -> list[str]:
    """Re-simulate ``sample`` random episodes of an entry; the differences (none: it reproduces).

    Every metric must equal the file's to :data:`CHECK_RTOL` relative, and the failure must be
    the same (the timing fields are not compared).

    Raises:
        ValueError: For a folder that is no valid entry, or ``sample < 1``.
    """
    if sample < 1:
        raise ValueError(f"--sample must be >= 1, got {sample}")
    manifest, rows = entry.read_entry(Path(folder))
    if not rows:
        raise ValueError(f"{folder} holds no episodes")
    rng = np.random.default_rng(seed)
    picked = rng.choice(len(rows), size=min(sample, len(rows)), replace=False)
    proto = protocol(manifest["base_protocol"], manifest["quick"])
    problems = []
    for index in sorted(int(i) for i in picked):
        row = rows[index]
        cell = EpisodeCell(
            row["key"],
            proto.base_version,
            proto.quick,
            manifest["agent"],
            row["arm"],
            row["reference"],
            row["condition"],
            row["seed"],
            proto.episode_seconds,
        )
        again = run_episode_row(cell)
        if again["failure"] != row["failure"]:
            problems.append(f"{row['key']}: failure {row['failure']!r} != {again['failure']!r}")
        old, new = row["metrics"] or {}, again["metrics"] or {}
        for name in sorted(set(old) | set(new)):
            if not _close(old.get(name), new.get(name), CHECK_RTOL):
                problems.append(f"{row['key']}: {name} {old.get(name)!r} != {new.get(name)!r}")
    return problems
