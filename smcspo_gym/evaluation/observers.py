"""The observer benchmark (issue 13): ``smcspo-eval --suite observers``.

Every observer of :data:`agents.observers.NAMES` is scored against the true lumped perturbation
``Psi`` of eq. (13) that the env reports (``info["perturbation"]``), position-only, on
SCARA-v0 and on PUMA560-v0 with and without the Corke Coulomb friction (:data:`CONDITIONS`).

**Passive scoring** (:func:`passive_scores`). One SMCSPO closed-loop episode is recorded by
:func:`smcspo_gym.episodes.run_episode` (the one episode loop) with the measured positions taken
alongside (:class:`Stream`); then each observer is driven offline by the same ``(q_meas, u)``
stream, under both tuning rules (``"poles"``, ``"bandwidth"``). The time alignment: the
observation at ``t_k`` carries ``q_meas(t_k)``; ``u_k = info["torque"]`` is held over
``[t_k, t_k+1]``; ``Psi_k = info["perturbation"]`` is the true ``Psi`` averaged over that same
interval. The observer is reset at ``q_meas(t_0)`` and its update ``k`` (``k >= 1``) takes
``(q_meas(t_k), u_(k-1))``, so its estimate after update ``k`` is the estimate at ``t_k`` and has
seen the interval ``[t_(k-1), t_k]``: it is compared with ``Psi_(k-1)`` (the interval just ended,
the most recent ``Psi`` any causal observer can know; the one the analytic transfer functions
predict when fed ``Psi`` through a zero-order hold, see ``tests/test_observer_protocol.py``) and
``qd_hat`` with the true ``qd(t_k)``. Per joint, over the metrics window (``t_k >=`` window
start, default 1 s as the paper's comparison):

- ``psi_rel_rms``: ``RMS(Psi^ - Psi) / RMS(Psi)`` (1 for the SO, which has no ``Psi^``);
- ``qd_rms``: ``RMS(qd^ - qd)``, rad/s;
- ``reversal_peak``: the largest ``|Psi^ - Psi|`` in the :data:`REVERSAL_SECONDS` after each sign
  change of the reference velocity ``qd_ref`` in the window (the Coulomb jumps), rad/s^2;
- ``startup_peak``: the largest ``|Psi^ - Psi|`` in the first :data:`REVERSAL_SECONDS` (the
  start-up offset, before the window).

The same is repeated on PUMA560-v0 with a 1000-count encoder (:data:`SENSITIVITY`). Beside each
observer the table gives its -3 dB bandwidth of ``Psi^/Psi`` and its noise gain (the RMS of
``Psi^`` for white encoder noise of one count, :func:`agents.observers.analysis.noise_gain`),
so that the reader sees what each tuning rule equalises. The Kalman filter is given the env's
encoder resolution (``env.unwrapped.encoder.resolution``; ``None`` on SCARA's ideal positions,
which leaves its gain unchanged: only the noise ratio sets it).

**Active scoring** (:func:`active_scores`). SMC (eq. (53)) and CTM (eq. (54)) on each observer
in closed loop (``SMC.from_env(env, observer=name)``, a position-only env, ``tuning="poles"``),
one episode per seed: RMS tracking error, RMS torque change per step (control activity,
Section 9) and failures. CTM on the ESO is named ``adrc`` (linear ADRC). SMCSPO, the recorded
run, is the reference row.

**The measured magnitude** of ``|Psi~/Psi|`` for the figure beside the analytic one comes two
ways. Mainly (:func:`sine_response`), each observer is driven by the exact samples of
``q'' = Psi = A sin(w t)`` with ``u = 0`` at the env's ``dt`` and ``lambda_d``, and the
steady-state ``Psi^`` is projected on ``e^{j w t_k}``: this measures the discrete observer as
implemented (amplitude small enough for the SPO to stay in its boundary layer). Where the closed
-loop ``Psi`` has the power for it, the H1 estimate from the passive run
(:func:`measured_magnitude`: Welch's cross spectrum of ``Psi`` and ``Psi~`` over the auto
spectrum of ``Psi``, in the window) is drawn too, at the frequencies where their coherence
exceeds :data:`COHERENCE_MIN`; the SMCSPO runs' ``Psi`` lies mostly below ``lambda_d / 5``, so
these points are few.

Output (:func:`write_observer_results`): ``observers.json`` and ``observers.csv`` in the output
folder, through :mod:`smcspo_gym.io` (a file pair of their own: their rows are observers, not
agents, so they do not share results.json's schema), and the figures of
:mod:`smcspo_gym.evaluation.observer_figures`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO, observers
from agents.observers import analysis
from smcspo_gym.episodes import Trace, rms, run_episode, summarise

#: The benchmark's conditions: (label, env id, env options).
CONDITIONS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("SCARA", "SCARA-v0", {}),
    ("PUMA Corke Coulomb", "PUMA560-v0", {"coulomb_friction": True}),
    ("PUMA no Coulomb", "PUMA560-v0", {"coulomb_friction": False}),
)
#: The encoder-sensitivity condition (passive scoring only).
SENSITIVITY: tuple[str, str, dict[str, Any]] = (
    "PUMA Corke Coulomb, 1000 counts",
    "PUMA560-v0",
    {"coulomb_friction": True, "encoder_counts": 1000},
)
TUNING_RULES = ("poles", "bandwidth")
LAWS = ("smc", "ctm")
#: The window after each reference velocity reversal (and after the start), s.
REVERSAL_SECONDS = 0.5
#: Coherence above which the measured |Psi~/Psi| is drawn.
COHERENCE_MIN = 0.9
#: Noise of one "count" on an env with ideal positions (SCARA), rad: the noise gain is given per
#: microradian there.
IDEAL_COUNT = 1e-6


def law_label(law: str, observer: str) -> str:
    """A law on an observer as an agent name: ``smc:eso``, ``ctm:dob``; ``adrc`` is ``ctm:eso``."""
    return "adrc" if (law, observer) == ("ctm", "eso") else f"{law}:{observer}"


def observer_kwargs(name: str, env: gym.Env) -> dict[str, Any]:
    """The options an observer takes from the env: the Kalman filter's encoder resolution."""
    if name != "kalman":
        return {}
    resolution = getattr(getattr(env.unwrapped, "encoder", None), "resolution", None)
    return {} if resolution is None else {"resolution": np.asarray(resolution, float).copy()}


# ---------------------------------------------------------------------------------- recording
class _Recorder:
    """Wraps an agent; records the measured positions of every observation it is given."""

    def __init__(self, agent: Any, n: int) -> None:
        self.agent = agent
        self.n = n
        self.q_meas: list[np.ndarray] = []
        self.lambda_d = agent.lambda_d

    def reset(self) -> None:
        self.q_meas.clear()
        self.agent.reset()

    def predict(self, observation: np.ndarray, **kwargs: Any) -> Any:
        self.q_meas.append(np.array(observation[: self.n], dtype=float))
        return self.agent.predict(observation, **kwargs)

    @property
    def estimate(self) -> Any:
        return self.agent.estimate


@dataclass
class Stream:
    """A recorded SMCSPO episode: the ``(q_meas, u)`` stream and the truth, T control steps.

    Attributes:
        label: The condition's label.
        env_id: The env id.
        options: Its env options.
        trace: The episode's :class:`~smcspo_gym.episodes.Trace` (true ``q``, ``qd``,
            ``torque`` = ``u_k``, ``perturbation`` = ``Psi_k``, at / over ``t_k``).
        q_meas: The measured positions of the observations at ``t_k``, shape (T, n).
        model: The paper's nominal model (what the observers may know).
        dt: Control period, s.
        lambda_d: SMCSPO's (the paper's) pole location per joint, rad/s.
        resolution: The encoder resolution per joint, rad, or ``None`` (ideal positions).
        joint_names: The joints' names.
    """

    label: str
    env_id: str
    options: dict[str, Any]
    trace: Trace
    q_meas: np.ndarray
    model: Any
    dt: float
    lambda_d: np.ndarray
    resolution: np.ndarray | None
    joint_names: list[str]
    env_kwargs: dict[str, Any] = field(default_factory=dict)


def record(label: str, env_id: str, options: Mapping[str, Any], seed: int = 0) -> Stream:
    """One SMCSPO closed-loop episode, its measured positions recorded alongside."""
    env = gym.make(env_id, **dict(options))
    try:
        agent = SMCSPO.from_env(env)
        recorder = _Recorder(agent, agent.n)
        trace = run_episode(env, recorder, seed)
        base = env.unwrapped
        q_meas = np.array(recorder.q_meas[: trace.steps])
        resolution = base.encoder.resolution
        return Stream(
            label=label,
            env_id=env_id,
            options=dict(options),
            trace=trace,
            q_meas=q_meas,
            model=base.nominal_model,
            dt=float(base.dt),
            lambda_d=np.asarray(agent.lambda_d, float).copy(),
            resolution=None if resolution is None else np.asarray(resolution, float).copy(),
            joint_names=list(base.spec_robot.joint_names),
        )
    finally:
        env.close()


# ---------------------------------------------------------------------------------- passive
def make_observer(name: str, stream: Stream, tuning: str) -> observers.Observer:
    """``name`` tuned from the stream's ``lambda_d`` under ``tuning``, as the laws build it."""
    kwargs: dict[str, Any] = {}
    if name == "kalman" and stream.resolution is not None:
        kwargs["resolution"] = stream.resolution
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
    bandwidth: list[float | None] = []
    for w in ob.omega.tolist():
        if ob.name == "levant":
            bandwidth.append(None)  # nonlinear: no amplitude-free bandwidth
        else:
            bandwidth.append(analysis.bandwidth_3db(ob.name, w, stream.dt))
    steps = noise_steps if ob.name == "levant" else None
    gain = analysis.noise_gain(ob, count, steps=steps).tolist() if ob.name != "so" else [0.0] * ob.n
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
                if tuning == "bandwidth" and name == "levant":
                    rows[name] = None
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


# ---------------------------------------------------------------------------------- active
def active_scores(
    label: str,
    env_id: str,
    options: Mapping[str, Any],
    seeds: Sequence[int],
    window_start: float,
    names: Sequence[str] = observers.NAMES,
    reference: Sequence[Trace] | None = None,
) -> dict[str, dict[str, Any]]:
    """SMC and CTM on every observer, closed loop, position-only: ``{agent name: metrics}``.

    ``reference``: SMCSPO's traces on the same condition (the first row), if given.
    """
    env = gym.make(env_id, **dict(options))
    try:
        rows: dict[str, dict[str, Any]] = {}
        if reference is not None:
            rows["smcspo"] = _active_entry("smcspo", "spo", summarise(reference, window_start))
        for law in LAWS:
            cls = SMC if law == "smc" else CTM
            for name in names:
                agent = cls.from_env(
                    env, observer=name, observer_kwargs=observer_kwargs(name, env) or None
                )
                traces = [run_episode(env, agent, s) for s in seeds]
                rows[law_label(law, name)] = _active_entry(
                    law, name, summarise(traces, window_start)
                )
        return rows
    finally:
        env.close()


def _active_entry(law: str, observer: str, s: Any) -> dict[str, Any]:
    return {
        "law": law,
        "observer": observer,
        "rms_error": s.rms_error.tolist(),
        "max_error": s.max_error.tolist(),
        "rms_torque_step": s.rms_torque_step.tolist(),
        "velocity_error_rms": None
        if s.velocity_error_rms is None
        else s.velocity_error_rms.tolist(),
        "error_norm_rms": s.error_norm_rms,
        "failures": list(s.failures),
    }


# ---------------------------------------------------------------------------------- spectra
def measured_magnitude(
    psi: np.ndarray, psi_tilde: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """H1 estimate of ``|Psi~/Psi|`` from a run: ``(omega rad/s, |H|, coherence)``.

    Welch's cross spectrum ``P_(Psi Psi~)`` over the auto spectrum ``P_(Psi Psi)``, segments of
    about 2 s (Hann window, half overlap).
    """
    from scipy import signal

    fs = 1.0 / dt
    nper = int(min(len(psi), round(2.0 * fs)))
    f, pxy = signal.csd(psi, psi_tilde, fs=fs, nperseg=nper)
    _, pxx = signal.welch(psi, fs=fs, nperseg=nper)
    _, coh = signal.coherence(psi, psi_tilde, fs=fs, nperseg=nper)
    keep = f > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.abs(pxy[keep] / pxx[keep])
    return 2.0 * np.pi * f[keep], h, coh[keep]


def sine_response(
    ob: observers.Observer, omega: float, amplitude: float = 1.0, periods: int = 4
) -> np.ndarray:
    """Measured complex ``Psi~/Psi`` per joint at ``omega`` (rad/s) of a fresh observer.

    The plant ``q'' = Psi = A sin(omega t)``, ``u = 0``, is sampled exactly at the observer's
    ``dt`` (``q = -A/omega^2 sin(omega t)``). After a transient of ``30 / min(w)`` (and at least
    one period), ``Psi^ - Psi`` over ``periods`` whole periods is projected on
    ``e^{j omega t_k}``.
    """
    n, dt = ob.n, ob.dt
    settle = max(30.0 / float(np.min(ob.omega)), 2 * math.pi / omega)
    period_steps = 2 * math.pi / omega / dt
    total = int(math.ceil(settle / dt + periods * period_steps))
    keep = int(round(periods * period_steps))
    zero = np.zeros(n)
    ob.reset(zero)
    acc = np.zeros(n, dtype=complex)
    for k in range(1, total + 1):
        t = k * dt
        psi = amplitude * math.sin(omega * t)
        est = ob.update(np.full(n, -amplitude / omega**2 * math.sin(omega * t)), zero)
        if k > total - keep:
            acc += (est.perturbation_hat - psi) * complex(math.sin(omega * t), math.cos(omega * t))
    # Psi~ = A |H| sin(wt + phi) = A (H_r sin wt + H_i cos wt) with H = H_r + j H_i; over whole
    # periods, sum Psi~_k (sin + j cos) = (keep / 2) A (H_r + j H_i).
    return acc * (2.0 / keep) / amplitude


# ---------------------------------------------------------------------------------- the suite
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
    import sys
    import time

    start = time.perf_counter()
    seeds = [int(s) for s in seeds]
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
    plan = [(c, True) for c in conditions]
    if sensitivity is not None:
        plan.append((sensitivity, False))
    out: list[dict[str, Any]] = []
    streams: dict[str, Stream] = {}
    estimates: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    cache: dict[tuple[Any, ...], dict[str, Any]] = {}
    for (label, env_id, opts), with_active in plan:
        env_opts = {**opts, **extra}
        if progress:
            print(f"observer suite: {label} ({env_id}) passive", file=sys.stderr)
        stream = record(label, env_id, env_opts, seeds[0])
        if window_start >= stream.trace.time[-1]:
            raise ValueError(
                f"the metrics window starts at {window_start:g} s, after the last control step "
                f"of {env_id} at {stream.trace.time[-1]:g} s; pass a smaller window start"
            )
        if stream.trace.failure:
            raise ValueError(f"the SMCSPO recording on {label} failed: {stream.trace.failure}")
        passive = passive_scores(
            stream, window_start, names, keep=True, noise_steps=noise_steps, cache=cache
        )
        estimates[label] = {
            n: e.pop("estimates") for n, e in passive["poles"].items() if e is not None
        }
        for rows in passive.values():
            for e in rows.values():
                if e is not None:
                    e.pop("estimates", None)
        act = None
        if with_active and active:
            if progress:
                print(f"observer suite: {label} ({env_id}) active", file=sys.stderr)
            ref = [stream.trace]
            if len(seeds) > 1:
                env = gym.make(env_id, **env_opts)
                try:
                    ref += [run_episode(env, SMCSPO.from_env(env), s) for s in seeds[1:]]
                finally:
                    env.close()
            act = active_scores(label, env_id, env_opts, seeds, window_start, names, ref)
        streams[label] = stream
        spo_eso = None
        if "spo" in estimates[label] and "eso" in estimates[label]:
            gap = np.abs(estimates[label]["spo"][0] - estimates[label]["eso"][0])
            spo_eso = np.max(gap, axis=0).tolist()
        out.append(
            {
                "label": label,
                "env_id": env_id,
                "options": env_opts,
                "joint_names": stream.joint_names,
                "dt": stream.dt,
                "lambda_d": stream.lambda_d.tolist(),
                "encoder_resolution": None
                if stream.resolution is None
                else stream.resolution.tolist(),
                "passive": passive,
                "spo_vs_eso_max_psi_gap": spo_eso,
                "active": act,
            }
        )
    return ObserverSuite(
        conditions=out,
        streams=streams,
        estimates=estimates,
        seeds=seeds,
        window_start=float(window_start),
        wall_seconds=time.perf_counter() - start,
    )


# ---------------------------------------------------------------------------------- output
def _fmt(value: float | None, scale: float = 1.0, digits: int = 3) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{scale * value:.{digits}g}"


def _joined(values: Sequence[float | None], scale: float = 1.0, digits: int = 3) -> str:
    return " / ".join(_fmt(v, scale, digits) for v in values)


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def markdown_observer_tables(suite: ObserverSuite) -> str:
    """The passive tables (one per condition, both tuning rules) and the active tables."""
    blocks = []
    for cond in suite.conditions:
        n = len(cond["joint_names"])
        count = (
            "one count"
            if cond["encoder_resolution"] is not None
            else f"{IDEAL_COUNT * 1e6:g} urad (ideal positions)"
        )
        head = (
            f"### Observers, passive: {cond['label']} ({cond['env_id']})\n\n"
            f"One SMCSPO run, seed {suite.seeds[0]}, replayed into each observer; window "
            f"{suite.window_start:g} s to the end; per joint j1 / ... / j{n}. Psi~ = Psi^ - Psi "
            f"(Psi over the period just ended). BW: -3 dB bandwidth of Psi^/Psi (rad/s); noise: "
            f"RMS Psi^ (rad/s^2) for white encoder noise of {count}; reversal / start-up peak: "
            f"max |Psi~| (rad/s^2) in the {REVERSAL_SECONDS:g} s after each reference velocity "
            "reversal / after the start.\n"
        )
        cols = [
            "observer",
            "tuning",
            "w (rad/s)",
            "BW (rad/s)",
            "noise",
            "RMS Psi~ / RMS Psi",
            "RMS qd~ (mrad/s)",
            "reversal peak",
            "start-up peak",
        ]
        lines = [head, _row(cols), _row(["---"] * 2 + ["---:"] * (len(cols) - 2))]
        names = list(cond["passive"]["poles"])
        gap = cond.get("spo_vs_eso_max_psi_gap")
        if gap is not None:
            lines[0] += (
                "Largest |Psi^_spo - Psi^_eso| over the whole run (start-up and reversals "
                f"included): {_joined(gap)} rad/s^2.\n"
            )
        for name in names:
            for tuning in TUNING_RULES:
                e = cond["passive"].get(tuning, {}).get(name)
                if e is None:
                    lines.append(_row([name, tuning, "not defined", *["-"] * (len(cols) - 3)]))
                    continue
                lines.append(
                    _row(
                        [
                            name,
                            tuning,
                            _joined(e["omega"]),
                            _joined(e["bandwidth_3db"]),
                            _joined(e["noise_gain"]),
                            _joined(e["psi_rel_rms"]),
                            _joined(e["qd_rms"], 1e3),
                            _joined(e["reversal_peak"]),
                            _joined(e["startup_peak"]),
                        ]
                    )
                )
        blocks.append("\n".join(lines))
    for cond in suite.conditions:
        if cond["active"] is None:
            continue
        n = len(cond["joint_names"])
        head = (
            f"### Observers, active: {cond['label']} ({cond['env_id']})\n\n"
            f"The law on the observer in closed loop, position-only, tuning 'poles'; seeds "
            f"{suite.seeds}; window {suite.window_start:g} s to the end; per joint j1 / ... / "
            f"j{n}. e = q - q_d (true q); du = torque change per step (control activity).\n"
        )
        cols = ["agent", "RMS e (mrad)", "max e (mrad)", "RMS du (N*m)", "RMS qd~ (mrad/s)"]
        lines = [head, _row([*cols, "failures"]), _row(["---"] + ["---:"] * len(cols))]
        for label, e in cond["active"].items():
            qd = e["velocity_error_rms"]
            lines.append(
                _row(
                    [
                        label,
                        _joined(e["rms_error"], 1e3),
                        _joined(e["max_error"], 1e3),
                        _joined(e["rms_torque_step"]),
                        "-" if qd is None else _joined(qd, 1e3),
                        ", ".join(e["failures"]) or "0",
                    ]
                )
            )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


CSV_FIELDS = (
    "condition",
    "env",
    "scoring",
    "agent",
    "observer",
    "tuning",
    "joint",
    "omega_rad_s",
    "bandwidth_3db_rad_s",
    "noise_gain_rad_s2",
    "psi_rel_rms",
    "qd_rms_rad_s",
    "reversal_peak_rad_s2",
    "startup_peak_rad_s2",
    "rms_error_rad",
    "max_error_rad",
    "rms_torque_step_Nm",
    "failures",
)


def _num(value: float | None) -> str:
    return "" if value is None or not math.isfinite(value) else f"{value:.6e}"


def csv_rows(suite: ObserverSuite) -> list[dict[str, Any]]:
    """observers.csv: one row per condition, scoring, observer (or agent), tuning and joint."""
    rows = []
    for cond in suite.conditions:
        base = {"condition": cond["label"], "env": cond["env_id"]}
        for tuning, entries in cond["passive"].items():
            for name, e in entries.items():
                if e is None:
                    continue
                for j, joint in enumerate(cond["joint_names"]):
                    rows.append(
                        {
                            **base,
                            "scoring": "passive",
                            "agent": "",
                            "observer": name,
                            "tuning": tuning,
                            "joint": joint,
                            "omega_rad_s": _num(e["omega"][j]),
                            "bandwidth_3db_rad_s": _num(e["bandwidth_3db"][j]),
                            "noise_gain_rad_s2": _num(e["noise_gain"][j]),
                            "psi_rel_rms": _num(e["psi_rel_rms"][j]),
                            "qd_rms_rad_s": _num(e["qd_rms"][j]),
                            "reversal_peak_rad_s2": _num(e["reversal_peak"][j]),
                            "startup_peak_rad_s2": _num(e["startup_peak"][j]),
                        }
                    )
        for label, e in (cond["active"] or {}).items():
            for j, joint in enumerate(cond["joint_names"]):
                rows.append(
                    {
                        **base,
                        "scoring": "active",
                        "agent": label,
                        "observer": e["observer"],
                        "tuning": "poles",
                        "joint": joint,
                        "rms_error_rad": _num(e["rms_error"][j]),
                        "max_error_rad": _num(e["max_error"][j]),
                        "rms_torque_step_Nm": _num(e["rms_torque_step"][j]),
                        "failures": len(e["failures"]),
                    }
                )
    return rows


def to_json(suite: ObserverSuite, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The observers.json document (SI units: rad, rad/s, rad/s^2, N*m)."""
    from smcspo_gym import __version__
    from smcspo_gym.evaluation.report import _clean

    doc = {
        "package": "smcspo-gym",
        "version": __version__,
        "suite": "observers",
        "alignment": "the estimate after update k (q_meas(t_k), u_(k-1)) is compared with Psi "
        "averaged over [t_(k-1), t_k] and with qd(t_k)",
        "units": {
            "omega": "rad/s",
            "bandwidth_3db": "rad/s",
            "noise_gain": "rad/s^2 per noise_count (rad) of white encoder noise",
            "psi_rel_rms": "1",
            "qd_rms": "rad/s",
            "reversal_peak": "rad/s^2",
            "startup_peak": "rad/s^2",
            "rms_error": "rad",
            "max_error": "rad",
            "rms_torque_step": "N*m",
        },
        "seeds": suite.seeds,
        "window_start": suite.window_start,
        "reversal_seconds": REVERSAL_SECONDS,
        "conditions": suite.conditions,
        **dict(extra or {}),
    }
    return _clean(doc)


def write_observer_results(
    suite: ObserverSuite, out_dir: str | Path, extra: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write observers.csv, then observers.json (last: its presence means a whole run)."""
    from smcspo_gym.io import json_text, write_csv, write_text

    out = Path(out_dir)
    doc = json_text(to_json(suite, extra), path=out / "observers.json")
    write_csv(out / "observers.csv", csv_rows(suite), CSV_FIELDS)
    write_text(out / "observers.json", doc)
    return [out / "observers.json", out / "observers.csv"]
