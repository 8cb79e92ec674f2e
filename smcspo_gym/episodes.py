"""The one episode loop and the one metrics definition, with the records they fill.

This module sits below :mod:`smcspo_gym.evaluation` (``smcspo-eval``), :mod:`smcspo_gym.rl`
(``smcspo-train``'s evaluation and learning curve) and the sweeps; all of them call it, and it
imports none of them.

- :func:`run_episode` runs one episode of any agent that follows Stable-Baselines3's
  ``predict`` protocol (the classical controllers and trained policies alike) and records every
  control step in a :class:`Trace`, also when one action spans several control steps (a wrapper
  that lists them in ``info["step_infos"]``, as
  :class:`~smcspo_gym.envs.wrappers.ResidualAction` does).
- :func:`summarise` turns the traces of one agent into a :class:`Summary`.

The metrics, stated once. For samples ``x_k`` (``k`` over the samples in the window, pooled over
episodes) of an ``n``-joint signal:

- per-joint RMS, :func:`rms`: ``sqrt(mean_k x_kj^2)`` for each joint ``j``;
- RMS of the norm, :func:`norm_rms`: ``sqrt(mean_k sum_j x_kj^2)``;
- the torque change per step: ``u_k - u_(k-1)``, ``0`` at the first step
  (:func:`torque_steps`).

The control activity is the RMS of the torque change per control step, per joint
(``Summary.rms_torque_step``, :func:`rms` of :func:`torque_steps`) and as a norm
(``Summary.torque_step_norm_rms``, :func:`norm_rms` of the same), N*m per step. The first step's
change is counted as ``0`` (there is no torque before ``u_0`` to change from; counting ``u_0``
itself would charge the torque that holds the arm up as "activity"), and it is a sample like any
other: with ``T`` steps in the window the mean is over ``T`` changes. Each episode's changes are
taken within that episode (never across two episodes), then windowed and pooled as the error is:
the change ``u_k - u_(k-1)`` belongs to step ``k``'s sample.

The tracking error is ``e = q - q_ref`` (true ``q``). Which instants are its samples is the one
choice the two evaluations make differently, and :func:`summarise` takes it as ``samples``:

- ``"before"`` (``smcspo-eval``): ``e`` at ``t_k = k dt``, ``k = 0 .. T-1``, the instant at which
  the agent chooses the torque ``u_k`` that acts over ``[t_k, t_k+1]``;
- ``"after"`` (``smcspo-train``): ``e`` at ``t_(k+1)``, ``k = 0 .. T-1``, the state each torque
  ``u_k`` led to (what the env's ``info`` reports after each step).

Either way there is one sample per control step, paired with its torque ``u_k``, and the window
(``t >= window_start``) is applied to the sample's instant.

The table of metrics, :data:`METRICS`, is the one place that names them: each :class:`Metric`
is a field of :class:`Summary`, with its unit, whether it is per joint or one number, and its
meaning. Every writer takes its keys and columns from it, through :meth:`Summary.norms`,
:meth:`Summary.per_joint`, :meth:`Summary.joints` and :meth:`Summary.columns`: one name is one
quantity everywhere (``rms_torque_step`` is per joint, its norm is ``torque_step_norm_rms``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np

__all__ = [
    "METRICS",
    "Metric",
    "Samples",
    "Summary",
    "Trace",
    "norm_rms",
    "predict_step",
    "rms",
    "run_episode",
    "summarise",
    "torque_steps",
    "metric",
    "window_mask",
]

#: Which instants are the tracking error's samples; see the module docstring.
Samples = Literal["before", "after"]

_STATE_KEYS = ("time", "q", "qd", "q_ref", "qd_ref")
_STEP_KEYS = ("torque", "perturbation")


# ---------------------------------------------------------------------------------- the metrics
@dataclass(frozen=True)
class Metric:
    """One metric of :class:`Summary`.

    Attributes:
        name: The :class:`Summary` field, and the key or column every writer gives it.
        unit: SI unit.
        per_joint: One value per joint (an array), or one number over the joints (a norm).
        doc: What it is, in a line.
    """

    name: str
    unit: str
    per_joint: bool
    doc: str

    @property
    def column(self) -> str:
        """Its CSV column, the name with the unit: ``rms_error_rad``, ``rms_torque_Nm``."""
        return f"{self.name}_{self.unit.replace('*', '')}"

    def describe(self) -> dict[str, Any]:
        """Its unit, whether it is per joint and its meaning: the JSON files' ``metrics`` entry."""
        return {"unit": self.unit, "per_joint": self.per_joint, "doc": self.doc}


#: Every metric, in the order the writers list them: per joint first, then the norms.
METRICS: tuple[Metric, ...] = (
    Metric("rms_error", "rad", True, "RMS of q - q_ref"),
    Metric("max_error", "rad", True, "maximum of |q - q_ref|"),
    Metric("mean_error", "rad", True, "mean of q - q_ref (the DC offset)"),
    Metric("rms_torque", "N*m", True, "RMS torque"),
    Metric("rms_torque_step", "N*m", True, "RMS torque change per control step"),
    Metric("error_norm_rms", "rad", False, "RMS of the tracking-error norm ||q - q_ref||"),
    Metric("torque_norm_rms", "N*m", False, "RMS of the torque norm ||u||"),
    Metric(
        "torque_step_norm_rms",
        "N*m",
        False,
        "RMS of the norm of the torque change per control step (norm over joints)",
    ),
)
_BY_NAME = {m.name: m for m in METRICS}


def metric(name: str) -> Metric:
    """The :class:`Metric` called ``name``.

    Raises:
        ValueError: For a name that is not in :data:`METRICS`.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        names = ", ".join(_BY_NAME)
        raise ValueError(f"unknown metric {name!r}; the metrics are: {names}") from None


# ---------------------------------------------------------------------------------- records
@dataclass
class Trace:
    """One episode, sampled at the control instants ``t_k = k dt`` (arrays of shape (T, n)).

    Attributes:
        time: ``t_k`` (the env's ``info["time"]``), s.
        q, qd: True joint angles (rad) and velocities (rad/s) at ``t_k``.
        q_ref, qd_ref: The reference at ``t_k``.
        torque: Torque applied over ``[t_k, t_k+1]``, N*m.
        perturbation: True ``Psi`` of eq. (2) averaged over ``[t_k, t_k+1]``, rad/s^2.
        qd_hat: The agent's velocity estimate at ``t_k`` (right after ``predict``), or ``None``.
        s_hat: The agent's estimated sliding function, eq. (31), or ``None``.
        lambda_d: The agent's pole location per joint, rad/s, or ``None``.
        seed: The reset seed.
        failure: ``info["failure"]`` if the episode terminated early, else ``None``.
        time_end: ``t_T``, the instant after the last step, s (``None`` if not recorded).
        q_end, q_ref_end: The true joint angles and the reference at ``t_T`` (the state the last
            torque led to; for an episode that failed, the failing state), or ``None``.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    torque: np.ndarray
    perturbation: np.ndarray
    qd_hat: np.ndarray | None
    s_hat: np.ndarray | None
    lambda_d: np.ndarray | None
    seed: int
    failure: str | None = None
    time_end: float | None = None
    q_end: np.ndarray | None = None
    q_ref_end: np.ndarray | None = None

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``q - q_ref`` at ``t_k``, rad."""
        return self.q - self.q_ref

    @property
    def dt(self) -> float:
        """Control period, s."""
        return float(self.time[1] - self.time[0]) if len(self.time) > 1 else math.nan

    @property
    def steps(self) -> int:
        """Control steps the episode ran."""
        return len(self.torque)

    def error_samples(self, samples: Samples = "before") -> tuple[np.ndarray, np.ndarray]:
        """``(instants, tracking error)``, one sample per control step (see the module docstring).

        Raises:
            ValueError: For ``samples="after"`` on a trace without its end state, or another
                ``samples``.
        """
        if samples == "before":
            return self.time, self.error
        if samples != "after":
            raise ValueError(f"samples must be 'before' or 'after', got {samples!r}")
        if self.q_end is None or self.q_ref_end is None or self.time_end is None:
            raise ValueError("this trace has no end state: 'after' samples need it")
        if not self.steps:
            return self.time[:0], self.error[:0]
        q = np.vstack([self.q[1:], self.q_end[None, :]])
        q_ref = np.vstack([self.q_ref[1:], self.q_ref_end[None, :]])
        return np.append(self.time[1:], self.time_end), q - q_ref


@dataclass(frozen=True)
class Summary:
    """Metrics of one agent on one condition over the window, pooled over seeds (SI units).

    Attributes:
        rms_error: RMS of ``q - q_ref`` per joint, rad.
        max_error: Maximum of ``|q - q_ref|`` per joint, rad.
        mean_error: Mean of ``q - q_ref`` per joint (the DC offset), rad.
        rms_torque: RMS torque per joint, N*m.
        rms_torque_step: RMS of the torque change between control steps per joint, N*m: the
            control activity that velocity noise causes (Section 9).
        error_norm_rms: RMS of the tracking-error norm ``||q - q_ref||``, rad.
        velocity_error_rms: RMS of ``x2~ = qd_hat - qd`` per joint (rad/s), for observer agents.
        samples: Samples in the window, over all seeds.
        failures: ``info["failure"]`` of each episode that ended early.
        torque_norm_rms: RMS of the torque norm ``||u||``, N*m.
        torque_step_norm_rms: RMS of the norm of the torque change per control step,
            ``sqrt(mean_k sum_j (u_kj - u_(k-1)j)^2)``, N*m: the control activity as one number.
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    mean_error: np.ndarray
    rms_torque: np.ndarray
    rms_torque_step: np.ndarray
    error_norm_rms: float
    velocity_error_rms: np.ndarray | None
    samples: int
    failures: tuple[str, ...]
    torque_norm_rms: float = math.nan
    torque_step_norm_rms: float = math.nan

    def norms(self, names: Sequence[str] | None = None) -> dict[str, float]:
        """The one-number metrics of :data:`METRICS` (or those of ``names``), by name."""
        chosen = [metric(n) for n in names] if names is not None else METRICS
        return {m.name: float(getattr(self, m.name)) for m in chosen if not m.per_joint}

    def per_joint(self, names: Sequence[str] | None = None) -> dict[str, list[float]]:
        """The per-joint metrics of :data:`METRICS` (or those of ``names``), as lists, by name."""
        chosen = [metric(n) for n in names] if names is not None else METRICS
        return {m.name: [float(v) for v in getattr(self, m.name)] for m in chosen if m.per_joint}

    def joints(self, joint_names: Sequence[str]) -> dict[str, dict[str, float]]:
        """Per joint (by its name), every per-joint metric: ``{joint: {metric: value}}``."""
        values = self.per_joint()
        return {
            joint: {name: column[j] for name, column in values.items()}
            for j, joint in enumerate(joint_names)
        }

    def columns(self, names: Sequence[str]) -> dict[str, float]:
        """Flat columns of the metrics ``names``; a per-joint one as ``NAME_j1``, ``NAME_j2``..."""
        out: dict[str, float] = {}
        for name in names:
            value = getattr(self, metric(name).name)
            if metric(name).per_joint:
                out.update({f"{name}_j{j + 1}": float(x) for j, x in enumerate(value)})
            else:
                out[name] = float(value)
        return out


# ---------------------------------------------------------------------------------- metrics
def rms(x: np.ndarray) -> np.ndarray:
    """Per-joint RMS over the samples (axis 0): ``sqrt(mean_k x_kj^2)``; ``nan`` for no samples."""
    return np.sqrt(np.mean(np.square(x), axis=0)) if len(x) else np.full(x.shape[1:], np.nan)


def norm_rms(x: np.ndarray) -> float:
    """RMS of the norm over joints: ``sqrt(mean_k sum_j x_kj^2)``; ``nan`` for no samples."""
    return float(np.sqrt(np.mean(np.sum(x * x, axis=1)))) if len(x) else math.nan


def torque_steps(torque: np.ndarray) -> np.ndarray:
    """The torque change per control step, ``u_k - u_(k-1)``, with ``0`` at the first step."""
    return np.vstack([np.zeros((1, torque.shape[1])), np.diff(torque, axis=0)])


def window_mask(trace: Trace, start: float) -> np.ndarray:
    """Samples with ``t_k >= start`` (s)."""
    return trace.time >= start - 1e-9


def _in_window(times: np.ndarray, start: float) -> np.ndarray:
    return times >= start - 1e-9


def summarise(traces: Sequence[Trace], window_start: float, samples: Samples = "before") -> Summary:
    """Pool the windowed samples of several episodes into a :class:`Summary`.

    Args:
        traces: Episodes of one agent (at least one).
        window_start: Start of the window, s: samples at instants ``>= window_start`` count.
        samples: The error's sampling instants, ``"before"`` or ``"after"`` each torque (see the
            module docstring). The torque, its change and the velocity error follow the same
            instants (each is the sample of its control step).
    """
    n = traces[0].q.shape[1]
    masks = []
    for tr in traces:
        times, _ = tr.error_samples(samples)
        masks.append(_in_window(times, window_start))

    def pool(get: Callable[[Trace], np.ndarray | None]) -> np.ndarray:
        parts = []
        for tr, mask in zip(traces, masks, strict=True):
            value = get(tr)
            if value is not None:
                parts.append(value[mask])
        return np.concatenate(parts) if parts else np.zeros((0, n))

    err = pool(lambda tr: tr.error_samples(samples)[1])
    torque = pool(lambda tr: tr.torque)
    steps = pool(lambda tr: torque_steps(tr.torque))
    has_estimate = all(tr.qd_hat is not None for tr in traces)
    x2 = pool(lambda tr: tr.qd_hat - tr.qd) if has_estimate else None  # type: ignore[operator]
    return Summary(
        rms_error=rms(err),
        max_error=np.max(np.abs(err), axis=0) if len(err) else np.full(n, np.nan),
        mean_error=np.mean(err, axis=0) if len(err) else np.full(n, np.nan),
        rms_torque=rms(torque),
        rms_torque_step=rms(steps),
        error_norm_rms=norm_rms(err),
        velocity_error_rms=None if x2 is None else rms(x2),
        samples=len(err),
        failures=tuple(tr.failure for tr in traces if tr.failure),
        torque_norm_rms=norm_rms(torque),
        torque_step_norm_rms=norm_rms(steps),
    )


# ---------------------------------------------------------------------------------- the loop
def predict_step(predictor: Any, obs: Any, state: Any, start: bool) -> tuple[Any, Any]:
    """One call of ``predict``, exactly as :func:`run_episode` makes it at every step.

    ``predictor.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)``
    (SB3's protocol; ``start`` true at an episode's first step). ``smcspo-bench`` times
    ``predict`` through this function too, so it times the call the evaluation makes.
    """
    return predictor.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)


def run_episode(env: gym.Env, predictor: Any, seed: int) -> Trace:
    """Run one episode of ``predictor`` (SB3's ``predict`` protocol) on ``env`` from ``seed``.

    The env is reset with ``seed``, then the predictor (if it has a ``reset``); every call of
    ``predict`` is deterministic and passes ``episode_start`` (true at the first step) and the
    recurrent ``state`` back. Every control step is recorded, also when one action spans several
    (``info["step_infos"]``). An episode that terminates records ``info["failure"]``.
    """
    obs, info = env.reset(seed=seed)
    if callable(getattr(predictor, "reset", None)):
        predictor.reset()
    states: dict[str, list[Any]] = {k: [info[k]] for k in _STATE_KEYS}  # at t_0, t_1, ...
    steps: dict[str, list[Any]] = {k: [] for k in _STEP_KEYS}  # over [t_k, t_k+1]
    qd_hat: list[np.ndarray] = []
    s_hat: list[np.ndarray] = []
    state, start, failure = None, True, None
    while True:
        action, state = predict_step(predictor, obs, state, start)
        start = False
        estimate = getattr(predictor, "estimate", None)
        if estimate is not None:
            qd_hat.append(np.array(estimate.qd_hat, dtype=float))
            s_hat.append(np.array(estimate.s_hat, dtype=float))
        obs, _, terminated, truncated, info = env.step(action)
        for step in info.get("step_infos", (info,)):
            for k in _STATE_KEYS:
                states[k].append(step[k])
            for k in _STEP_KEYS:
                steps[k].append(step[k])
        if terminated or truncated:
            failure = info.get("failure") if terminated else None
            break
    count = len(steps["torque"])
    arrays = {k: np.array(v[:count], dtype=float) for k, v in {**states, **steps}.items()}
    n = arrays["q"].shape[1]
    lam = getattr(predictor, "lambda_d", None)
    every_step = len(qd_hat) == count  # estimates line up with the control steps
    return Trace(
        **arrays,
        qd_hat=np.array(qd_hat) if every_step and qd_hat else None,
        s_hat=np.array(s_hat) if every_step and s_hat else None,
        lambda_d=None if lam is None else np.broadcast_to(np.asarray(lam, float), (n,)).copy(),
        seed=int(seed),
        failure=failure,
        time_end=float(states["time"][count]),
        q_end=np.array(states["q"][count], dtype=float),
        q_ref_end=np.array(states["q_ref"][count], dtype=float),
    )
