"""The one observer protocol: ``reset(q0)``, ``update(q_meas, u) -> Estimate``.

Every observer of :mod:`agents.observers` estimates, per joint, the position, the velocity and
the lumped perturbation ``Psi`` of eq. (13), ``q'' = I_nom(q)^-1 u + Psi``, from the measured
positions and the applied torques alone. ``update`` is given the torque held over the period that
just ended; the observer turns it into the nominal acceleration ``v = I_nom(q_prev)^-1 u`` at the
position measured when that torque was computed (eq. (12) with ``B = I^-1``), then advances one
period. :meth:`Observer.update_accel` takes ``v`` directly (a controller that computed ``u`` from
``v`` passes ``v``, exactly as SMCSPO feeds its SPO).

:class:`LinearObserver` is the shared machinery of the linear ones: a continuous observer
``z' = A z + B [y, v]`` discretised exactly over each period with ``v`` held (zero-order hold) and
the measurement ``y`` interpolated linearly between the previous and the current sample
(first-order hold), the same discretisation as the SPO's default ``"foh"`` (see
:mod:`agents.observers.sliding`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.inertia import solver_for
from agents.observers.sliding import expm
from agents.validation import per_joint_array

ArrayLike = float | Sequence[float] | np.ndarray

#: The largest ``lambda_d * dt``: a pole beyond the Nyquist frequency ``pi/dt`` has no meaning
#: for an observer sampled at ``dt``. Measured at 600 Hz on a ramp (relative error of the ESO's
#: ``qd_hat``, exact discretisation): 4e-11 at 0.05 (the paper's PUMA gains, lambda_d = 50),
#: 1.6e-6 at pi, 3e-4 at 10, NaN from about 1e4 (the matrix exponential of entries up to
#: ``(lambda_d dt)^3`` loses every digit; the Kalman filter's ``qd_hat`` was -0.92 for a true
#: 0.06 at ``lambda_d = 1e6``).
MAX_LAMBDA_DT = math.pi


@dataclass(frozen=True)
class Estimate:
    """An observer's latest output, arrays of shape (n,).

    Attributes:
        q_hat: Position estimate ``x1^``, rad.
        qd_hat: Velocity estimate ``x2^``, rad/s.
        perturbation_hat: Perturbation estimate ``Psi^``, rad/s^2 (zero for the SO).
        s_hat: Estimated sliding function ``s^`` of eq. (31), rad/s: set by SMCSPO only,
            ``None`` for a bare observer.
    """

    q_hat: np.ndarray
    qd_hat: np.ndarray
    perturbation_hat: np.ndarray
    s_hat: np.ndarray | None = None

    def __getitem__(self, key: str) -> np.ndarray | None:
        return getattr(self, key)


def check_model(nominal_model: Any) -> int:
    """The number of joints of a nominal model, or a TypeError naming what it lacks."""
    n = getattr(nominal_model, "n_joints", None)
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 1:
        raise TypeError(
            "nominal_model must have a positive integer n_joints and inertia(q), got "
            f"{type(nominal_model).__name__} with n_joints={n!r}"
        )
    if not callable(getattr(nominal_model, "inertia", None)):
        raise TypeError(
            f"nominal_model must have an inertia(q) method, {type(nominal_model).__name__} has none"
        )
    return int(n)


def check_dt(dt: Any) -> float:
    """A positive finite sampling period, or a ValueError/TypeError naming it."""
    if isinstance(dt, (bool, str)) or not isinstance(dt, (int, float, np.floating, np.integer)):
        raise TypeError(f"dt must be a number of seconds, got {type(dt).__name__} {dt!r}")
    if not (math.isfinite(float(dt)) and dt > 0):
        raise ValueError(f"dt must be a positive sampling period in seconds, got {dt!r}")
    return float(dt)


def per_joint(name: str, value: Any, n: int) -> np.ndarray:
    """``value`` (a number, or one per joint) as a positive finite array of shape (n,).

    :func:`agents.validation.per_joint`'s check (``"positive"``): its messages name the field,
    the joint and the value; anything but numbers is a
    :class:`~agents.validation.PerJointTypeError` (a ``TypeError``).
    """
    return per_joint_array(name, value, n, "positive")


def check_sampling(name: str, lambda_d: np.ndarray, dt: float) -> None:
    """Refuse a ``lambda_d`` beyond the Nyquist frequency ``pi/dt`` (:data:`MAX_LAMBDA_DT`).

    Raises:
        ValueError: Naming the joint, ``lambda_d * dt`` and the largest ``lambda_d`` allowed.
    """
    products = lambda_d * dt
    j = int(np.argmax(products))
    if products[j] > MAX_LAMBDA_DT:
        raise ValueError(
            f"{name or 'the'} observer: lambda_d * dt = {products[j]:.4g} (joint {j}: lambda_d "
            f"{lambda_d[j]:g} rad/s at dt {dt:g} s) exceeds pi: a pole beyond the Nyquist "
            f"frequency pi/dt = {MAX_LAMBDA_DT / dt:.6g} rad/s cannot be represented by an "
            "observer sampled at dt (its exact discretisation loses its accuracy there, and "
            "overflows to NaN further on); lower lambda_d or the sampling period"
        )


def solve_small(a: list[list[float]], b: list[float]) -> list[float]:
    """``a^-1 b`` for a small dense matrix, by Gaussian elimination with partial pivoting.

    Plain floats: for the 2x2 and 3x3 nominal inertias this is several times faster than
    ``numpy.linalg.solve``.

    Raises:
        ValueError: If ``a`` is singular.
    """
    n = len(b)
    m = [list(row) + [bi] for row, bi in zip(a, b)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(m[r][col]))
        if m[piv][col] == 0.0:
            raise ValueError(f"the nominal inertia matrix is singular: {a}")
        m[col], m[piv] = m[piv], m[col]
        pivot_row = m[col]
        for r in range(col + 1, n):
            f = m[r][col] / pivot_row[col]
            if f != 0.0:
                row = m[r]
                for c in range(col, n + 1):
                    row[c] -= f * pivot_row[c]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        acc = m[r][n]
        for c in range(r + 1, n):
            acc -= m[r][c] * x[c]
        x[r] = acc / m[r][r]
    return x


class Observer:
    """Base of the protocol: the nominal inverse, the sample bookkeeping and the estimate.

    Subclasses implement :meth:`_reset` and :meth:`_advance` and the three estimate arrays, and
    declare as class attributes what the laws, the analysis and the evaluation need to know of
    them (:mod:`agents.observers.registry`: nothing dispatches on an observer's name):

    - ``tunings``: the tuning rules it accepts (``("poles", "bandwidth")``, or ``("poles",)``);
    - ``bound_option``: the option a law's robust gain goes to (the SPO's ``robust_gain``, the
      HGO's ``psi_max``, ...), or ``None``;
    - ``resolution_option``: the option that takes the encoder's resolution, or ``None``;
    - ``estimates_perturbation``: ``False`` for an observer whose ``Psi^`` is always zero;
    - ``linear``: linear with a rational transfer function (:data:`LINEAR_NAMES`);
    - ``response``: ``"rational"`` (:meth:`error_polynomials`), ``"discrete"``
      (:meth:`discrete_response`) or ``None`` (nonlinear: no transfer function);
    - ``bandwidth_rule``: how ``tuning="bandwidth"`` sets its parameter: ``"same"``
      (``lambda_d``), ``"scale"`` (by its -3 dB bandwidth at 1 rad/s), ``"bisect"`` (solved
      on its discrete response), or ``None`` (not defined);
    - ``noise_gain_method``: ``"impulse"`` (exact, linear) or ``"simulate"`` (seeded noise).

    Attributes:
        name: The observer's name in :data:`agents.observers.NAMES` (set by
            :func:`~agents.observers.registry.register_observer`).
        n: Number of joints.
        dt: Sampling period, s.
        lambda_d: The pole location (or equivalent bandwidth) it was tuned from, rad/s.
        omega: The parameter actually used (``lambda_d`` with ``tuning="poles"``), rad/s.
    """

    name = ""
    tunings: tuple[str, ...] = ("poles", "bandwidth")
    bound_option: str | None = None
    resolution_option: str | None = None
    estimates_perturbation = True
    linear = False
    response: str | None = None
    bandwidth_rule: str | None = "scale"
    noise_gain_method = "impulse"

    @classmethod
    def error_polynomials(cls, w: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(D, N_psi, N_x2)``: ``Psi^/Psi = N_psi/D`` and ``x2~/Psi = N_x2/D`` at parameter ``w``.

        Coefficients in decreasing powers of ``s``. Only for ``response == "rational"``.
        """
        raise ValueError(f"the {cls.name!r} observer has no rational transfer function")

    @classmethod
    def discrete_response(
        cls, omega: float, freq: np.ndarray, dt: float, lowpass: bool = True
    ) -> np.ndarray:
        """``Psi^/Psi`` at the angular frequencies ``freq``; only for ``response == "discrete"``."""
        raise ValueError(f"the {cls.name!r} observer has no discrete frequency response")

    def __init__(self, nominal_model: Any, dt: float, lambda_d: ArrayLike) -> None:
        self.n = check_model(nominal_model)
        self.nominal_model = nominal_model
        self._solver = solver_for(nominal_model)  # I(q) and its factor, once per q
        self.dt = check_dt(dt)
        self.lambda_d = per_joint("lambda_d", lambda_d, self.n)
        check_sampling(self.name, self.lambda_d, self.dt)
        self.omega = self.lambda_d.copy()
        self._y_prev: np.ndarray | None = None

    # ------------------------------------------------------------------ protocol
    def reset(self, q0: ArrayLike) -> Estimate:
        """Start at the measured position ``q0`` (zero velocity and perturbation estimates)."""
        y = self._check_q(q0, "q0")
        self._y_prev = y
        self._reset(y)
        return self.estimate

    def update(self, q_meas: ArrayLike, u: ArrayLike) -> Estimate:
        """Advance one period to the measurement ``q_meas``, with ``u`` held over it.

        Args:
            q_meas: The positions measured at the end of the period, rad.
            u: The torque applied over the period that just ended, N*m.

        Returns:
            The estimate at the new sample.
        """
        if self._y_prev is None:
            raise RuntimeError(f"{self.name} observer: call reset(q0) before update()")
        u_arr = self._check_vector(u, "u")
        v = self._solver.solve(self._y_prev, u_arr.tolist())
        return self.update_accel(q_meas, np.array(v))

    def update_accel(self, q_meas: ArrayLike, v: ArrayLike) -> Estimate:
        """As :meth:`update`, given the nominal acceleration ``v = I_nom^-1 u`` (rad/s^2)."""
        self.advance_accel(q_meas, v)
        return self.estimate

    def advance_accel(self, q_meas: ArrayLike, v: ArrayLike) -> None:
        """:meth:`update_accel` without building the :class:`Estimate` (the laws' hot path).

        Read the estimate after it with :meth:`estimate_lists` (or :attr:`estimate`).
        """
        if self._y_prev is None:
            raise RuntimeError(f"{self.name} observer: call reset(q0) before update()")
        y = self._check_q(q_meas, "q_meas")
        v_arr = self._check_vector(v, "v")
        self._advance(self._y_prev, y, v_arr)
        self._y_prev = y

    def estimate_lists(self) -> tuple[list[float], list[float], list[float]]:
        """``q_hat``, ``qd_hat`` and ``perturbation_hat`` as plain floats (the laws' hot path)."""
        return self.q_hat.tolist(), self.qd_hat.tolist(), self.perturbation_hat.tolist()

    @property
    def estimate(self) -> Estimate:
        """The latest ``q_hat``, ``qd_hat`` and ``perturbation_hat``."""
        return Estimate(self.q_hat, self.qd_hat, self.perturbation_hat)

    # ------------------------------------------------------------------ to implement
    def _reset(self, y: np.ndarray) -> None:
        raise NotImplementedError

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        raise NotImplementedError

    @property
    def q_hat(self) -> np.ndarray:
        """Position estimate, rad."""
        raise NotImplementedError

    @property
    def qd_hat(self) -> np.ndarray:
        """Velocity estimate, rad/s."""
        raise NotImplementedError

    @property
    def perturbation_hat(self) -> np.ndarray:
        """Perturbation estimate ``Psi^``, rad/s^2."""
        raise NotImplementedError

    # ------------------------------------------------------------------ helpers
    def _check_vector(self, value: ArrayLike, name: str) -> np.ndarray:
        if type(value) is np.ndarray and value.shape == (self.n,) and value.dtype == np.float64:
            if math.isfinite(sum(value.tolist())):  # the fast path: a valid float vector
                return value
        arr = np.asarray(value, dtype=float)
        if arr.shape != (self.n,):
            raise ValueError(
                f"{self.name} observer: {name} must have one value per joint "
                f"(shape ({self.n},)), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{self.name} observer: {name} has non-finite entries: {arr}")
        return arr

    def _check_q(self, value: ArrayLike, name: str) -> np.ndarray:
        return self._check_vector(value, name).copy()


class LinearObserver(Observer):
    """A linear observer ``z' = A z + B [y, v]``, discretised exactly (FOH on y, ZOH on v).

    Per joint, the continuous matrices come from :meth:`continuous`; the outputs are
    ``q_hat = z[0]``, ``qd_hat = z[1]`` and ``perturbation_hat = c_psi . z + d_psi y``.

    Over a period ``[t_k, t_k+1]`` with ``y(t) = y_k + (t - t_k)/h (y_k+1 - y_k)`` and ``v``
    held, the exact solution is ``z_k+1 = Phi z_k + G0 [y_k, v] + G1 (y_k+1 - y_k)`` with
    ``Phi = e^{Ah}``, ``G0 = int_0^h e^{A s} ds B`` and
    ``G1 = int_0^h e^{A(h-s)} (s/h) ds B[:, 0]``, all read off one matrix exponential of the
    augmented system, as for the SPO.
    """

    n_states = 3

    def __init__(self, nominal_model: Any, dt: float, lambda_d: ArrayLike) -> None:
        super().__init__(nominal_model, dt, lambda_d)
        self._z = np.zeros((self.n, self.n_states))
        self._y = np.zeros(self.n)

    def _build(self) -> None:
        """Discretise every joint's observer (call once ``omega`` is set)."""
        m, h = self.n_states, self.dt
        rows = np.zeros((self.n, m, m + 3))
        self._c_psi = np.zeros((self.n, m))
        self._d_psi = np.zeros(self.n)
        self._a = np.zeros((self.n, m, m))
        self._b = np.zeros((self.n, m, 2))
        for j in range(self.n):
            a, b, c_psi, d_psi = self.continuous(j)
            self._a[j], self._b[j] = a, b
            self._c_psi[j], self._d_psi[j] = c_psi, d_psi
            big = np.zeros((m + 4, m + 4))
            big[:m, :m] = a * h
            big[:m, m : m + 2] = b * h
            big[m : m + 2, m + 2 :] = np.eye(2)
            e = expm(big)
            rows[j, :, :m] = e[:m, :m]
            rows[j, :, m : m + 2] = e[:m, m : m + 2]
            rows[j, :, m + 2] = e[:m, m + 2]
        self._rows = rows

    def continuous(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Joint ``j``'s ``A`` (m, m), ``B`` (m, 2) on ``[y, v]``, ``c_psi`` (m,) and ``d_psi``."""
        raise NotImplementedError

    def discrete(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint ``j``'s exact discrete step: ``Phi`` (m, m), ``G0`` (m, 2), ``G1`` (m,)."""
        m = self.n_states
        r = self._rows[j]
        return r[:, :m].copy(), r[:, m : m + 2].copy(), r[:, m + 2].copy()

    def _reset(self, y: np.ndarray) -> None:
        m = self.n_states
        self._z = np.zeros((self.n, m))
        self._z[:, 0] = y
        self._y = y
        # Preallocated: the stacked [z, y0, v, y1 - y0] and the next state (swapped each step).
        self._stacked = np.empty((self.n, m + 3))
        self._z_next = np.empty((self.n, m))

    def _advance(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> None:
        m = self.n_states
        stacked = self._stacked
        stacked[:, :m] = self._z
        stacked[:, m] = y0
        stacked[:, m + 1] = v
        np.subtract(y1, y0, out=stacked[:, m + 2])
        # The same einsum as on a fresh array (its bits), written into the spare state.
        z_next = np.einsum("jab,jb->ja", self._rows, stacked, out=self._z_next)
        self._z_next, self._z = self._z, z_next
        self._y = y1

    @property
    def state(self) -> np.ndarray:
        """The observer state, shape (n, n_states)."""
        return self._z.copy()

    @property
    def q_hat(self) -> np.ndarray:
        """Position estimate ``z[0]``, rad."""
        return self._z[:, 0].copy()

    @property
    def qd_hat(self) -> np.ndarray:
        """Velocity estimate ``z[1]``, rad/s."""
        return self._z[:, 1].copy()

    @property
    def perturbation_hat(self) -> np.ndarray:
        """Perturbation estimate ``c_psi . z + d_psi y``, rad/s^2."""
        return np.einsum("ja,ja->j", self._c_psi, self._z) + self._d_psi * self._y
