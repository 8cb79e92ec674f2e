"""The paper's figures as PNGs (matplotlib's Agg canvas, no pyplot), each with units and a legend.

- Fig. 3: ``|x2~/Psi|`` of the SPO, eq. (45), and the SO, eq. (46), normalised by the DC gain of
  (46), ``1/lambda_d``, against ``omega/lambda_d``.
- Fig. 4: ``|s/Psi|`` of SMCSPO, eq. (48), and full-state SMC, eq. (50), normalised by the DC
  gain of (50), ``1/lambda_d``.
- Fig. 6: the actual perturbations ``Psi`` on SCARA (``info["perturbation"]``), first 2 s.
- Figs. 7 and 8: actual and predicted ``x2~ = qd_hat - qd`` and ``s`` on SCARA; the predictions
  feed the recorded ``Psi`` through eqs. (45) and (48)
  (:func:`smcspo_gym.evaluation.claims.transfer_function_check`).
- Figs. 11-13: PUMA tracking errors and torques of CTM, SMC and SMCSPO, with the reference's
  velocity reversals marked.
- Eq. (47): SMCSPO's RMS tracking error and RMS torque change per step over
  ``lambda_d tau_hw``, one curve per env and hardware delay, from
  :func:`smcspo_gym.evaluation.claims.eq47_sweep`; eq. (47)'s 1/15 marked.

:func:`write_figures` draws whichever of these the evaluation's runs allow.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from smcspo_gym.evaluation.claims import (
    EQ47_DELAYS,
    EQ47_PRODUCT,
    Eq47Point,
    crossover,
    magnitude,
    tf_smc_sliding,
    tf_smcspo_sliding,
    tf_so_velocity_error,
    tf_spo_velocity_error,
    transfer_function_check,
    velocity_reversals,
)
from smcspo_gym.evaluation.records import Evaluation, Trace
from smcspo_gym.io import write_bytes

#: Section 8 shows the first two seconds of the simulation (Fig. 6).
SCARA_PLOT_SECONDS = 2.0
_OMEGA = np.logspace(-2, 1, 400)  # omega / lambda_d


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as a 100-dpi PNG, atomically (:mod:`smcspo_gym.io`); ``path``."""
    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    write_bytes(path, buf.getvalue())
    return path


def _db(x: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(x)


def magnitude_figure(
    curves: Sequence[tuple[str, Callable[[float], tuple[np.ndarray, np.ndarray]]]],
    title: str,
    ylabel: str,
    cross_range: tuple[float, float],
) -> Figure:
    """Normalised magnitude plots (dB) of transfer functions at ``lambda_d = 1``.

    At ``lambda_d = 1`` the DC gain ``1/lambda_d`` of eqs. (46) and (50) is 1, so the plotted
    magnitude is the normalised one for any ``lambda_d``.
    """
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for label, tf in curves:
        ax.semilogx(_OMEGA, _db(magnitude(tf(1.0), _OMEGA)), label=label)
    x = crossover(curves[0][1], curves[1][1], *cross_range)
    ax.axvline(x, color="grey", linestyle=":", label=f"equal at omega/lambda_d = {x:.3f}")
    ax.set_xlabel("omega / lambda_d (-)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return fig


def fig3() -> Figure:
    """Fig. 3: SPO (45) vs SO (46) velocity estimation error per unit perturbation."""
    return magnitude_figure(
        [("SPO, eq. (45)", tf_spo_velocity_error), ("SO, eq. (46)", tf_so_velocity_error)],
        "Fig. 3: |x2~/Psi| normalised by 1/lambda_d",
        "|x2~/Psi| * lambda_d (dB)",
        (0.05, 2.0),
    )


def fig4() -> Figure:
    """Fig. 4: SMCSPO (48) vs full-state SMC (50) sliding function per unit perturbation."""
    return magnitude_figure(
        [("SMCSPO, eq. (48)", tf_smcspo_sliding), ("SMC, eq. (50)", tf_smc_sliding)],
        "Fig. 4: |s/Psi| normalised by 1/lambda_d",
        "|s/Psi| * lambda_d (dB)",
        (0.01, 0.5),
    )


def _first_seconds(trace: Trace, seconds: float) -> np.ndarray:
    return trace.time <= seconds + 1e-9


def fig6(trace: Trace) -> Figure:
    """Fig. 6: the actual perturbations of SCARA joints 1 and 2, first 2 s."""
    m = _first_seconds(trace, SCARA_PLOT_SECONDS)
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for j in range(trace.perturbation.shape[1]):
        ax.plot(trace.time[m], trace.perturbation[m, j], label=f"Psi, joint {j + 1}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("perturbation Psi (rad/s^2)")
    ax.set_title("Fig. 6: actual perturbations, SCARA under SMCSPO")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig


#: What :func:`~smcspo_gym.evaluation.claims.transfer_function_check` gives: actual, predicted.
Check = tuple[dict[str, np.ndarray], dict[str, np.ndarray]]


def _actual_vs_predicted(
    trace: Trace, key: str, title: str, ylabel: str, eq: str, check: Check | None
) -> Figure:
    actual, predicted = transfer_function_check(trace) if check is None else check
    m = _first_seconds(trace, SCARA_PLOT_SECONDS)
    n = actual[key].shape[1]
    fig = Figure(figsize=(6.4, 2.4 * n + 0.6), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for j, ax in enumerate(axes):
        ax.plot(trace.time[m], actual[key][m, j], label="actual")
        ax.plot(trace.time[m], predicted[key][m, j], "--", label=f"predicted, eq. ({eq})")
        ax.set_ylabel(f"joint {j + 1}: {ylabel}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def fig7(trace: Trace, check: Check | None = None) -> Figure:
    """Fig. 7: actual vs predicted velocity estimation error ``x2~ = qd_hat - qd``.

    ``check`` is ``transfer_function_check(trace)`` if already computed (Fig. 8 needs it too).
    """
    return _actual_vs_predicted(
        trace, "x2", "Fig. 7: velocity estimation error, SCARA", "x2~ (rad/s)", "45", check
    )


def fig8(trace: Trace, check: Check | None = None) -> Figure:
    """Fig. 8: actual vs predicted sliding function ``s = e' + lambda_d e``; ``check`` as Fig. 7."""
    return _actual_vs_predicted(
        trace, "s", "Fig. 8: sliding function, SCARA", "s (rad/s)", "48", check
    )


def _mark_reversals(ax: Axes, times: Sequence[float]) -> None:
    for i, t in enumerate(times):
        ax.axvline(t, color="grey", linestyle=":", label="velocity reversal" if i == 0 else None)


def tracking_figure(trace: Trace, title: str) -> Figure:
    """Figs. 11-13: (a) tracking errors (mrad) and (b) torques (N*m) per joint vs time."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax_e, ax_u = fig.subplots(2, 1, sharex=True)
    n = trace.q.shape[1]
    for j in range(n):
        ax_e.plot(trace.time, 1e3 * trace.error[:, j], label=f"joint {j + 1}")
        ax_u.plot(trace.time, trace.torque[:, j], label=f"joint {j + 1}")
    reversals = sorted({round(float(t), 6) for times in velocity_reversals(trace) for t in times})
    for ax in (ax_e, ax_u):
        _mark_reversals(ax, reversals)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    ax_e.set_ylabel("(a) tracking error q - q_d (mrad)")
    ax_u.set_ylabel("(b) torque (N*m)")
    ax_u.set_xlabel("time (s)")
    fig.suptitle(title)
    return fig


def eq47_figure(points: Sequence[Eq47Point]) -> Figure:
    """Eq. (47) measured: SMCSPO's error and torque activity over ``lambda_d tau_hw``.

    (a) RMS tracking-error norm, (b) RMS torque change per step (largest joint), one curve per
    env and delay. Episodes that failed or diverged are marked with an ``x`` at the top of (a).
    """
    fig = Figure(figsize=(7.0, 6.4), layout="constrained")
    ax_e, ax_u = fig.subplots(2, 1, sharex=True)
    curves = dict.fromkeys((p.env_id, p.delay) for p in points)
    finite = [p.error_norm_rms for p in points if np.isfinite(p.error_norm_rms)]
    top = max(finite) * 2.0 if finite else 1.0
    for env_id, delay in curves:
        pts = sorted(
            (p for p in points if (p.env_id, p.delay) == (env_id, delay)), key=lambda p: p.product
        )
        x = np.array([p.product for p in pts])
        err = np.array([p.error_norm_rms for p in pts])
        step = np.array([p.torque_step for p in pts])
        label = (
            f"{env_id.split('-')[0]}, {EQ47_DELAYS[delay][1] if delay in EQ47_DELAYS else delay}"
        )
        (line,) = ax_e.loglog(x, err, "o-", label=label)
        ax_u.loglog(x, step, "o-", color=line.get_color(), label=label)
        bad = np.array([p.status != "ok" for p in pts])
        if bad.any():
            ax_e.plot(x[bad], np.full(bad.sum(), top), "x", color=line.get_color(), markersize=9)
    for ax in (ax_e, ax_u):
        ax.axvline(EQ47_PRODUCT, color="grey", linestyle=":", label="eq. (47): 1/15")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="small")
    ax_e.set_ylabel("(a) RMS tracking-error norm (rad)")
    ax_u.set_ylabel("(b) RMS torque change per step (N*m)")
    ax_u.set_xlabel("lambda_d * tau_hw (-)")
    fig.suptitle("Eq. (47) measured: SMCSPO against a hardware delay (x: failed or diverged)")
    return fig


_PUMA_FIGURES = (
    ("fig11_ctm.png", "ctm", "Fig. 11: computed torque method, PUMA 560"),
    ("fig12_smc.png", "smc", "Fig. 12: sliding mode control, PUMA 560"),
    ("fig13_smcspo.png", "smcspo", "Fig. 13: SMCSPO, PUMA 560"),
)


def write_figures(ev: Evaluation, out_dir: str | Path) -> tuple[list[Path], list[str]]:
    """Draw every figure the evaluation allows into ``out_dir`` (each file written atomically).

    Figs. 6-8 use the first seed of SMCSPO on SCARA-v0 (nominal ``paper``), Figs. 11-13 the first
    seed of CTM, SMC and SMCSPO on PUMA560-v0 (nominal ``paper``), in the tables' condition.

    Returns:
        The files written, and a note for each figure skipped because its run is missing.
    """
    out = Path(out_dir)
    written = [
        save_figure(fig3(), out / "fig3_observer_magnitude.png"),
        save_figure(fig4(), out / "fig4_sliding_magnitude.png"),
    ]
    skipped = []
    scara = ev.find("SCARA-v0", "smcspo")
    if scara is None:
        skipped.append("figs. 6-8 (need smcspo on SCARA-v0)")
    else:
        trace = ev.traces(scara)[0]
        check = transfer_function_check(trace)  # eqs. (45) and (48) filtered once, for both
        written.append(save_figure(fig6(trace), out / "fig6_perturbations.png"))
        written.append(save_figure(fig7(trace, check), out / "fig7_velocity_error.png"))
        written.append(save_figure(fig8(trace, check), out / "fig8_sliding_function.png"))
    for name, agent, title in _PUMA_FIGURES:
        run = ev.find("PUMA560-v0", agent)
        if run is None:
            skipped.append(f"{name} (needs {agent} on PUMA560-v0)")
            continue
        opts = ", ".join(f"{k}={v}" for k, v in run.condition.options)
        figure = tracking_figure(ev.traces(run)[0], f"{title}\n{opts}")
        written.append(save_figure(figure, out / name))
    points = ev.sweeps.get("eq47")
    if points:
        written.append(save_figure(eq47_figure(points), out / "eq47_lambda_delay.png"))
    else:
        skipped.append("eq47_lambda_delay.png (needs the claims' eq. (47) sweep)")
    return written, skipped
