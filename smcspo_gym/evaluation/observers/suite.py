"""The whole benchmark: :func:`run_suite` over the conditions, and its :class:`ObserverSuite`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from agents import SMCSPO, observers
from smcspo_gym.episodes import run_episode
from smcspo_gym.evaluation.observers.active import active_scores
from smcspo_gym.evaluation.observers.conditions import CONDITIONS, SENSITIVITY
from smcspo_gym.evaluation.observers.passive import passive_scores
from smcspo_gym.evaluation.observers.recording import Stream, record


@dataclass
class ObserverSuite:
    """The benchmark's results: per condition, the passive and active scores.

    Attributes:
        conditions: ``[{label, env_id, options, joint_names, dt, lambda_d, passive,
            spo_vs_eso_max_psi_gap, active}]``; ``active`` is ``None`` for the
            encoder-sensitivity condition; the gap is the largest ``|Psi^_spo - Psi^_eso|`` per
            joint over the whole run (start-up and reversals included), ``tuning="poles"``.
        streams: The recorded SMCSPO streams by label (for the figures).
        estimates: ``{label: {name: (psi_hat, qd_hat)}}`` under ``tuning="poles"``.
        seeds: The active scoring's seeds.
        window_start: Start of the metrics window, s.
    """

    conditions: list[dict[str, Any]]
    streams: dict[str, Stream]
    estimates: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]
    seeds: list[int]
    window_start: float
    wall_seconds: float = math.nan


def run_suite(
    *,
    seeds: Sequence[int] = (0,),
    window_start: float = 1.0,
    options: Mapping[str, Any] | None = None,
    conditions: Sequence[tuple[str, str, dict[str, Any]]] = CONDITIONS,
    sensitivity: tuple[str, str, dict[str, Any]] | None = SENSITIVITY,
    names: Sequence[str] = observers.NAMES,
    active: bool = True,
    noise_steps: int | None = None,
    progress: bool = False,
) -> ObserverSuite:
    """Run the observer benchmark (passive on every condition, active on :data:`CONDITIONS`).

    Args:
        seeds: Seeds of the active scoring's episodes; the passive recording uses the first.
        window_start: Start of the metrics window, s.
        options: Env options applied to every condition (``--set``; e.g. ``episode_seconds``).
        conditions: The conditions scored passively and actively.
        sensitivity: The condition scored passively only (``None``: none).
        names: The observers.
        active: Also run the active scoring.
        noise_steps: Samples of Levant's simulated noise gain (default 20000).
        progress: Print one line per stage on stderr.

    Raises:
        ValueError: For no seeds, a window start that is not before the episodes' end, an
            unknown observer, or an env option the conditions set themselves
            (``coulomb_friction``, ``encoder_counts``).
    """
    import time

    start = time.perf_counter()
    seeds = [int(s) for s in seeds]
    extra = _checked_request(seeds, names, options, conditions, sensitivity)
    plan = [(c, True) for c in conditions]
    if sensitivity is not None:
        plan.append((sensitivity, False))
    out: list[dict[str, Any]] = []
    streams: dict[str, Stream] = {}
    estimates: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    cache: dict[tuple[Any, ...], dict[str, Any]] = {}
    for (label, env_id, opts), with_active in plan:
        env_opts = {**opts, **extra}
        _say(progress, f"observer suite: {label} ({env_id}) passive")
        stream = record(label, env_id, env_opts, seeds[0])
        passive, estimates[label] = _passive(stream, window_start, names, noise_steps, cache)
        act = None
        if with_active and active:
            _say(progress, f"observer suite: {label} ({env_id}) active")
            act = _active(stream, env_opts, seeds, window_start, names)
        streams[label] = stream
        out.append(_condition_row(stream, env_opts, passive, estimates[label], act))
    return ObserverSuite(
        conditions=out,
        streams=streams,
        estimates=estimates,
        seeds=seeds,
        window_start=float(window_start),
        wall_seconds=time.perf_counter() - start,
    )


def _say(progress: bool, line: str) -> None:
    if progress:
        import sys

        print(line, file=sys.stderr)


def _checked_request(
    seeds: list[int],
    names: Sequence[str],
    options: Mapping[str, Any] | None,
    conditions: Sequence[tuple[str, str, dict[str, Any]]],
    sensitivity: tuple[str, str, dict[str, Any]] | None,
) -> dict[str, Any]:
    """The env options for every condition, after checking the seeds, names and options."""
    if not seeds:
        raise ValueError("no seeds given")
    unknown = [n for n in names if n not in observers.NAMES]
    if unknown:
        raise ValueError(f"unknown observer {unknown[0]!r}: choose from {observers.NAMES}")
    extra = dict(options or {})
    fixed = sorted(
        {k for _, _, o in [*conditions, *([sensitivity] if sensitivity else [])] for k in o}
    )
    clash = sorted(set(extra) & set(fixed))
    if clash:
        raise ValueError(
            f"the observer suite sets {clash[0]!r} itself in its conditions "
            f"({', '.join(fixed)}); drop it from the env options"
        )
    return extra


def _passive(
    stream: Stream,
    window_start: float,
    names: Sequence[str],
    noise_steps: int | None,
    cache: dict[tuple[Any, ...], dict[str, Any]],
) -> tuple[dict[str, Any], dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The passive scores of the recorded ``stream`` and the ``"poles"`` estimates, apart."""
    if window_start >= stream.trace.time[-1]:
        raise ValueError(
            f"the metrics window starts at {window_start:g} s, after the last control step "
            f"of {stream.env_id} at {stream.trace.time[-1]:g} s; pass a smaller window start"
        )
    if stream.trace.failure:
        raise ValueError(f"the SMCSPO recording on {stream.label} failed: {stream.trace.failure}")
    passive = passive_scores(
        stream, window_start, names, keep=True, noise_steps=noise_steps, cache=cache
    )
    estimates = {n: e.pop("estimates") for n, e in passive["poles"].items() if e is not None}
    for rows in passive.values():
        for e in rows.values():
            if e is not None:
                e.pop("estimates", None)
    return passive, estimates


def _active(
    stream: Stream,
    env_opts: dict[str, Any],
    seeds: list[int],
    window_start: float,
    names: Sequence[str],
) -> dict[str, Any]:
    """The active scores: the recorded run is the first seed's SMCSPO reference."""
    ref = [stream.trace]
    if len(seeds) > 1:
        env = gym.make(stream.env_id, **env_opts)
        try:
            ref += [run_episode(env, SMCSPO.from_env(env), s) for s in seeds[1:]]
        finally:
            env.close()
    return active_scores(stream.label, stream.env_id, env_opts, seeds, window_start, names, ref)


def _condition_row(
    stream: Stream,
    env_opts: dict[str, Any],
    passive: dict[str, Any],
    estimates: dict[str, tuple[np.ndarray, np.ndarray]],
    act: dict[str, Any] | None,
) -> dict[str, Any]:
    """One entry of :attr:`ObserverSuite.conditions`."""
    spo_eso = None
    if "spo" in estimates and "eso" in estimates:
        gap = np.abs(estimates["spo"][0] - estimates["eso"][0])
        spo_eso = np.max(gap, axis=0).tolist()
    return {
        "label": stream.label,
        "env_id": stream.env_id,
        "options": env_opts,
        "joint_names": stream.joint_names,
        "dt": stream.dt,
        "lambda_d": stream.lambda_d.tolist(),
        "encoder_resolution": None if stream.resolution is None else stream.resolution.tolist(),
        "passive": passive,
        "spo_vs_eso_max_psi_gap": spo_eso,
        "active": act,
    }
