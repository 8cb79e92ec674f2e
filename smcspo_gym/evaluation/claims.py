"""The paper's claims: the transfer functions of eqs. (45), (46), (48), (50); paper vs measured.

- Transfer functions (Sections 6-8): the SPO's velocity error, eq. (45), the SO's, eq. (46),
  SMCSPO's sliding function, eq. (48), and full-state SMC's, eq. (50); their magnitudes and
  crossovers, and :func:`filter_response`, which drives them with a recorded ``Psi`` through
  ``scipy.signal.lsim`` to predict ``x2~`` and ``s`` (:func:`transfer_function_check`).
- Claims: :func:`claim_runs` lists the runs the claims need beyond the tables, and
  :func:`paper_claims` turns an :class:`~smcspo_gym.evaluation.records.Evaluation` into the
  "paper vs measured" :class:`~smcspo_gym.evaluation.records.Claim` list (Sections 6-9);
  :func:`analytic_claims` holds those of Figs. 3 and 4, from the transfer functions alone.
- Eq. (47) measured: :func:`eq47_sweep` runs SMCSPO over ``lambda_d tau_hw`` with an added
  hardware delay, and :func:`eq47_curve` finds where the error is lowest and where chattering
  or instability starts, against eq. (47)'s 1/15.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smcspo_gym.evaluation.records import (
    AgentSpec,
    Claim,
    Condition,
    Evaluation,
    Run,
    Summary,
    Table,
    Trace,
    rms,
    window_mask,
)


# ------------------------------------------------------------------------- transfer functions
def poly_pole(lambda_d: float, order: int) -> np.ndarray:
    """Coefficients of ``(p + lambda_d)^order``, highest power first."""
    return np.poly(np.full(order, -float(lambda_d)))


def tf_spo_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (45): ``x2~(p) / Psi(p) = -p (p + 3 lambda_d) / (p + lambda_d)^3`` (SPO)."""
    return -np.array([1.0, 3.0 * lambda_d, 0.0]), poly_pole(lambda_d, 3)


def tf_so_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (46), SO: ``x2~/Psi = -(p + 3 lambda_d) / (p^2 + 3 lambda_d p + 3 lambda_d^2)``.

    Its DC gain, ``1 / lambda_d``, normalises Fig. 3.
    """
    lam = float(lambda_d)
    return -np.array([1.0, 3.0 * lam]), np.array([1.0, 3.0 * lam, 3.0 * lam * lam])


def tf_smcspo_sliding(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (48): ``s(p) / Psi(p) = p (p^2 + 5 lambda_d p + 10 lambda_d^2) / (p + lambda_d)^4``."""
    lam = float(lambda_d)
    return np.array([1.0, 5.0 * lam, 10.0 * lam * lam, 0.0]), poly_pole(lam, 4)


def tf_smc_sliding(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (50): ``s(p) / Psi(p) = 1 / (p + lambda_d)`` (SMC with full state feedback)."""
    return np.array([1.0]), poly_pole(lambda_d, 1)


def magnitude(tf: tuple[np.ndarray, np.ndarray], omega: np.ndarray | float) -> np.ndarray:
    """``|G(j omega)|`` of a transfer function ``(num, den)``."""
    jw = 1j * np.asarray(omega, dtype=float)
    return np.abs(np.polyval(tf[0], jw) / np.polyval(tf[1], jw))


def filter_response(tf: tuple[np.ndarray, np.ndarray], u: np.ndarray, dt: float) -> np.ndarray:
    """The output of ``tf`` driven by samples ``u`` held over each period (zero-order hold).

    This is how Section 8 predicts ``x2~`` and ``s``: the recorded ``Psi`` fed through eqs. (45)
    and (48). ``u[k]`` is the perturbation averaged over ``[t_k, t_k+1]``, so the output at
    ``t_k`` is ``scipy.signal.lsim(..., interp=False)`` evaluated at the sample times.
    """
    from scipy import signal

    u = np.asarray(u, dtype=float)
    if u.size < 2:
        return np.zeros_like(u)
    t = np.arange(u.size) * dt
    _, y, _ = signal.lsim(signal.lti(*tf), u, t, interp=False)
    return np.asarray(y, dtype=float).reshape(u.shape)


def crossover(
    tf_a: Callable[[float], tuple[np.ndarray, np.ndarray]],
    tf_b: Callable[[float], tuple[np.ndarray, np.ndarray]],
    low: float,
    high: float,
) -> float:
    """The normalised frequency ``omega / lambda_d`` in ``[low, high]`` where ``|a| = |b|``."""
    from scipy.optimize import brentq

    a, b = tf_a(1.0), tf_b(1.0)
    return float(brentq(lambda x: math.log(magnitude(a, x) / magnitude(b, x)), low, high))


# ---------------------------------------------------------------------------------- claims
#: The Coulomb friction levels of the order-of-magnitude claim (``coulomb_friction`` values).
COULOMB_LEVELS: dict[str, tuple[Any, str]] = {
    "no_coulomb": (False, "no Coulomb friction (Assumption 1 holds)"),
    "coulomb_3Nm": (3.0, "Coulomb 3 N*m, the paper's assumed bound"),
    "coulomb_corke": (True, "Coulomb at the Corke levels"),
}
_PUMA = "PUMA560-v0"
_SCARA = "SCARA-v0"
_COMPARED = ("smcspo", "smc", "ctm")


def _main_tables(tables: Sequence[Table], env_id: str) -> list[Table]:
    return [t for t in tables if t.condition.env_id == env_id]


def claim_runs(tables: Sequence[Table]) -> list[Run]:
    """The runs :func:`paper_claims` needs beyond the tables, given the tables' conditions.

    - PUMA: SMCSPO, SMC and CTM at each level of :data:`COULOMB_LEVELS`, for the first table's
      nominal model (Section 9, the order-of-magnitude claim measured three ways; pass
      ``--nominal paper+motor`` to measure it on that model: one model keeps the default run
      under a minute);
    - each env's first table: SMCSPO and SMCSPO on the SO (eqs. (45)/(46)), SMC and CTM.
    """
    runs: list[Run] = []
    for table in _main_tables(tables, _PUMA)[:1]:
        for level, _ in COULOMB_LEVELS.values():
            cond = table.condition.with_options(coulomb_friction=level)
            runs += [Run(cond, AgentSpec(a), table.nominal) for a in _COMPARED]
    for env_id in (_PUMA, _SCARA):
        for table in _main_tables(tables, env_id)[:1]:
            runs += [
                Run(table.condition, AgentSpec(a), table.nominal)
                for a in ("smcspo", "smcspo-so", "smc", "ctm")
            ]
    return runs


ORDER_OF_MAGNITUDE = (
    "SMCSPO's overall tracking accuracy is at least one order of magnitude better than SMC's "
    "and CTM's"
)


def _order_of_magnitude(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        for name, (level, label) in COULOMB_LEVELS.items():
            cond = table.condition.with_options(coulomb_friction=level)
            s = {a: ev.summary(Run(cond, AgentSpec(a), table.nominal)) for a in _COMPARED}
            ratios = {a: s[a].error_norm_rms / s["smcspo"].error_norm_rms for a in ("smc", "ctm")}
            worst = min(ratios.values())
            out.append(
                Claim(
                    id=f"order_of_magnitude/{name}/{table.nominal}",
                    section="Sec. 9, Figs. 11-13",
                    statement=ORDER_OF_MAGNITUDE,
                    condition=f"PUMA, {label}, nominal '{table.nominal}'",
                    paper=">= 10x",
                    measured=f"{ratios['smc']:.1f}x vs SMC, {ratios['ctm']:.1f}x vs CTM",
                    reproduced=bool(worst >= 10.0),
                    values={
                        "ratio_vs_smc": ratios["smc"],
                        "ratio_vs_ctm": ratios["ctm"],
                        "error_norm_rms": {a: s[a].error_norm_rms for a in _COMPARED},
                        "coulomb_friction": level,
                        "nominal": table.nominal,
                    },
                )
            )
    return out


def _smc_vs_ctm(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        diffs = {}
        for name, (level, _) in COULOMB_LEVELS.items():
            cond = table.condition.with_options(coulomb_friction=level)
            smc = ev.summary(Run(cond, AgentSpec("smc"), table.nominal)).error_norm_rms
            ctm = ev.summary(Run(cond, AgentSpec("ctm"), table.nominal)).error_norm_rms
            diffs[name] = abs(smc - ctm) / ctm
        worst = max(diffs.values())
        out.append(
            Claim(
                id="smc_equals_ctm",
                section="Sec. 9, Figs. 11-12",
                statement="The results of CTM and SMC are almost identical",
                condition=f"PUMA, all three Coulomb levels, nominal '{table.nominal}'",
                paper="almost identical",
                measured=f"RMS error norms differ by at most {100 * worst:.1f} %",
                reproduced=bool(worst <= 0.20),
                values={"relative_difference": diffs},
            )
        )
    return out


#: ``|mean error| / RMS error`` from which an error counts as carrying a DC offset: the mean then
#: holds at least 9 % of the error power.
DC_OFFSET_FRACTION = 0.3


def _dc_offset(ev: Evaluation) -> list[Claim]:
    """The mean error as a fraction of the RMS error, per joint: 1 for a pure offset, 0 for none."""
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        s = {a: ev.summary(Run(table.condition, AgentSpec(a), table.nominal)) for a in _COMPARED}
        frac = {a: np.abs(s[a].mean_error) / s[a].rms_error for a in _COMPARED}

        def describe(names: Sequence[str], s: dict[str, Summary] = s, frac: Any = frac) -> str:
            return "; ".join(
                f"{a.upper()} mean "
                + "/".join(f"{1e3 * v:.2f}" for v in s[a].mean_error)
                + " mrad, |mean|/RMS "
                + "/".join(f"{v:.2f}" for v in frac[a])
                for a in names
            )

        condition = f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'"
        values = {
            "mean_error": {a: s[a].mean_error.tolist() for a in _COMPARED},
            "mean_over_rms": {a: frac[a].tolist() for a in _COMPARED},
            "threshold": DC_OFFSET_FRACTION,
        }
        section = "Sec. 9, Figs. 11-13"
        out.append(
            Claim(
                id="dc_offset/smc_ctm",
                section=section,
                statement="CTM and SMC errors carry a DC offset in every joint (gravity)",
                condition=condition,
                paper="offset in all the CTM and SMC plots",
                measured=describe(("smc", "ctm"))
                + f" (offset if |mean|/RMS >= {DC_OFFSET_FRACTION})",
                reproduced=all(bool(np.all(frac[a] >= DC_OFFSET_FRACTION)) for a in ("smc", "ctm")),
                values=values,
            )
        )
        out.append(
            Claim(
                id="dc_offset/smcspo",
                section=section + "; eq. (48) has a zero at p = 0",
                statement="SMCSPO's errors carry no DC offset",
                condition=condition,
                paper="no offset",
                measured=describe(("smcspo",)) + f" (none if |mean|/RMS < {DC_OFFSET_FRACTION})",
                reproduced=bool(np.all(frac["smcspo"] < DC_OFFSET_FRACTION)),
                values=values,
            )
        )
    return out


def _condition_label(condition: Condition) -> str:
    level = condition.kwargs.get("coulomb_friction")
    for value, label in COULOMB_LEVELS.values():
        if level == value and type(level) is type(value):
            return label
    return f"coulomb_friction={level}"


def _env_label(condition: Condition) -> str:
    if condition.env_id == _SCARA:
        return "SCARA, Section 8"
    return f"PUMA, {_condition_label(condition)}"


def analytic_claims() -> list[Claim]:
    """The claims of Figs. 3 and 4, from eqs. (45), (46), (48) and (50) alone."""
    x_cross = crossover(tf_spo_velocity_error, tf_so_velocity_error, 0.05, 2.0)
    omega = np.logspace(-3, 0, 400) * 0.999 * x_cross
    worst_below = float(
        np.max(
            magnitude(tf_spo_velocity_error(1.0), omega)
            / magnitude(tf_so_velocity_error(1.0), omega)
        )
    )
    s_cross = crossover(tf_smcspo_sliding, tf_smc_sliding, 0.01, 0.5)
    omega = np.logspace(-1, 2, 600)
    gap = 20 * np.log10(
        magnitude(tf_smcspo_sliding(1.0), omega) / magnitude(tf_smc_sliding(1.0), omega)
    )
    gap_max, gap_at = float(np.max(gap)), float(omega[np.argmax(gap)])
    return [
        Claim(
            id="spo_vs_so/analytic",
            section="Sec. 6, Fig. 3, eqs. (45)-(46)",
            statement="SPO attenuates the perturbation more than SO up to about 0.4 lambda_d",
            condition="analytic",
            paper="omega/lambda_d ~ 0.4",
            measured=f"|45| = |46| at omega/lambda_d = {x_cross:.3f}; |45|/|46| < 1 below it",
            reproduced=bool(abs(x_cross - 0.4) <= 0.05 and worst_below < 1.0),
            values={"crossover_omega_over_lambda": x_cross},
        ),
        Claim(
            id="smcspo_vs_smc/analytic",
            section="Sec. 7, Fig. 4, eqs. (48), (50)",
            statement="SMCSPO attenuates s more than full-state SMC up to 0.1 lambda_d; above, "
            "SMC is better by at most about 10 dB",
            condition="analytic",
            paper="crossover 0.1 lambda_d, gap ~10 dB",
            measured=f"crossover at omega/lambda_d = {s_cross:.3f}, largest gap {gap_max:.1f} dB "
            f"at {gap_at:.2f}",
            reproduced=bool(abs(s_cross - 0.1) <= 0.02 and abs(gap_max - 10.0) <= 2.5),
            values={
                "crossover_omega_over_lambda": s_cross,
                "max_gap_db": gap_max,
                "max_gap_at_omega_over_lambda": gap_at,
            },
        ),
    ]


def _observer_claims(ev: Evaluation) -> list[Claim]:
    out = []
    for env_id in (_SCARA, _PUMA):
        for table in _main_tables(ev.tables, env_id)[:1]:
            spo = Run(table.condition, AgentSpec("smcspo"), table.nominal)
            so = Run(table.condition, AgentSpec("smcspo-so"), table.nominal)
            measured = ev.summary(spo).velocity_error_rms / ev.summary(so).velocity_error_rms
            predicted = _predicted_so_ratio(ev.traces(spo), ev.traces(so), ev.window_start)
            out.append(
                Claim(
                    id=f"spo_vs_so/{env_id}",
                    section="Sec. 6, eqs. (45)-(46)",
                    statement="SPO estimates velocity better than SO for Psi below 0.4 lambda_d",
                    condition=_env_label(table.condition),
                    paper="RMS x2~ ratio SPO/SO < 1",
                    measured="RMS x2~ SPO/SO per joint "
                    + "/".join(f"{v:.3f}" for v in measured)
                    + " (eqs. 45/46 on the recorded Psi: "
                    + "/".join(f"{v:.3f}" for v in predicted)
                    + ")",
                    reproduced=bool(np.all(measured < 1.0)),
                    values={
                        "measured_ratio": measured.tolist(),
                        "predicted_ratio": predicted.tolist(),
                    },
                )
            )
    return out


def _predicted_so_ratio(spo: Sequence[Trace], so: Sequence[Trace], start: float) -> np.ndarray:
    def predicted_rms(traces: Sequence[Trace], tf: Callable[[float], Any]) -> np.ndarray:
        parts = []
        for tr in traces:
            y = np.column_stack(
                [
                    filter_response(tf(lam), tr.perturbation[:, j], tr.dt)
                    for j, lam in enumerate(tr.lambda_d)  # type: ignore[arg-type]
                ]
            )
            parts.append(y[window_mask(tr, start)])
        return rms(np.concatenate(parts))

    return predicted_rms(spo, tf_spo_velocity_error) / predicted_rms(so, tf_so_velocity_error)


def prediction_mismatch(trace: Trace, start: float) -> dict[str, np.ndarray]:
    """Section 8: relative RMS mismatch of actual vs predicted ``x2~`` (45) and ``s`` (48).

    The true sliding function is ``s = (qd - qd_ref) + c (q - q_ref)`` with ``c = lambda_d``,
    eq. (43). Returns per-joint ``RMS(actual - predicted) / RMS(actual)`` over ``t >= start``.
    """
    actual, predicted = transfer_function_check(trace)
    mask = window_mask(trace, start)
    return {k: rms(actual[k][mask] - predicted[k][mask]) / rms(actual[k][mask]) for k in actual}


def transfer_function_check(trace: Trace) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Actual and predicted ``x2~`` (eq. (45)) and ``s`` (eq. (48)) of an SMCSPO episode."""
    if trace.qd_hat is None or trace.lambda_d is None:
        raise ValueError("the trace has no observer estimate: it is not an SMCSPO episode")
    lam = trace.lambda_d
    actual = {
        "x2": trace.qd_hat - trace.qd,
        "s": (trace.qd - trace.qd_ref) + lam * (trace.q - trace.q_ref),
    }
    predicted = {
        name: np.column_stack(
            [
                filter_response(tf(lam[j]), trace.perturbation[:, j], trace.dt)
                for j in range(len(lam))
            ]
        )
        for name, tf in (("x2", tf_spo_velocity_error), ("s", tf_smcspo_sliding))
    }
    return actual, predicted


def _section8_claims(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _SCARA)[:1]:
        trace = ev.traces(Run(table.condition, AgentSpec("smcspo"), table.nominal))[0]
        mismatch = prediction_mismatch(trace, ev.window_start)
        for key, eq, fig in (("x2", "45", "7"), ("s", "48", "8")):
            m = mismatch[key]
            out.append(
                Claim(
                    id=f"eq{eq}_prediction",
                    section=f"Sec. 8, Fig. {fig}, eq. ({eq})",
                    statement=f"Eq. ({eq}) fed with the actual Psi predicts the actual "
                    + ("velocity estimation error" if key == "x2" else "sliding function"),
                    condition="SCARA, Section 8",
                    paper="curves coincide after the filter transient",
                    measured="relative RMS mismatch per joint "
                    + "/".join(f"{100 * v:.2f} %" for v in m),
                    reproduced=bool(np.all(m < 0.05)),
                    values={"relative_rms_mismatch": m.tolist()},
                )
            )
    return out


def _control_activity(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        s = {a: ev.summary(Run(table.condition, AgentSpec(a), table.nominal)) for a in _COMPARED}
        step = {a: s[a].rms_torque_step for a in _COMPARED}
        less = all(np.all(step["smcspo"] < step[a]) for a in ("smc", "ctm"))
        out.append(
            Claim(
                id="control_activity",
                section="Sec. 9, Figs. 11(b)-13(b)",
                statement="SMCSPO achieves better performance with less control activity (no "
                "tachometer ripple in its feedback)",
                condition=f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'",
                paper="less control activity",
                measured="RMS torque change per step (N*m) per joint: "
                + "; ".join(
                    f"{a.upper()} " + "/".join(f"{v:.3g}" for v in step[a]) for a in _COMPARED
                ),
                reproduced=bool(less),
                values={
                    "rms_torque_step": {a: step[a].tolist() for a in _COMPARED},
                    "rms_torque": {a: s[a].rms_torque.tolist() for a in _COMPARED},
                },
            )
        )
    return out


def velocity_reversals(trace: Trace) -> list[np.ndarray]:
    """Per joint, the times (s) where the reference velocity changes sign."""
    out = []
    for j in range(trace.qd_ref.shape[1]):
        v = trace.qd_ref[:, j]
        idx = np.flatnonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0) + 1
        out.append(trace.time[idx])
    return out


def _reversal_peaks(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        trace = ev.traces(Run(table.condition, AgentSpec("smcspo"), table.nominal))[0]
        mask = window_mask(trace, ev.window_start)
        lag = []
        for j, times in enumerate(velocity_reversals(trace)):
            t_peak = trace.time[mask][np.argmax(np.abs(trace.error[mask, j]))]
            before = times[times <= t_peak + 1e-9]
            lag.append(float(t_peak - before[-1]) if len(before) else math.nan)
        out.append(
            Claim(
                id="peaks_at_reversals",
                section="Sec. 9, Fig. 13",
                statement="SMCSPO's peak errors occur where the velocity changes sign",
                condition=f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'",
                paper="peaks at the reversals",
                measured="peak |error| after the last reversal by (s) "
                + "/".join(f"{v:.2f}" for v in lag)
                + " (within 0.5 s counts)",
                reproduced=None if any(map(math.isnan, lag)) else all(v <= 0.5 for v in lag),
                values={"peak_after_reversal_s": lag},
            )
        )
    return out


# ------------------------------------------------------------------------------ eq. (47)
#: Eq. (47): ``lambda_d tau_hw = 1/15``, since the break point ``3 lambda_d`` "cannot exceed
#: ``1/(5 tau_hw)``".
EQ47_PRODUCT = 1.0 / 15.0
#: The swept ``lambda_d tau_hw``: octaves from 1/30 to 16/15, eq. (47)'s 1/15 among them (few
#: and short, to keep the default run short; :func:`eq47_sweep` takes a finer list).
EQ47_PRODUCTS = tuple(2.0**k / 15.0 for k in range(-1, 5))
#: The hardware delays added to each env, as env options: the paper's PUMA actuator (about
#: 1 ms), and a position reading one control period old.
EQ47_DELAYS: dict[str, tuple[dict[str, Any], str]] = {
    "lag": ({"actuator_time_constant": 1e-3}, "actuator lag 1 ms"),
    "delay": ({"measurement_delay": 1}, "measurement delay 1 sample"),
}
#: Episode length of the sweep, s (capped by the evaluation's), and start of its metrics window
#: (capped by the evaluation's window start and by half the episode).
EQ47_SECONDS = 1.5
EQ47_WINDOW_START = 0.5
#: RMS torque change per step, over the sweep's smallest, from which a point counts as chattering.
EQ47_CHATTER_FACTOR = 3.0
#: RMS tracking-error norm from which the arm counts as having lost the reference, rad.
EQ47_LOST_RAD = 0.1
#: The factor within which the measured limit must lie of eq. (47)'s 1/15 for the claim to hold.
EQ47_TOLERANCE = 2.0


@dataclass(frozen=True)
class Eq47Point:
    """One SMCSPO episode of the eq. (47) sweep.

    Attributes:
        env_id: The env.
        delay: A key of :data:`EQ47_DELAYS`.
        tau_hw: The hardware delay, s: the sampling period (eq. (47)'s ``tau_hw``, read so)
            plus the actuator time constant plus the measurement delay.
        lambda_d: The pole location, rad/s (the other gains from ``agents.design``).
        product: ``lambda_d * tau_hw``.
        error_norm_rms: RMS tracking-error norm over the window, rad (NaN unless ``ok``).
        torque_step: RMS torque change per control step, largest joint, N*m (NaN unless ``ok``).
        status: ``ok``; ``failed`` (the episode ended early: the arm left its limits or its
            speed limit); or ``diverged`` (the controller's torque became non-finite).
        message: Why it failed or diverged, else ``""``.
    """

    env_id: str
    delay: str
    tau_hw: float
    lambda_d: float
    product: float
    error_norm_rms: float
    torque_step: float
    status: str
    message: str = ""


def _eq47_episode(env: Any, agent: Any, seed: int, window: float) -> tuple[float, float, str, str]:
    import warnings

    from smcspo_gym.episodes import run_episode, summarise

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            trace = run_episode(env, agent, seed)
        except ValueError as exc:  # a non-finite torque: the observer or the law diverged
            return math.nan, math.nan, "diverged", str(exc)
        if trace.failure:
            return math.nan, math.nan, "failed", trace.failure
        s = summarise([trace], window)
    return float(s.error_norm_rms), float(np.max(s.rms_torque_step)), "ok", ""


def eq47_sweep(
    tables: Sequence[Table],
    seed: int,
    window_start: float,
    products: Sequence[float] = EQ47_PRODUCTS,
    seconds: float = EQ47_SECONDS,
    pool: Any = None,
) -> list[Eq47Point]:
    """Eq. (47) measured: SMCSPO over ``products`` with each delay of :data:`EQ47_DELAYS`.

    On the first table's condition and nominal model of SCARA-v0 and PUMA560-v0 (those
    evaluated), one seed, episodes of ``seconds`` (capped by the condition's): by default 2 envs
    x 2 delays x 6 values, 24 episodes of 1.5 s. ``lambda_d = product / tau_hw``;
    ``agents.design`` gives the other gains from it and the paper's robust gains. The metrics
    window starts at :data:`EQ47_WINDOW_START` (or ``window_start`` or half the episode, if
    earlier).

    The points are independent episodes (:func:`eq47_point`, one per task of
    :func:`eq47_tasks`): with a :class:`~smcspo_gym.evaluation.pool.Pool` they run on its
    workers, with the same numbers.
    """
    tasks = eq47_tasks(tables, seed, window_start, products, seconds)
    if pool is not None:
        return pool.map(eq47_point, tasks, desc="smcspo-eval eq. (47)")
    return [eq47_point(task) for task in tasks]


def eq47_tasks(
    tables: Sequence[Table],
    seed: int,
    window_start: float,
    products: Sequence[float] = EQ47_PRODUCTS,
    seconds: float = EQ47_SECONDS,
) -> list[tuple[str, str, dict[str, Any], str, float, int, float]]:
    """The tasks of :func:`eq47_sweep`, one per point in its order, each for :func:`eq47_point`."""
    tasks: list[tuple[str, str, dict[str, Any], str, float, int, float]] = []
    for env_id in (_SCARA, _PUMA):
        for table in _main_tables(tables, env_id)[:1]:
            for delay, (extra, _) in EQ47_DELAYS.items():
                options = {**table.condition.kwargs, **extra}
                length = min(float(seconds), float(options.get("episode_seconds", 8.0)))
                options["episode_seconds"] = length
                window = min(EQ47_WINDOW_START, window_start, length / 2)
                for product in products:
                    tasks.append(
                        (env_id, delay, options, str(table.nominal), product, seed, window)
                    )
    return tasks


def eq47_point(task: tuple[str, str, dict[str, Any], str, float, int, float]) -> Eq47Point:
    """One point of :func:`eq47_sweep`, its SMCSPO episode measured.

    ``task`` is ``(env id, delay, options, nominal, product, seed, window)``. A module-level
    function, so that a pool's workers can call it.
    """
    import gymnasium as gym

    from agents import SMCSPO
    from smcspo_gym.sim.simulator import quiet_stdout

    env_id, delay, options, nominal, product, seed, window = task
    with quiet_stdout():
        env = gym.make(env_id, **options)
    try:
        base = env.unwrapped
        tau_hw = base.dt + base.options.actuator_time_constant
        tau_hw += base.options.measurement_delay * base.dt
        lam = product / tau_hw
        agent = SMCSPO.from_env(env, nominal=nominal, lambda_d=lam)
        err, step, status, message = _eq47_episode(env, agent, seed, window)
        return Eq47Point(env_id, delay, tau_hw, lam, product, err, step, status, message)
    finally:
        env.close()


def eq47_curve(points: Sequence[Eq47Point]) -> dict[str, Any]:
    """Where one env's curve over ``lambda_d tau_hw`` is best, and where it breaks.

    - ``best``: the product of the lowest RMS error among the ``ok`` points;
    - ``chattering``: the smallest product of an ``ok`` point whose RMS torque change per step
      exceeds :data:`EQ47_CHATTER_FACTOR` times the smallest of the ``ok`` points;
    - ``instability``: the smallest product above ``best`` whose episode failed, diverged or
      lost the reference (RMS error norm above :data:`EQ47_LOST_RAD`); a failure below ``best``
      is one of too low a gain, not of the delay;
    - ``limit``: the smaller of the two (``None``: nothing broke within the sweep);
    - ``error_at_rule``: RMS error at eq. (47)'s 1/15 over the lowest (``None`` if not ``ok``).
    """
    pts = sorted(points, key=lambda p: p.product)
    ok = [p for p in pts if p.status == "ok" and math.isfinite(p.error_norm_rms)]
    if not ok:
        return {"best": None, "chattering": None, "instability": None, "limit": None}
    best = min(ok, key=lambda p: p.error_norm_rms)
    floor = min(p.torque_step for p in ok)
    chatter = next((p.product for p in ok if p.torque_step > EQ47_CHATTER_FACTOR * floor), None)
    unstable = next(
        (
            p.product
            for p in pts
            if p.product > best.product and (p.status != "ok" or p.error_norm_rms > EQ47_LOST_RAD)
        ),
        None,
    )
    onsets = [x for x in (chatter, unstable) if x is not None]
    rule = next((p for p in ok if math.isclose(p.product, EQ47_PRODUCT)), None)
    return {
        "best": best.product,
        "best_error_norm_rms": best.error_norm_rms,
        "chattering": chatter,
        "instability": unstable,
        "limit": min(onsets) if onsets else None,
        "error_at_rule_over_best": None
        if rule is None
        else rule.error_norm_rms / best.error_norm_rms,
        "tau_hw": pts[0].tau_hw,
    }


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _eq47_claims(ev: Evaluation) -> list[Claim]:
    """Eq. (47): is ``lambda_d tau_hw = 1/15`` where chattering or instability starts?

    Verdict: per env, reproduced if for every delay of :data:`EQ47_DELAYS` the measured limit
    (:func:`eq47_curve`) lies within a factor :data:`EQ47_TOLERANCE` of 1/15; not reproduced if
    it lies outside (or nothing broke within the sweep, so the limit is beyond 16/15); ``None``
    if a curve has no stable point.
    """
    points: Sequence[Eq47Point] = ev.sweeps.get("eq47", ())
    out = []
    for env_id in (_SCARA, _PUMA):
        mine = [p for p in points if p.env_id == env_id]
        if not mine:
            continue
        curves = {d: eq47_curve([p for p in mine if p.delay == d]) for d in EQ47_DELAYS}
        curves = {d: c for d, c in curves.items() if any(p.delay == d for p in mine)}
        verdicts = []
        for c in curves.values():
            if c["best"] is None:
                verdicts.append(None)
            else:
                limit = c["limit"]
                verdicts.append(
                    limit is not None
                    and EQ47_PRODUCT / EQ47_TOLERANCE <= limit <= EQ47_PRODUCT * EQ47_TOLERANCE
                )
        reproduced = None if None in verdicts else all(verdicts)
        parts = []
        for d, c in curves.items():
            ratio = c.get("error_at_rule_over_best")
            parts.append(
                f"{EQ47_DELAYS[d][1]} (tau_hw {1e3 * c.get('tau_hw', math.nan):.2f} ms): "
                f"lowest error at {_fmt(c['best'])}, chattering from {_fmt(c['chattering'])}, "
                f"instability from {_fmt(c['instability'])}"
                + ("" if ratio is None else f", error at 1/15 {ratio:.3g}x the lowest")
            )
        table = _main_tables(ev.tables, env_id)[:1]
        nominal = table[0].nominal if table else "paper"
        out.append(
            Claim(
                id=f"eq47_lambda_delay/{env_id}",
                section="Sec. 6, eq. (47)",
                statement="The break point 3 lambda_d cannot exceed 1/(5 tau_hw): "
                "lambda_d = 1/(15 tau_hw)",
                condition=f"{'SCARA' if env_id == _SCARA else 'PUMA'}, SMCSPO, nominal "
                f"'{nominal}', lambda_d tau_hw from {min(p.product for p in mine):.3g} to "
                f"{max(p.product for p in mine):.3g}",
                paper="limit at lambda_d tau_hw = 1/15 = 0.067",
                measured="; ".join(parts)
                + f" (limit: the first chattering or instability; within {EQ47_TOLERANCE:g}x of "
                "1/15 counts)",
                reproduced=reproduced,
                values={
                    "curves": curves,
                    "points": [dataclasses.asdict(p) for p in mine],
                    "chatter_factor": EQ47_CHATTER_FACTOR,
                    "lost_rad": EQ47_LOST_RAD,
                    "tolerance": EQ47_TOLERANCE,
                },
            )
        )
    return out


def paper_claims(ev: Evaluation) -> list[Claim]:
    """Every "paper vs measured" claim that the evaluated envs allow (see :func:`claim_runs`)."""
    return [
        *_order_of_magnitude(ev),
        *_smc_vs_ctm(ev),
        *_dc_offset(ev),
        *analytic_claims(),
        *_observer_claims(ev),
        *_section8_claims(ev),
        *_control_activity(ev),
        *_reversal_peaks(ev),
        *_eq47_claims(ev),
    ]
