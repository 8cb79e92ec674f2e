"""The nonlinear observers behind the protocol: the saturated extended HGO and Levant's RED."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.observers.base import ArrayLike, Observer, per_joint
from agents.observers.linear import (
    ExtendedStateObserver,
    check_tuning,
    paper_robust_gain,
    warn_same_tuning,
)
from agents.observers.registry import register_observer

#: A joint-speed bound for the HGO's saturation: the PUMA 560's velocity limit, rad/s.
DEFAULT_QD_MAX = 20.0

#: Levant 2003's coefficients of the second-order differentiator, ``(lambda_2, lambda_1,
#: lambda_0)`` for the position, velocity and acceleration channels.
LEVANT_LAMBDAS = (2.0, 1.5, 1.1)


class HighGainObserver(ExtendedStateObserver):
    """Extended high-gain observer, saturated against peaking (Khalil & Praly 2014, IJRNC 24).

    The extended HGO for ``y'' = Psi + b0 u`` (Khalil & Praly 2014, the extended observer that
    estimates the perturbation as an additional state):
    ``x1^' = x2^ + (a1/eps) e``, ``x2^' = sigma^ + v + (a2/eps^2) e``, ``sigma^' = (a3/eps^3) e``,
    ``e = y - x1^``, with ``s^3 + a1 s^2 + a2 s + a3 = (s + 1)^3`` (``a = (3, 3, 1)``) and
    ``eps = 1/lambda_d``: every error pole at ``-lambda_d``. Inside the saturation bounds it is
    the ESO at ``w = lambda_d`` (the same observer, written with ``eps``), so its equivalent
    bandwidth is the ESO's (-3 dB of ``Psi^/Psi`` at ``0.510 lambda_d``).

    Peaking: with ``eps`` small an initial error makes ``x2^`` peak like ``1/eps`` and ``sigma^``
    like ``1/eps^2``. As Khalil & Praly recommend (after Esfandiari & Khalil 1992), the
    estimates handed on are saturated outside the compact set of interest:
    ``qd^ = M_v sat(x2^/M_v)``, ``Psi^ = M_psi sat(sigma^/M_psi)``; the observer state itself
    stays linear, so the estimates are the ESO's once the peak has decayed.

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: ``1/eps``, rad/s.
        tuning: ``"poles"`` or ``"bandwidth"`` (identical: inside the saturation bounds it is
            the ESO at ``w = lambda_d``, the reference bandwidth itself; ``"bandwidth"`` is
            accepted with a :class:`~agents.observers.linear.TuningWarning` saying so).
        psi_max: ``M_psi`` per joint, rad/s^2. Default: the paper's robust gain ``Gamma``, the
            bound of ``|Psi|`` that the SPO is designed on (eq. (9)).
        qd_max: ``M_v`` per joint, rad/s. Default :data:`DEFAULT_QD_MAX`.
    """

    bound_option = "psi_max"
    linear = False  # its saturation: rational only inside the bounds, where it is the ESO

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        psi_max: ArrayLike | None = None,
        qd_max: ArrayLike = DEFAULT_QD_MAX,
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d, tuning)
        if tuning == "bandwidth":
            warn_same_tuning(
                self.name,
                "inside its saturation bounds it is the ESO at w = lambda_d, the reference "
                "bandwidth itself",
            )
        self.psi_max = paper_robust_gain(nominal_model, psi_max, self.n)
        self.qd_max = per_joint("qd_max", qd_max, self.n)
        self.eps = 1.0 / self.omega

    def gains(self, j: int) -> tuple[float, float, float]:
        """``(a1/eps, a2/eps^2, a3/eps^3)`` with ``a = (3, 3, 1)``."""
        e = 1.0 / float(self.omega[j])
        return 3.0 / e, 3.0 / e**2, 1.0 / e**3

    @property
    def qd_hat(self) -> np.ndarray:
        """``M_v sat(x2^/M_v)``, rad/s."""
        return np.clip(self._z[:, 1], -self.qd_max, self.qd_max)

    @property
    def perturbation_hat(self) -> np.ndarray:
        """``M_psi sat(sigma^/M_psi)``, rad/s^2."""
        return np.clip(self._z[:, 2], -self.psi_max, self.psi_max)


def _sgn_pow(x: float, p: float) -> float:
    """``|x|^p sign(x)``."""
    return math.copysign(abs(x) ** p, x) if x != 0.0 else 0.0


def levant_advance_py(
    z: list[list[float]],
    y0: list[float],
    y1: list[float],
    v: list[float],
    gains: list[tuple[float, float, float]],
    tau: float,
    substeps: int,
) -> list[list[float]]:
    """One period of :class:`LevantDifferentiator`, per joint: ``substeps`` steps of ``tau``.

    The Python twin of the compiled ``agents.observers._steps.levant_advance`` (the same
    operations in the same order, bit for bit; the compiled one serves when it is built).

    Args:
        z: ``[z0, z1, z2]`` per joint.
        y0: Measured positions at the start of the period, rad.
        y1: Measured positions at its end, rad (interpolated linearly in between).
        v: Nominal acceleration held over the period, rad/s^2.
        gains: ``(lambda_2 L^(1/3), lambda_1 L^(1/2), lambda_0 L)`` per joint.
        tau: The substep, s.
        substeps: Substeps per period.

    Returns:
        The new ``[z0, z1, z2]`` per joint.
    """
    m = substeps
    out = []
    for (z0, z1, z2), a, b, vj, (k0, k1, k2) in zip(z, y0, y1, v, gains):
        slope = (b - a) / m
        for i in range(m):
            y = a + i * slope
            n0 = -k0 * _sgn_pow(z0 - y, 2.0 / 3.0) + z1
            n1 = -k1 * _sgn_pow(z1 - n0, 0.5) + z2
            # z2' = -k2 sign(z2 - n1), stepped implicitly (the set-valued sign): z2 lands on
            # n1 when a step of k2 tau reaches it, instead of chattering across it.
            gap = z2 - n1
            reach = k2 * tau
            z2_new = n1 if abs(gap) <= reach else z2 - math.copysign(reach, gap)
            z0, z1, z2 = z0 + tau * n0, z1 + tau * (n1 + vj), z2_new
        out.append([z0, z1, z2])
    return out


try:  # the compiled twin, when built (pyproject.toml's agents.observers._steps)
    from agents.observers._steps import levant_advance
except ImportError:
    levant_advance = levant_advance_py


class LevantDifferentiator(Observer):
    """Levant's robust exact differentiator, second order (Levant 1998, Automatica 34(3); 2003).

    The recursive form of Levant 2003 (Int. J. Control 76(9/10)) with its coefficients
    ``(lambda_2, lambda_1, lambda_0) = (2, 1.5, 1.1)``, applied to the part of ``y''`` the model
    does not know (the known input ``v`` is added on the velocity channel):

    - ``z0' = n0 = -lambda_2 L^(1/3) |z0 - y|^(2/3) sign(z0 - y) + z1``
    - ``z1' = n1 + v``, ``n1 = -lambda_1 L^(1/2) |z1 - n0|^(1/2) sign(z1 - n0) + z2``
    - ``z2' = -lambda_0 L sign(z2 - n1)``

    The errors ``(z0 - y, z1 - y', z2 - Psi)`` then obey Levant's error dynamics with the
    derivative ``f'''`` replaced by ``Psi'``: after a finite time ``z0 = y``, ``z1 = q'`` and
    ``z2 = Psi`` exactly, for any ``Psi`` with ``|Psi'| <= L``. So ``q^ = z0``, ``qd^ = z1``,
    ``q''^ = z2 + v`` and ``Psi^ = z2``.

    Equivalent bandwidth (the rule used here): ``L = Gamma lambda_d``, with ``Gamma`` the paper's
    robust gain (the bound of ``|Psi|``, eq. (9)). A perturbation of amplitude ``Gamma`` at
    ``lambda_d`` rad/s has ``|Psi'| = Gamma lambda_d``, so the differentiator is exact for every
    perturbation inside the envelope the SPO is designed for: amplitude up to ``Gamma``,
    frequency up to ``lambda_d``. It has no linear bandwidth; its describing function depends on
    the amplitude (only ``L/(A w)`` matters, by homogeneity), which the evaluation measures.
    ``tuning="bandwidth"`` is not defined for it (a ValueError says so).

    Discretisation: the right-hand side is discontinuous, so it is integrated by ``substeps``
    substeps per period (default 100: 60 kHz at the PUMA's 600 Hz) with the measurement
    interpolated linearly over the period, as the SPO's ``"foh"``: forward Euler on ``z0`` and
    ``z1``, and the set-valued (implicit) step on ``z2`` (it lands on ``n1`` rather than chatter
    across it). Measured, for the record: one Euler step per period is unusable (relative RMS
    error of ``Psi^`` on an SMCSPO run of SCARA-v0 33 %, of PUMA560-v0 330-550 %); on PUMA560-v0
    (5000 counts) it is 37-40 % at 20 substeps, 7-11 % at 100 (the default), and with ideal
    positions 23-27 % at 20, 7-8 % at 100, 5-7 % at 400. On a constant ``Psi`` the linear
    interpolation leaves a bias of about 2 % (29.4 for 30 rad/s^2 at 600 Hz; 100 and 1000
    substeps agree to 0.2 %): the chord has no curvature inside the period, and the
    differentiator settles on it. The period's substeps run in C (``agents.observers._steps``,
    with :func:`levant_advance_py` its bit-identical Python twin).

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: The frequency of the envelope above, rad/s.
        tuning: ``"poles"`` only.
        psi_bound: ``Gamma`` per joint, rad/s^2. Default: the paper's robust gain.
        lipschitz: ``L`` per joint directly (rad/s^3), overriding ``Gamma lambda_d``.
        substeps: Euler substeps per period.
    """

    tunings = ("poles",)
    bound_option = "psi_bound"
    bandwidth_rule = None
    noise_gain_method = "simulate"

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        psi_bound: ArrayLike | None = None,
        lipschitz: ArrayLike | None = None,
        substeps: int = 100,
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        if check_tuning(tuning) == "bandwidth":
            raise ValueError(
                f"tuning='bandwidth' is not defined for {self.name!r}: it is nonlinear and has no "
                "-3 dB bandwidth independent of the amplitude; use tuning='poles' (L = Gamma "
                "lambda_d) or pass lipschitz= explicitly"
            )
        self.tuning = tuning
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)):
            raise TypeError(f"substeps must be a positive integer, got {substeps!r}")
        if substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        self.substeps = int(substeps)
        if lipschitz is None:
            self.psi_bound = paper_robust_gain(nominal_model, psi_bound, self.n)
            self.lipschitz = self.psi_bound * self.lambda_d
        else:
            self.lipschitz = per_joint("lipschitz", lipschitz, self.n)
        lam2, lam1, lam0 = LEVANT_LAMBDAS
        self._k = [
            (lam2 * ell ** (1.0 / 3.0), lam1 * math.sqrt(ell), lam0 * ell)
            for ell in self.lipschitz.tolist()
        ]
        self._z = [[0.0, 0.0, 0.0] for _ in range(self.n)]

    def _reset(self, y: np.ndarray) -> None:
        self._z = [[float(yj), 0.0, 0.0] for yj in y]

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        self._z = levant_advance(
            self._z,
            y0.tolist(),
            y1.tolist(),
            v.tolist(),
            self._k,
            self.dt / self.substeps,
            self.substeps,
        )

    @property
    def q_hat(self) -> np.ndarray:
        """``z0``, rad."""
        return np.array([z[0] for z in self._z])

    @property
    def qd_hat(self) -> np.ndarray:
        """``z1``, rad/s."""
        return np.array([z[1] for z in self._z])

    @property
    def perturbation_hat(self) -> np.ndarray:
        """``z2``, rad/s^2."""
        return np.array([z[2] for z in self._z])


register_observer("hgo", HighGainObserver)
register_observer("levant", LevantDifferentiator)
