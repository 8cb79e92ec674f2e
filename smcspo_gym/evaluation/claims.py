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
  or instability starts, against eq. (47)'s 1/15 (in :mod:`smcspo_gym.evaluation.eq47`, whose
  names this module re-exports).

The observers' transfer functions, eqs. (45) and (46), are those of
:mod:`agents.observers.analysis` (the lower layer), not a second copy; the control loop's,
eqs. (48) and (50), are here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from agents.observers.analysis import transfer_function
from smcspo_gym.evaluation.eq47 import (
    EQ47_CHATTER_FACTOR,
    EQ47_DELAYS,
    EQ47_LOST_RAD,
    EQ47_PRODUCT,
    EQ47_PRODUCTS,
    EQ47_SECONDS,
    EQ47_TOLERANCE,
    EQ47_WINDOW_START,
    Eq47Point,
    eq47_claims,
    eq47_curve,
    eq47_point,
    eq47_sweep,
)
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

__all__ = [
    "COULOMB_LEVELS",
    "DC_OFFSET_FRACTION",
    "EQ47_CHATTER_FACTOR",
    "EQ47_DELAYS",
    "EQ47_LOST_RAD",
    "EQ47_PRODUCT",
    "EQ47_PRODUCTS",
    "EQ47_SECONDS",
    "EQ47_TOLERANCE",
    "EQ47_WINDOW_START",
    "ORDER_OF_MAGNITUDE",
    "analytic_claims",
    "claim_runs",
    "crossover",
    "eq47_claims",
    "eq47_curve",
    "eq47_point",
    "eq47_sweep",
    "Eq47Point",
    "filter_response",
    "magnitude",
    "paper_claims",
    "poly_pole",
    "prediction_mismatch",
    "tf_smc_sliding",
    "tf_smcspo_sliding",
    "tf_so_velocity_error",
    "tf_spo_velocity_error",
    "transfer_function_check",
    "velocity_reversals",
]


# ------------------------------------------------------------------------- transfer functions
def poly_pole(lambda_d: float, order: int) -> np.ndarray:
    """Coefficients of ``(p + lambda_d)^order``, highest power first."""
    return np.poly(np.full(order, -float(lambda_d)))


def tf_spo_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (45): ``x2~(p) / Psi(p) = -p (p + 3 lambda_d) / (p + lambda_d)^3`` (SPO).

    The same transfer function as :func:`agents.observers.analysis.transfer_function`
    (``"spo"``, ``"x2_tilde"``) up to rounding: its denominator is expanded here by
    ``numpy.poly`` (the roots ``-lambda_d`` three times), there in closed form
    (``3 lambda_d^2`` as ``(3 lambda_d) lambda_d``, ``lambda_d^3`` as a power), which differ in
    the last bit for some ``lambda_d``; the Section 8 claims drive this one through
    ``scipy.signal.lsim``, and their numbers in ``results.json`` are kept bit-identical
    (``tests/evaluation/test_claims_transfer.py`` holds the two equal to 1e-15).
    """
    return -np.array([1.0, 3.0 * lambda_d, 0.0]), poly_pole(lambda_d, 3)


def tf_so_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (46), SO: ``x2~/Psi = -(p + 3 lambda_d) / (p^2 + 3 lambda_d p + 3 lambda_d^2)``.

    Its DC gain, ``1 / lambda_d``, normalises Fig. 3. The observers' own transfer function,
    :func:`agents.observers.analysis.transfer_function` (``"so"``, ``"x2_tilde"``).
    """
    return transfer_function("so", lambda_d, "x2_tilde")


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
        *eq47_claims(ev),
    ]
