"""The measured magnitude of ``Psi~/Psi``: the H1 estimate of a run and the sinusoidal drive."""

from __future__ import annotations

import math

import numpy as np

from agents import observers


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
