"""The linear observers behind the protocol: SO, SPO, ESO, DOB, TDE (the Kalman filter: ``kalman``).

Each is tuned from ``lambda_d`` (rad/s, one per joint): with ``tuning="poles"`` (the paper's
Section 9 rule) every pole of its error dynamics sits at ``-lambda_d`` (the Kalman filter: on the
circle of radius ``lambda_d``, see :class:`KalmanObserver`); with ``tuning="bandwidth"`` its
parameter ``omega`` is scaled so that the -3 dB bandwidth of ``Psi^/Psi`` equals the ESO's (and
the SPO's) at ``lambda_d``, ``lambda_d sqrt(2^(1/3) - 1) = 0.510 lambda_d``
(:func:`agents.observers.analysis.bandwidth_omega`). All but the TDE are integrated exactly over
each period with the measurement interpolated linearly (:class:`~agents.observers.base.
LinearObserver`), as the SPO's default ``"foh"``.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from agents.design import design, model_gains
from agents.observers.analysis import bandwidth_omega
from agents.observers.base import ArrayLike, LinearObserver, Observer, per_joint
from agents.observers.kalman_gains import kalman_unit_gains  # noqa: F401  (documented here)
from agents.observers.registry import register_observer
from agents.observers.sliding import SlidingObserver, SlidingPerturbationObserver

TUNINGS = ("poles", "bandwidth")


class TuningWarning(UserWarning):
    """``tuning="bandwidth"`` asked of an observer on which it changes nothing (SO, SPO, HGO)."""


def warn_same_tuning(name: str, why: str) -> None:
    """Warn that ``tuning="bandwidth"`` builds the same ``name`` observer as ``"poles"``."""
    warnings.warn(
        f"tuning='bandwidth' changes nothing for the {name!r} observer: {why}; it is the same "
        "observer as tuning='poles'",
        TuningWarning,
        stacklevel=3,
    )


def check_tuning(tuning: Any) -> str:
    """``tuning`` if it is one of :data:`TUNINGS`, else a ValueError naming it."""
    if tuning not in TUNINGS:
        raise ValueError(f"tuning must be one of {TUNINGS}, got {tuning!r}")
    return str(tuning)


def paper_robust_gain(nominal_model: Any, robust_gain: ArrayLike | None, n: int) -> np.ndarray:
    """``robust_gain`` per joint, defaulting to the paper's for ``nominal_model.robot``.

    An arm without paper gains uses its nominal model's ``default_gains`` (the Panda's, by the
    paper's procedure: ``smcspo_gym.envs.robots.PANDA_GAINS``).
    """
    if robust_gain is None:
        robot = getattr(nominal_model, "robot", None)
        robust_gain = model_gains(nominal_model).get("robust_gain")
        if robust_gain is None:
            raise ValueError(
                f"no paper robust gain (bound of |Psi|, eq. (9)) for robot {robot!r}: pass "
                "robust_gain= explicitly"
            )
    return per_joint("robust_gain", robust_gain, n)


def _omega(obs: Observer, tuning: str) -> np.ndarray:
    if check_tuning(tuning) == "poles":
        return obs.lambda_d.copy()
    return np.array([bandwidth_omega(obs.name, lam, obs.dt) for lam in obs.lambda_d])


# ---------------------------------------------------------------------------- SO and SPO


class SlidingProtocolObserver(Observer):
    """The SO (eq. (15)) or the SPO (eqs. (21)-(22)) behind the protocol.

    A thin wrapper of :class:`~agents.observers.sliding.SlidingObserver` or
    :class:`~agents.observers.sliding.SlidingPerturbationObserver` (``.core``), designed by
    :func:`agents.design` (eq. (43): ``k1/eps_o = 3 lambda_d``, ``k2/k1 = lambda_d``,
    ``alpha3 = sqrt(lambda_d/3)``, every pole of eq. (42) at ``-lambda_d``). The core gets the
    same nominal accelerations and measurements as inside SMCSPO, so its estimates are the same.
    ``tuning="bandwidth"`` changes nothing, and says so in a :class:`TuningWarning` (accepted,
    not refused, so that a table of every observer under both rules, as
    :mod:`smcspo_gym.evaluation.observers` draws, has the SO and SPO rows): the SPO inside its
    boundary layer is the ESO at ``w = lambda_d``, the reference bandwidth itself, and the SO
    has no ``Psi^`` whose bandwidth could be equalised.

    Args:
        nominal_model: ``I(q)``, used for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: Pole location, rad/s.
        tuning: ``"poles"`` or ``"bandwidth"`` (no effect here, with a
            :class:`TuningWarning`).
        robust_gain: ``k2 = Gamma``, an upper bound of ``|Psi|`` (eq. (9)), rad/s^2. Default:
            the paper's for ``nominal_model.robot``.
        discretisation: The core's, ``"foh"`` (default), ``"zoh"`` or ``"euler"``.
    """

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        robust_gain: ArrayLike | None = None,
        discretisation: str = "foh",
        *,
        perturbation: bool = True,
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        self.name = "spo" if perturbation else "so"
        if check_tuning(tuning) == "bandwidth":
            warn_same_tuning(
                self.name,
                "inside its boundary layer the SPO is the ESO at w = lambda_d, the reference "
                "bandwidth itself"
                if perturbation
                else "the SO has no perturbation estimate whose bandwidth could be equalised",
            )
        self.gains = design(self.lambda_d, paper_robust_gain(nominal_model, robust_gain, self.n))
        cls = SlidingPerturbationObserver if perturbation else SlidingObserver
        self.core: SlidingObserver = cls(self.gains, self.dt, discretisation)

    bound_option = "robust_gain"
    linear = True
    response = "rational"
    bandwidth_rule = "same"

    @classmethod
    def error_polynomials(cls, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Inside the boundary layer the SPO is the ESO at ``w``: eq. (45)."""
        return ExtendedStateObserver.error_polynomials(w)

    def _reset(self, y: np.ndarray) -> None:
        self.core.reset(y)

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        self.core.update(y1, v.tolist())

    @property
    def q_hat(self) -> np.ndarray:
        """``x1^``, rad."""
        return self.core.q_hat

    @property
    def qd_hat(self) -> np.ndarray:
        """``x2^``, rad/s."""
        return self.core.qd_hat

    @property
    def perturbation_hat(self) -> np.ndarray:
        """``Psi^`` of eq. (22) (zero for the SO), rad/s^2."""
        return self.core.perturbation_hat


class SPOProtocolObserver(SlidingProtocolObserver):
    """The SPO of eqs. (21)-(22) behind the protocol (``make("spo", ...)``)."""

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        robust_gain: ArrayLike | None = None,
        discretisation: str = "foh",
    ) -> None:
        super().__init__(
            nominal_model, dt, lambda_d, tuning, robust_gain, discretisation, perturbation=True
        )


class SOProtocolObserver(SlidingProtocolObserver):
    """The SO of eq. (15) behind the protocol (``make("so", ...)``): no ``Psi^``."""

    estimates_perturbation = False

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        robust_gain: ArrayLike | None = None,
        discretisation: str = "foh",
    ) -> None:
        super().__init__(
            nominal_model, dt, lambda_d, tuning, robust_gain, discretisation, perturbation=False
        )

    @classmethod
    def error_polynomials(cls, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``D = s^2 + 3w s + 3w^2``, no ``Psi^``, ``x2~/Psi = -(s + 3w)/D``: eq. (46)."""
        return np.array([1.0, 3.0 * w, 3.0 * w * w]), np.array([0.0]), np.array([-1.0, -3.0 * w])


# ---------------------------------------------------------------------------- ESO


class ExtendedStateObserver(LinearObserver):
    """The linear extended state observer in Gao's bandwidth form (Gao 2003; Han 2009).

    For ``y'' = Psi + b0 u`` with ``b0 = I_nom(q)^-1`` (so ``b0 u = v``) and ``e = y - z1``:
    ``z1' = z2 + beta1 e``, ``z2' = z3 + v + beta2 e``, ``z3' = beta3 e``, with
    ``beta = (3 w, 3 w^2, w^3)`` and ``w = lambda_d`` (Gao 2003, eq. (23)'s bandwidth
    parameterisation): the characteristic polynomial of the error is ``(s + w)^3``, every pole at
    ``-lambda_d``. ``z3 = Psi^`` (rad/s^2), ``z2 = qd^``.

    Its transfer functions (:mod:`agents.observers.analysis`): ``Psi^/Psi = w^3/(s + w)^3`` and
    ``x2~/Psi = -s (s + 3w)/(s + w)^3``, eq. (45): inside its boundary layer the SPO's error
    dynamics are this ESO's at ``w = lambda_d``.

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: ``w``, rad/s.
        tuning: ``"poles"`` (``w = lambda_d``) or ``"bandwidth"`` (the same here: the ESO sets
            the reference bandwidth).
    """

    n_states = 3
    linear = True
    response = "rational"
    bandwidth_rule = "same"

    @classmethod
    def error_gains(cls, w: float) -> tuple[float, float, float]:
        """``(l1, l2, l3)`` of the error polynomial at parameter ``w``: ``(3w, 3w^2, w^3)``."""
        return 3.0 * w, 3.0 * w * w, w**3

    @classmethod
    def error_polynomials(cls, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``D = s^3 + l1 s^2 + l2 s + l3``, ``Psi^/Psi = l3/D``, ``x2~/Psi = -s (s + l1)/D``.

        With the ESO's gains, ``D = (s + w)^3`` and ``x2~/Psi`` is eq. (45).
        """
        l1, l2, l3 = cls.error_gains(w)
        return np.array([1.0, l1, l2, l3]), np.array([l3]), np.array([-1.0, -l1, 0.0])

    def __init__(
        self, nominal_model: Any, dt: float, lambda_d: ArrayLike, tuning: str = "poles"
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        self.tuning = check_tuning(tuning)
        self.omega = _omega(self, tuning)
        self._build()

    def gains(self, j: int) -> tuple[float, float, float]:
        """``(beta1, beta2, beta3)`` of joint ``j``."""
        w = float(self.omega[j])
        return 3.0 * w, 3.0 * w * w, w**3

    def continuous(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``z' = A z + B [y, v]``, ``Psi^ = z3``."""
        b1, b2, b3 = self.gains(j)
        a = np.array([[-b1, 1.0, 0.0], [-b2, 0.0, 1.0], [-b3, 0.0, 0.0]])
        b = np.array([[b1, 0.0], [b2, 1.0], [b3, 0.0]])
        return a, b, np.array([0.0, 0.0, 1.0]), 0.0


# ---------------------------------------------------------------------------- DOB


class DisturbanceObserver(LinearObserver):
    """A disturbance observer (Ohnishi) with a binomial Q-filter of relative degree 2.

    ``Psi^ = Q(s) [s^2 y - v]``, ``Q(s) = w^2/(s + w)^2``, with ``v = I_nom(q)^-1 u`` the nominal
    inverse (acceleration units): position only, so ``Q`` needs relative degree >= 2 to make
    ``Q s^2`` proper (Sariyildiz & Ohnishi 2014, "A guide to design disturbance observer", JDSMC
    136(2) 021011; a binomial is one of the low-order Q-filters it discusses). ``w = lambda_d``: the
    double pole of ``Q`` at ``-lambda_d``. Then ``Psi^/Psi = Q`` exactly.

    It is realised in an equivalent two-state observer form (derived here):
    ``z1' = z2 + 2w (y - z1)``, ``z2' = v + w^2 (y - z1)``, ``Psi^ = w^2 (y - z1)``.
    With ``e1 = y - z1``, ``e1'' + 2w e1' + w^2 e1 = Psi``, so ``Psi^ = w^2 e1 = Q Psi``, and
    ``z1`` is ``[(2w s + w^2) y + v]/(s + w)^2``, which gives ``Psi^ = Q (s^2 y - v)`` identically.
    The DOB estimates the perturbation; as usual for a DOB its position is the measurement,
    ``q^ = y``, and its velocity is the derivative of its filtered position,
    ``qd^ = z1' = z2 + 2w (y - z1)``, with ``x2~/Psi = -s/(s + w)^2`` (no steady-state offset;
    ``z2`` alone would carry ``-(s + 2w)/(s + w)^2``, an offset ``-2 Psi/w``).

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Sampling period, s.
        lambda_d: Q-filter pole, rad/s.
        tuning: ``"poles"`` (``w = lambda_d``) or ``"bandwidth"`` (``w`` such that
            ``|Q|`` is -3 dB at the ESO's bandwidth: ``w = 0.792 lambda_d``).
    """

    n_states = 2
    linear = True
    response = "rational"

    @classmethod
    def error_polynomials(cls, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``D = (s + w)^2``, ``Psi^/Psi = w^2/D``, ``x2~/Psi = -s/D``."""
        return np.array([1.0, 2.0 * w, w * w]), np.array([w * w]), np.array([-1.0, 0.0])

    def __init__(
        self, nominal_model: Any, dt: float, lambda_d: ArrayLike, tuning: str = "poles"
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        self.tuning = check_tuning(tuning)
        self.omega = _omega(self, tuning)
        self._build()

    def continuous(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """``z' = A z + B [y, v]``, ``Psi^ = w^2 (y - z1)``."""
        w = float(self.omega[j])
        a = np.array([[-2.0 * w, 1.0], [-w * w, 0.0]])
        b = np.array([[2.0 * w, 0.0], [w * w, 1.0]])
        return a, b, np.array([-w * w, 0.0]), w * w

    @property
    def q_hat(self) -> np.ndarray:
        """The measured position, rad."""
        return self._y.copy()

    @property
    def qd_hat(self) -> np.ndarray:
        """``z1' = z2 + 2w (y - z1)``, rad/s."""
        return self._z[:, 1] + 2.0 * self.omega * (self._y - self._z[:, 0])


# ---------------------------------------------------------------------------- TDE


class TimeDelayEstimator(Observer):
    """Time-delay estimation, Youcef-Toumi & Ito 1990 (JDSMC 112(1)).

    Youcef-Toumi & Ito, "A time delay controller for systems with unknown dynamics".

    ``Psi^(t) = q''(t - L) - I_nom^-1 u(t - L)`` with ``L`` one control period: the perturbation
    one sample ago. From positions only, ``q''(t - L)`` is the central second difference
    ``(y_k - 2 y_k-1 + y_k-2)/h^2``. With ``v`` held over each period this difference is exactly
    the triangle-weighted mean of ``q''`` over ``[t_k-2, t_k]``, whose nominal part is
    ``(v_k-1 + v_k-2)/2`` (``v`` jumps at ``t - L``, so ``I^-1 u(t - L)`` is its mean over the
    stencil). So ``Psi^_raw,k = (y_k - 2 y_k-1 + y_k-2)/h^2 - (v_k-1 + v_k-2)/2`` is the
    triangle-weighted mean of ``Psi`` centred at ``t - L``, with no further approximation:
    ``Psi^_raw/Psi = e^{-s h} [sin(w h/2)/(w h/2)]^2`` at ``s = j w``.

    Low-pass (documented, as the issue asks): the raw estimate amplifies a one-count encoder
    noise by ``sqrt(6)/h^2`` (rad/s^2 per rad), so ``Psi^`` is the raw estimate through a
    first-order low-pass with its pole at ``-lambda_d``, ``w/(s + w)``, discretised exactly for
    the raw value held over the period just ended: ``Psi^_k = a Psi^_k-1 + (1 - a) Psi^_raw,k``,
    ``a = e^{-w h}``. ``lowpass=False`` gives the raw TDE.

    ``qd^_k = (y_k - y_k-1)/h + (h/2)(v_k-1 + Psi^_raw,k)``: the end-of-period velocity for a
    constant acceleration over the period. ``q^ = y``. The first update (no ``y_k-2`` yet) gives
    ``Psi^_raw = 0``.

    Args:
        nominal_model: ``I(q)``, for ``v = I^-1 u``.
        dt: Control period ``L = h``, s.
        lambda_d: Low-pass pole ``w``, rad/s.
        tuning: ``"poles"`` (``w = lambda_d``) or ``"bandwidth"`` (``w`` such that the filtered
            ``Psi^/Psi`` is -3 dB at the ESO's bandwidth).
        lowpass: Apply the low-pass (default True).
    """

    response = "discrete"
    bandwidth_rule = "bisect"

    @classmethod
    def discrete_response(
        cls, omega: float, freq: np.ndarray, dt: float, lowpass: bool = True
    ) -> np.ndarray:
        """``e^{-j w h} sinc^2(w h/2) (1 - a)/(1 - a e^{-j w h})``, ``a = e^{-omega h}``."""
        x = 0.5 * freq * dt
        sinc = np.where(x == 0.0, 1.0, np.sin(x) / np.where(x == 0.0, 1.0, x))
        z_inv = np.exp(-1j * freq * dt)
        a = math.exp(-omega * dt) if lowpass else 0.0
        return z_inv * sinc**2 * (1.0 - a) / (1.0 - a * z_inv)

    def __init__(
        self,
        nominal_model: Any,
        dt: float,
        lambda_d: ArrayLike,
        tuning: str = "poles",
        lowpass: bool = True,
    ) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        if not isinstance(lowpass, (bool, np.bool_)):
            raise TypeError(f"lowpass must be True or False, got {lowpass!r}")
        self.tuning = check_tuning(tuning)
        self.lowpass = bool(lowpass)
        self.omega = _omega(self, tuning)
        self._a = np.exp(-self.omega * self.dt) if self.lowpass else np.zeros(self.n)
        # Plain floats on the hot path: the same elementwise operations as on arrays, bit for bit.
        self._a_list = self._a.tolist()
        self._reset(np.zeros(self.n))

    def _reset(self, y: np.ndarray) -> None:
        zeros = [0.0] * self.n
        self._y1 = y.tolist()  # y_k
        self._y2: list[float] | None = None  # y_k-1
        self._v1: list[float] | None = None  # v_k-1
        self._psi = zeros
        self._raw = zeros
        self._qd = zeros

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        h = self.dt
        h2 = h * h
        y0l, y1l, vl = y0.tolist(), y1.tolist(), v.tolist()
        if self._y2 is None or self._v1 is None:
            raw = [0.0] * self.n
        else:
            raw = [
                (b - 2.0 * a + c) / h2 - 0.5 * (vj + v1)
                for a, b, c, vj, v1 in zip(y0l, y1l, self._y2, vl, self._v1)
            ]
        self._raw = raw
        self._psi = [a * p + (1.0 - a) * r for a, p, r in zip(self._a_list, self._psi, raw)]
        self._qd = [(b - a) / h + 0.5 * h * (vj + r) for a, b, vj, r in zip(y0l, y1l, vl, raw)]
        self._y2, self._y1, self._v1 = y0l, y1l, vl

    @property
    def q_hat(self) -> np.ndarray:
        """The measured position, rad."""
        return np.array(self._y1)

    @property
    def qd_hat(self) -> np.ndarray:
        """End-of-period velocity from the last difference and acceleration, rad/s."""
        return np.array(self._qd)

    @property
    def perturbation_hat(self) -> np.ndarray:
        """The (low-passed) one-sample-old perturbation, rad/s^2."""
        return np.array(self._psi)

    def estimate_lists(self) -> tuple[list[float], list[float], list[float]]:
        """``q_hat``, ``qd_hat`` and ``perturbation_hat`` as plain floats (the laws' hot path)."""
        return list(self._y1), list(self._qd), list(self._psi)


register_observer("so", SOProtocolObserver)
register_observer("spo", SPOProtocolObserver)
register_observer("eso", ExtendedStateObserver)
register_observer("dob", DisturbanceObserver)
register_observer("tde", TimeDelayEstimator)
