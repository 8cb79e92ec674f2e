"""Analysis of the observers: transfer functions, -3 dB bandwidths, noise gains, the tuning rule.

numpy only. For each linear observer (the SO and SPO inside their boundary layer; the HGO inside
its saturation bounds, where it is the ESO), with ``w`` its parameter (``lambda_d`` under
``tuning="poles"``) and ``D(s)`` its error characteristic polynomial:

=========  ===============================  =========================  =========================
observer   ``D(s)``                         ``Psi^/Psi``               ``x2~/Psi``
=========  ===============================  =========================  =========================
so         ``s^2 + 3w s + 3w^2``            ``0`` (no ``Psi^``)        ``-(s + 3w)/D``, eq. (46)
spo, eso,  ``(s + w)^3``                    ``w^3/D``                  ``-s (s + 3w)/D``, eq. (45)
hgo
dob        ``(s + w)^2``                    ``w^2/D``                  ``-s/D``
kalman     ``s^3 + 2w s^2 + 2w^2 s + w^3``  ``w^3/D``                  ``-s (s + 2w)/D``
=========  ===============================  =========================  =========================

``Psi~/Psi = Psi^/Psi - 1``. The TDE is linear but not rational: ``Psi^/Psi = e^{-j w h}
sinc^2(w h/2)`` times its discrete low-pass (see :class:`~agents.observers.linear.
TimeDelayEstimator`). Levant's differentiator is nonlinear and has none of these.

The -3 dB bandwidth of ``Psi^/Psi`` is where ``|Psi^/Psi|`` first falls to ``1/sqrt(2)``: for the
ESO/SPO ``w sqrt(2^(1/3) - 1) = 0.510 w``, the DOB ``w sqrt(sqrt(2) - 1) = 0.644 w``, the Kalman
filter ``w``, the TDE about ``w`` (its first-order low-pass). ``tuning="bandwidth"``
(:func:`bandwidth_omega`) scales ``w`` so that each equals the ESO's at ``lambda_d``.

The noise gain (:func:`noise_gain`) is the RMS of ``Psi^`` (or ``qd^``) for a zero-mean white
encoder noise of standard deviation one count, computed on the discrete observer itself (the
exact sum of its squared impulse response, or a seeded simulation for Levant's). For the
uniform quantisation error of an encoder (``+-1/2`` count) multiply by ``1/sqrt(12)``.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from agents.observers.base import Observer
from agents.observers.registry import RegistryNames, observer_class
from agents.validation import per_joint_array

#: Observers with a rational analytic transfer function (``cls.response == "rational"``): a live
#: view of the registry, as :data:`agents.observers.NAMES`.
RATIONAL = RegistryNames(lambda cls: getattr(cls, "response", None) == "rational")
OUTPUTS = ("psi_hat", "psi_tilde", "x2_tilde")
_HALF_POWER = 1.0 / math.sqrt(2.0)


def _check_omega(omega: Any) -> float:
    w = float(omega)
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"omega (the observer's parameter, rad/s) must be positive, got {omega!r}")
    return w


def transfer_function(
    name: str, omega: float, output: str = "psi_hat"
) -> tuple[np.ndarray, np.ndarray]:
    """The analytic transfer function from ``Psi`` to ``output``, as polynomials in ``s``.

    Args:
        name: One of :data:`RATIONAL`.
        omega: The observer's parameter ``w`` (``lambda_d`` under ``tuning="poles"``), rad/s.
        output: ``"psi_hat"`` (``Psi^/Psi``), ``"psi_tilde"`` (``(Psi^ - Psi)/Psi``) or
            ``"x2_tilde"`` (``(qd^ - qd)/Psi``, s).

    Returns:
        ``(num, den)``, coefficients in decreasing powers of ``s`` (``numpy.polyval`` order).

    Raises:
        ValueError: For an observer without one (TDE, Levant) or an unknown output.
    """
    if name not in RATIONAL:
        raise ValueError(
            f"no rational transfer function for {name!r}: defined for {RATIONAL} (an observer "
            "with a discrete response has frequency_response(); a nonlinear one has none)"
        )
    if output not in OUTPUTS:
        raise ValueError(f"output must be one of {OUTPUTS}, got {output!r}")
    w = _check_omega(omega)
    den, hat, x2 = observer_class(name).error_polynomials(w)
    if output == "psi_hat":
        return hat, den
    if output == "x2_tilde":
        return x2, den
    return np.polysub(hat, den), den


def frequency_response(
    name: str,
    omega: float,
    w: Any,
    output: str = "psi_hat",
    dt: float | None = None,
    lowpass: bool = True,
) -> np.ndarray:
    """The complex response of ``output``/``Psi`` at the angular frequencies ``w`` (rad/s).

    Rational observers: their :func:`transfer_function` at ``s = j w``. The TDE (``dt``
    required): ``e^{-j w h} sinc^2(w h/2)`` times ``(1 - a)/(1 - a e^{-j w h})``,
    ``a = e^{-omega h}`` (``lowpass=False``: without it); its ``x2_tilde`` is not offered.
    """
    freq = np.asarray(w, dtype=float)
    if _response(name) == "discrete":
        if output not in ("psi_hat", "psi_tilde"):
            raise ValueError(f"the {name}'s response is for psi_hat or psi_tilde, not {output!r}")
        if dt is None or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"the {name}'s response needs its sampling period dt, got {dt!r}")
        hat = observer_class(name).discrete_response(_check_omega(omega), freq, dt, lowpass)
        return hat if output == "psi_hat" else hat - 1.0
    num, den = transfer_function(name, omega, output)
    s = 1j * freq
    return np.polyval(num, s) / np.polyval(den, s)


def bandwidth_3db(name: str, omega: float, dt: float | None = None) -> float:
    """The -3 dB bandwidth of ``Psi^/Psi``, rad/s: the first ``w`` with ``|Psi^/Psi| = 1/sqrt 2``.

    Zero for the SO (no ``Psi^``). For the TDE, ``dt`` is required and the search stops at the
    Nyquist frequency.
    """
    if not _estimates_perturbation(name):
        return 0.0
    w0 = _check_omega(omega)
    top = math.pi / dt if _response(name) == "discrete" and dt else 1e3 * w0
    grid = np.geomspace(1e-4 * w0, top, 2000)
    mag = np.abs(frequency_response(name, w0, grid, dt=dt))
    below = np.nonzero(mag < _HALF_POWER)[0]
    if len(below) == 0:
        raise ValueError(f"{name!r}: |Psi^/Psi| does not fall to -3 dB below {top:.4g} rad/s")
    k = int(below[0])
    lo, hi = (grid[k - 1], grid[k]) if k > 0 else (0.0, grid[0])
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if abs(frequency_response(name, w0, [mid], dt=dt)[0]) < _HALF_POWER:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def bandwidth_omega(name: str, lambda_d: float, dt: float | None = None) -> float:
    """``tuning="bandwidth"``: the parameter ``w`` giving the ESO's -3 dB bandwidth at ``lambda_d``.

    The target is ``bandwidth_3db("eso", lambda_d) = 0.510 lambda_d`` (the SPO's too). The
    rational observers' bandwidths scale with ``w``, so ``w = lambda_d * 0.510 / b(1)``; the
    TDE's (discrete) is solved by bisection. The SO, SPO, ESO and HGO keep ``w = lambda_d``.

    Raises:
        ValueError: For ``levant`` (nonlinear: no amplitude-free bandwidth) or an unknown name.
    """
    lam = _check_omega(lambda_d)
    rule = getattr(observer_class(name), "bandwidth_rule", None)
    if rule == "same":
        return lam
    target = _reference_bandwidth(lam)
    if rule == "scale":
        return target / bandwidth_3db(name, 1.0)
    if rule == "bisect":
        lo, hi = 0.05 * target, 20.0 * target
        for _ in range(80):
            mid = math.sqrt(lo * hi)
            if bandwidth_3db(name, mid, dt) < target:
                lo = mid
            else:
                hi = mid
        return math.sqrt(lo * hi)
    defined = RegistryNames(lambda cls: getattr(cls, "bandwidth_rule", None) is not None)
    raise ValueError(f"tuning='bandwidth' is defined for {', '.join(defined)}, not {name!r}")


def _response(name: str) -> str | None:
    return getattr(observer_class(name), "response", None)


def _estimates_perturbation(name: str) -> bool:
    return bool(getattr(observer_class(name), "estimates_perturbation", True))


def _reference_bandwidth(lambda_d: float) -> float:
    """The -3 dB bandwidth of the ESO (and of the SPO) at ``lambda_d``: ``0.510 lambda_d``."""
    return bandwidth_3db("eso", lambda_d)


def noise_gain(
    observer: Observer,
    count: Any,
    output: str = "psi_hat",
    steps: int | None = None,
    seed: int = 0,
) -> np.ndarray:
    """RMS of ``Psi^`` (or ``qd^``) per joint for white encoder noise of one count (std).

    The observer is copied (the one given is not touched), started at rest at ``q = 0`` with
    ``u = 0`` for a few samples. For every observer but Levant's the response is linear in the
    noise (the SO/SPO stay in their boundary layer, the HGO inside its bounds), so the variance
    is the exact
    ``count^2 sum_k h_k^2`` of the discrete impulse response ``h``, summed over ``steps``
    samples (default: 60 time constants ``1/omega``). Levant's differentiator is driven by
    seeded Gaussian noise for ``steps`` samples (default 20000) and the last 80 % are averaged.

    Args:
        observer: An observer from :func:`agents.observers.make`.
        count: One encoder count, rad (one, or one per joint): the noise's standard deviation.
        output: ``"psi_hat"`` or ``"qd_hat"``.
        steps: Samples, see above.
        seed: The seed of the simulated noise (Levant only).

    Returns:
        The RMS per joint, rad/s^2 (or rad/s).
    """
    if output not in ("psi_hat", "qd_hat"):
        raise ValueError(f"output must be 'psi_hat' or 'qd_hat', got {output!r}")
    attr = "perturbation_hat" if output == "psi_hat" else "qd_hat"
    ob = copy.deepcopy(observer)
    n = ob.n
    sigma = per_joint_array("count (one encoder count, rad)", count, n, "positive")
    zero = np.zeros(n)
    ob.reset(zero)
    if type(ob).noise_gain_method == "simulate":
        total = 20000 if steps is None else int(steps)
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal((total, n)) * sigma
        out = np.array([getattr(ob.update(noise[k], zero), attr) for k in range(total)])
        tail = out[total // 5 :]
        return np.sqrt(np.mean(tail**2, axis=0))
    if steps is None:
        total = int(math.ceil(60.0 / (float(np.min(ob.omega)) * ob.dt))) + 10
    else:
        total = int(steps)
    for _ in range(3):  # at rest, so that start-up logic (the TDE's first samples) is past
        ob.update(zero, zero)
    acc = np.zeros(n)
    est = ob.update(sigma, zero)
    acc += getattr(est, attr) ** 2
    for _ in range(total - 1):
        acc += getattr(ob.update(zero, zero), attr) ** 2
    return np.sqrt(acc)
