"""The observer benchmark's figures (matplotlib's Agg canvas, no pyplot).

- ``observers_reversal_<condition>.png``: ``Psi^`` of every observer against the true ``Psi``
  (joint 1, ``tuning="poles"``) from 0.1 s before to :data:`~smcspo_gym.evaluation.observers.
  REVERSAL_SECONDS` after the first reference velocity reversal in the metrics window.
- ``observers_magnitude_<condition>.png``: like the paper's Fig. 3, for each observer with an
  analytic ``Psi^/Psi`` (:data:`LINEAR`), the analytic ``|Psi~/Psi|`` against frequency beside the
  one measured in the passive run (the H1 estimate of
  :func:`~smcspo_gym.evaluation.observers.measured_magnitude`, drawn where the coherence exceeds
  :data:`~smcspo_gym.evaluation.observers.COHERENCE_MIN`; all joints pooled as points).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from agents import observers
from agents.observers import analysis
from smcspo_gym.evaluation.figures import save_figure
from smcspo_gym.evaluation.observers import (
    COHERENCE_MIN,
    REVERSAL_SECONDS,
    ObserverSuite,
    aligned_truth,
    make_observer,
    measured_magnitude,
    reversal_times,
    sine_response,
)

#: The frequencies of the sinusoidal drive, in units of ``lambda_d``.
SINE_GRID = np.logspace(-1, 1, 13)

#: The observers whose ``Psi~/Psi`` has an analytic form (the TDE's is not rational but exact).
LINEAR = tuple(
    name
    for name in observers.NAMES
    if (cls := observers.observer_class(name)).estimates_perturbation
    and (cls.linear or cls.response == "discrete")
)


def _slug(label: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", label.lower()).strip("_")


def reversal_figure(suite: ObserverSuite, label: str, joint: int = 0) -> Figure:
    """``Psi^`` per observer against ``Psi`` around the first reversal of ``joint`` (in window)."""
    stream = suite.streams[label]
    t, psi, _ = aligned_truth(stream)
    times = reversal_times(stream)[joint]
    times = times[times >= suite.window_start - 1e-9]
    t0 = float(times[0]) if len(times) else suite.window_start
    sel = (t >= t0 - 0.1) & (t <= t0 + REVERSAL_SECONDS)
    est = suite.estimates[label]
    names = list(est)
    cols = 2
    rows = (len(names) + cols - 1) // cols
    fig = Figure(figsize=(10, 2.2 * rows + 0.6))
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    for ax, name in zip(axes.ravel(), names):
        ax.plot(t[sel], psi[sel, joint], color="black", lw=1.2, label="Psi (true)")
        ax.plot(t[sel], est[name][0][sel, joint], color="tab:red", lw=1.0, label="Psi^")
        ax.axvline(t0, color="grey", ls=":", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("rad/s^2", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8, loc="best")
    name = stream.joint_names[joint]
    fig.suptitle(
        f"{label}: Psi^ vs Psi, joint {name}, reversal at {t0:.3g} s (tuning 'poles')",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def magnitude_figure(
    suite: ObserverSuite, label: str, cache: dict[tuple[Any, ...], list[float]] | None = None
) -> Figure:
    """Analytic and measured ``|Psi~/Psi|`` (dB) per linear observer (Fig. 3 style).

    ``cache``: sine-drive magnitudes by (env id, observer), shared between conditions of one
    robot (the drive depends on its ``dt`` and ``lambda_d`` only).
    """
    cache = {} if cache is None else cache
    stream = suite.streams[label]
    t, psi, _ = aligned_truth(stream)
    lam = float(stream.lambda_d[0])
    grid = np.logspace(-2, 1.3, 300) * lam
    est = suite.estimates[label]
    names = [n for n in LINEAR if n in est]
    fig = Figure(figsize=(10, 2.6 * ((len(names) + 1) // 2) + 0.6))
    axes = fig.subplots((len(names) + 1) // 2, 2, squeeze=False)
    cond = next(c for c in suite.conditions if c["label"] == label)
    for ax, name in zip(axes.ravel(), names):
        omega = cond["passive"]["poles"][name]["omega"][0]
        resp = analysis.frequency_response(name, omega, grid, "psi_tilde", dt=stream.dt)
        ax.semilogx(grid, 20 * np.log10(np.abs(resp)), color="black", lw=1.2, label="analytic")
        sine_w = SINE_GRID * lam
        key = (stream.env_id, name, stream.dt, float(lam))
        if key not in cache:
            cache[key] = [
                abs(sine_response(make_observer(name, stream, "poles"), w)[0]) for w in sine_w
            ]
        sine = cache[key]
        ax.semilogx(
            sine_w,
            20 * np.log10(sine),
            ls="none",
            marker="x",
            ms=6,
            color="tab:red",
            label="measured, sine drive",
        )
        in_window = t >= suite.window_start - 1e-9
        for j in range(psi.shape[1]):
            tilde = est[name][0][in_window, j] - psi[in_window, j]
            w, h, coh = measured_magnitude(psi[in_window, j], tilde, stream.dt)
            ok = (coh > COHERENCE_MIN) & (w <= grid[-1]) & (h > 0)
            ax.semilogx(
                w[ok],
                20 * np.log10(h[ok]),
                ls="none",
                marker="o",
                ms=3,
                label=f"measured H1, {stream.joint_names[j]}",
            )
        ax.axvline(lam, color="grey", ls=":", lw=0.8)
        ax.set_title(f"{name} (w = {omega:.3g} rad/s)", fontsize=9)
        ax.set_ylabel("|Psi~/Psi| (dB)", fontsize=8)
        ax.set_xlabel("omega (rad/s)", fontsize=8)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    fig.suptitle(
        f"{label}: |Psi~/Psi|, analytic vs measured (x: sinusoidal Psi; o: passive run, H1 "
        f"where coherence > {COHERENCE_MIN:g}); dotted: lambda_d",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def write_observer_figures(suite: ObserverSuite, out_dir: str | Path) -> list[Path]:
    """Draw both figures for every condition of the suite into ``out_dir``; returns the files."""
    out = Path(out_dir)
    written = []
    cache: dict[tuple[Any, ...], list[float]] = {}
    for label in suite.streams:
        slug = _slug(label)
        written.append(
            save_figure(reversal_figure(suite, label), out / f"observers_reversal_{slug}.png")
        )
        written.append(
            save_figure(
                magnitude_figure(suite, label, cache), out / f"observers_magnitude_{slug}.png"
            )
        )
    return written
