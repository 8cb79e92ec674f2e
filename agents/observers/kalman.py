"""The steady-state Kalman filter behind the protocol (:class:`KalmanObserver`, ``"kalman"``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from agents.observers.base import ArrayLike, per_joint
from agents.observers.kalman_gains import kalman_unit_gains
from agents.observers.linear import ExtendedStateObserver
from agents.observers.registry import register_observer


class KalmanObserver(ExtendedStateObserver):
    """Steady-state Kalman filter on the double integrator with a random-walk perturbation state.

    The model is the ESO's plant, ``q'' = v + Psi``, ``Psi' = w_psi`` (white, intensity
    ``q_psi``), with the encoder read as ``y = q + n``. The measurement noise is the encoder's
    quantisation: variance ``R = Delta^2/12`` per sample for a resolution ``Delta`` (rad per
    count), i.e. the white-noise intensity ``r = R dt`` of the sampled sensor. The steady-state
    gain depends on ``q_psi/r`` only; the fair tuning rule sets ``q_psi = r lambda_d^6``. Then the
    continuous filter Riccati equation (Kalman-Bucy; solved in :func:`kalman_unit_gains`) gives
    ``L = (2 w, 2 w^2, w^3)`` with ``w = (q_psi/r)^(1/6) = lambda_d``: the error poles are the
    third-order Butterworth pattern on the circle of radius ``lambda_d`` (``-w`` and
    ``w (-1/2 +- j sqrt(3)/2)``), which is this filter's equivalent of "all poles at
    ``-lambda_d``" (a random walk on ``Psi`` alone cannot place a triple real pole; that needs
    process noise ``3 w^2 r``, ``3 w^4 r`` on position and velocity too, and gives back the
    ESO). ``Psi^/Psi = w^3/(s^3 + 2 w s^2 + 2 w^2 s + w^3)``: -3 dB exactly at ``w``.

    The continuous steady-state filter is discretised exactly with the measurement interpolated
    linearly (as the ESO), rather than run as a discrete Kalman filter, so that its analytic
    transfer function is the one the measurements follow.

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: ``w``, rad/s.
        tuning: ``"poles"`` (``w = lambda_d``) or ``"bandwidth"`` (``w = 0.510 lambda_d``, the
            ESO's -3 dB bandwidth).
        resolution: Encoder resolution ``Delta`` per joint, rad (one count). It sets ``R`` and
            ``q_psi`` (reported in :attr:`covariances`), not the gain. Default: 1 rad (only
            the ratio matters).
    """

    resolution_option = "resolution"
    bandwidth_rule = "scale"

    @classmethod
    def error_gains(cls, w: float) -> tuple[float, float, float]:
        """``(2w, 2w^2, w^3)``: the Riccati solution at ``q/r = 1`` (:func:`kalman_unit_gains`)."""
        l1, l2, l3 = (g * w**i for i, g in enumerate(kalman_unit_gains().tolist(), 1))
        return l1, l2, l3

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        resolution: ArrayLike | None = None,
    ) -> None:
        self._unit = kalman_unit_gains()
        super().__init__(nominal_model, dt, lambda_d, tuning)
        delta = (
            np.ones(self.n) if resolution is None else per_joint("resolution", resolution, self.n)
        )
        big_r = delta**2 / 12.0
        r = big_r * self.dt
        #: ``R`` (rad^2 per sample), ``r = R dt`` (rad^2 s) and ``q_psi = r w^6`` ((rad/s^3)^2 s).
        self.covariances = {"R": big_r, "r": r, "q_psi": r * self.omega**6}

    def gains(self, j: int) -> tuple[float, float, float]:
        """``(L1, L2, L3) = (2 w, 2 w^2, w^3)`` (from the Riccati solution, scaled by ``w``)."""
        w = float(self.omega[j])
        l1, l2, l3 = self._unit
        return float(l1) * w, float(l2) * w * w, float(l3) * w**3


register_observer("kalman", KalmanObserver)
