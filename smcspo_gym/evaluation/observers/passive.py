"""Passive scoring: each observer driven offline by a recorded stream, against the true ``Psi``."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents import observers
from agents.observers import analysis
from smcspo_gym.episodes import rms
from smcspo_gym.evaluation.observers.conditions import IDEAL_COUNT, REVERSAL_SECONDS, TUNING_RULES
from smcspo_gym.evaluation.observers.recording import Stream


def make_observer(name: str, stream: Stream, tuning: str) -> observers.Observer:
    """``name`` tuned from the stream's ``lambda_d`` under ``tuning``, as the laws build it."""
    kwargs: dict[str, Any] = {}
    option = observers.observer_class(name).resolution_option
    if option is not None and stream.resolution is not None:
        kwargs[option] = stream.resolution
    with warnings.catch_warnings():  # the suite tabulates every observer under both rules
        warnings.simplefilter("ignore", observers.TuningWarning)
        return observers.make(name, stream.model, stream.dt, stream.lambda_d, tuning, **kwargs)


def drive(ob: observers.Observer, stream: Stream) -> tuple[np.ndarray, np.ndarray]:
    """``Psi^`` and ``qd^`` at ``t_1 .. t_(T-1)`` of an observer driven by the stream.

    Update ``k`` takes ``(q_meas(t_k), u_(k-1))``; row ``k - 1`` of the result is the estimate at
    ``t_k``, to be compared with ``Psi_(k-1)`` and ``qd(t_k)`` (see the module docstring).
    """
    ob.reset(stream.q_meas[0])
    u = stream.trace.torque
    psi_hat, qd_hat = [], []
    for k in range(1, len(stream.q_meas)):
        est = ob.update(stream.q_meas[k], u[k - 1])
        psi_hat.append(est.perturbation_hat)
        qd_hat.append(est.qd_hat)
    return np.array(psi_hat), np.array(qd_hat)


def aligned_truth(stream: Stream) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_k, Psi_(k-1), qd(t_k))`` for ``k = 1 .. T-1``: the truth :func:`drive`'s rows meet."""
    tr = stream.trace
    return tr.time[1:], tr.perturbation[:-1], tr.qd[1:]


def reversal_times(stream: Stream) -> list[np.ndarray]:
    """Per joint, the instants (s) where the reference velocity changes sign."""
    tr = stream.trace
    out = []
    for j in range(tr.qd_ref.shape[1]):
        v = tr.qd_ref[:, j]
        idx = np.flatnonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0) + 1
        out.append(tr.time[idx])
    return out


def score(
    psi_hat: np.ndarray, qd_hat: np.ndarray, stream: Stream, window_start: float
) -> dict[str, list[float]]:
    """The passive metrics per joint (see the module docstring) of one driven observer."""
    t, psi, qd = aligned_truth(stream)
    err = psi_hat - psi
    mask = t >= window_start - 1e-9
    rel = rms(err[mask]) / rms(psi[mask])
    qd_rms = rms((qd_hat - qd)[mask])
    start = t < t[0] + REVERSAL_SECONDS
    startup = np.max(np.abs(err[start]), axis=0)
    peaks = []
    for j, times in enumerate(reversal_times(stream)):
        worst = math.nan
        for tr in times[times >= window_start - 1e-9]:
            sel = (t >= tr - 1e-9) & (t < tr + REVERSAL_SECONDS)
            if sel.any():
                peak = float(np.max(np.abs(err[sel, j])))
                worst = peak if math.isnan(worst) else max(worst, peak)
        peaks.append(worst)
    return {
        "psi_rel_rms": rel.tolist(),
        "qd_rms": qd_rms.tolist(),
        "reversal_peak": peaks,
        "startup_peak": startup.tolist(),
    }


def properties(
    ob: observers.Observer,
    stream: Stream,
    noise_steps: int | None = None,
    cache: dict[tuple[Any, ...], dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The observer's parameter, -3 dB bandwidth and noise gain per joint (for the table).

    ``noise_steps``: samples of Levant's simulated noise gain (default: the analysis's).
    ``cache``: results by observer, parameter, ``dt`` and encoder count, shared between the
    conditions of one robot (they depend on nothing else).
    """
    count = stream.resolution if stream.resolution is not None else IDEAL_COUNT
    key = (
        ob.name,
        tuple(ob.omega.tolist()),
        ob.dt,
        tuple(np.broadcast_to(np.asarray(count, float), (ob.n,)).tolist()),
        tuple(getattr(ob, "psi_bound", np.zeros(0)).tolist()),
    )
    if cache is not None and key in cache:
        return cache[key]
    cls = type(ob)
    bandwidth: list[float | None] = []
    for w in ob.omega.tolist():
        if cls.response is None:
            bandwidth.append(None)  # nonlinear: no amplitude-free bandwidth
        else:
            bandwidth.append(analysis.bandwidth_3db(ob.name, w, stream.dt))
    steps = noise_steps if cls.noise_gain_method == "simulate" else None
    if cls.estimates_perturbation:
        gain = analysis.noise_gain(ob, count, steps=steps).tolist()
    else:
        gain = [0.0] * ob.n
    out = {
        "omega": ob.omega.tolist(),
        "bandwidth_3db": bandwidth,
        "noise_gain": gain,
        "noise_count": np.broadcast_to(np.asarray(count, float), (ob.n,)).tolist(),
    }
    if cache is not None:
        cache[key] = out
    return out


def passive_scores(
    stream: Stream,
    window_start: float,
    names: Sequence[str] = observers.NAMES,
    tunings: Sequence[str] = TUNING_RULES,
    keep: bool = False,
    noise_steps: int | None = None,
    cache: dict[tuple[Any, ...], dict[str, Any]] | None = None,
) -> dict[str, dict[str, Any]]:
    """Every observer under every tuning rule, driven by the stream: ``{tuning: {name: ...}}``.

    Each entry holds the metrics of :func:`score` and the :func:`properties`, or ``None`` where
    the rule is not defined (Levant's under ``"bandwidth"``). ``keep=True`` keeps the driven
    ``psi_hat`` and ``qd_hat`` under ``"estimates"`` (for the figures); ``noise_steps`` and
    ``cache`` go to :func:`properties`.
    """
    out: dict[str, dict[str, Any]] = {}
    for tuning in tunings:
        rows: dict[str, Any] = {}
        for name in names:
            try:
                ob = make_observer(name, stream, tuning)
            except ValueError as exc:
                if tuning not in observers.observer_class(name).tunings:
                    rows[name] = None  # the rule is not defined for it (Levant's "bandwidth")
                    continue
                raise ValueError(f"observer {name!r}, tuning {tuning!r}: {exc}") from exc
            props = dict(properties(ob, stream, noise_steps, cache))
            psi_hat, qd_hat = drive(ob, stream)
            entry = {**score(psi_hat, qd_hat, stream, window_start), **props}
            if keep:
                entry["estimates"] = (psi_hat, qd_hat)
            rows[name] = entry
        out[tuning] = rows
    return out
