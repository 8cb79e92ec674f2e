"""The sliding observer (SO, eq. (15)) and the sliding perturbation observer (SPO, eqs. (21)-(22)).

Both estimate, per joint, the position ``x1`` and velocity ``x2`` from the measured position
alone; the SPO also estimates the perturbation ``Psi`` of eq. (13),
``x1'' = alpha3 u_bar + Psi``. The input of both is the nominal acceleration ``v = alpha3 u_bar``
(``I(q)^-1 u`` for a torque ``u``). The switching terms use the saturation of eq. (27) with
boundary layer ``eps_o``, and the attractivity gains ``alpha1 = alpha2 = 0`` (Section 4.4).

Discretisation
--------------
Between two samples the control is held (zero-order hold) and the position moves smoothly.
Inside the boundary layer the observer is linear, so it can be integrated exactly over a sample
period. Three choices are offered (``discretisation=``), compared in
``tests/controllers/test_observers.py::test_discretisation_choices``:

- ``"foh"`` (default): exact integration with the measurement interpolated linearly between the
  previous and the current sample (first-order hold). It is causal because the observer is
  advanced to the current sample only once that sample is read. This is the consistent choice:
  on SCARA-v0 the measured ``x2~`` and ``s`` follow eqs. (45) and (48) to about 1 %.
- ``"zoh"``: exact integration with the previous measurement held over the period. It lags the
  measurement by half a sample.
- ``"euler"``: one forward-Euler step, the naive choice.

When ``|x1~|`` leaves the boundary layer during a period (the saturated, reaching regime), that
period is integrated by RK4 substeps of the nonlinear equations instead.
"""

from __future__ import annotations

import math

import numpy as np

from agents.design import Gains

DISCRETISATIONS = ("foh", "zoh", "euler")


def sliding_linear_step_py(
    z: list[list[float]],
    y0: list[float],
    y1: list[float],
    v: list[float],
    rows: list[list[list[float]]],
    eps: list[float],
) -> list[list[float]] | None:
    """The SO's or SPO's exact (or Euler) step inside the boundary layer, as plain floats.

    ``z <- Phi z + Gamma0 [y0, v] + Gamma1 [y1 - y0, 0]`` per joint: row ``i`` of ``rows[j]``
    holds state ``i``'s coefficients of ``[z..., y0, v, y1 - y0]``, and each sum runs left to
    right from ``0.0``. The Python twin of the compiled ``agents.observers._steps`` one (the same
    operations in the same order, bit for bit), which serves when it is built.

    Args:
        z: The state per joint, 2 (SO) or 3 (SPO) floats.
        y0: Measured positions at the start of the period, rad.
        y1: Measured positions at its end, rad.
        v: Nominal acceleration held over the period, rad/s^2.
        rows: Per joint, one row per state.
        eps: The boundary layer ``eps_o`` per joint, rad.

    Returns:
        The new state, one list per joint, or ``None`` if ``|x1~|`` is outside the boundary
        layer at either end of the period, where the linear step does not hold.
    """
    z_new = []
    for zj, y0j, vj, y1j, e, block in zip(z, y0, v, y1, eps, rows):
        if abs(zj[0] - y0j) > e:
            return None
        inputs = [*zj, y0j, vj, y1j - y0j]
        new = []
        for i, row in enumerate(block):
            acc = 0.0
            for coefficient, x in zip(row, inputs):
                acc = acc + coefficient * x
            if i == 0 and abs(acc - y1j) > e:
                return None
            new.append(acc)
        z_new.append(new)
    return z_new


try:  # the compiled twin, when built (pyproject.toml's agents.observers._steps)
    from agents.observers._steps import sliding_linear_step
except ImportError:
    sliding_linear_step = sliding_linear_step_py


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small dense matrices)."""
    norm = float(np.max(np.sum(np.abs(a), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    scaled = a / (2.0**squarings)
    result = np.eye(len(a))
    term = np.eye(len(a))
    for k in range(1, 30):
        term = term @ scaled / k
        result = result + term
        if float(np.max(np.abs(term))) < 1e-18 * float(np.max(np.abs(result))):
            break
    for _ in range(squarings):
        result = result @ result
    return result


class SlidingObserver:
    """The sliding observer, eq. (15), with ``alpha1 = alpha2 = 0`` and saturation (27).

    ``dx1^/dt = x2^ - k1 sat(x1~)``, ``dx2^/dt = v - k2 sat(x1~)``, ``x1~ = x1^ - x1``. Its
    velocity error inside the boundary layer is eq. (30), or (46) with the design of eq. (43).

    Args:
        gains: The design, from :func:`agents.design` (uses ``k1``, ``k2``, ``eps_o``).
        dt: Sampling period, s.
        discretisation: ``"foh"``, ``"zoh"`` or ``"euler"`` (see the module docstring).
    """

    n_states = 2

    def __init__(self, gains: Gains, dt: float, discretisation: str = "foh") -> None:
        if discretisation not in DISCRETISATIONS:
            raise ValueError(
                f"discretisation must be one of {DISCRETISATIONS}, got {discretisation!r}"
            )
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive sampling period in seconds, got {dt!r}")
        self.gains = gains
        self.dt = float(dt)
        self.discretisation = discretisation
        self.n = gains.n_joints
        self._k1 = gains.k1
        self._k2 = gains.k2
        self._eps = gains.eps_o
        self._eps_list = [float(x) for x in self._eps]
        phi, gamma0, gamma1 = self._discretise()
        # One row matrix per joint, acting on [z..., y0, v, y1 - y0].
        self._update_rows = [
            np.concatenate([phi[j], gamma0[j], gamma1[j][:, :1]], axis=1).tolist()
            for j in range(self.n)
        ]
        self._z: list[list[float]] = [[0.0] * self.n_states for _ in range(self.n)]
        self._y: list[float] = [0.0] * self.n

    # ---------------------------------------------------------------- model
    def _linear(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Boundary-layer matrices of joint j: ``dz/dt = A z + B [y, v]``."""
        a = self._k1[j] / self._eps[j]
        b = self._k2[j] / self._eps[j]
        return np.array([[-a, 1.0], [-b, 0.0]]), np.array([[a, 0.0], [b, 1.0]])

    def _rhs(self, z: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Nonlinear right-hand side for all joints, shape (n, n_states)."""
        sat = np.clip((z[:, 0] - y) / self._eps, -1.0, 1.0)
        return np.stack([z[:, 1] - self._k1 * sat, v - self._k2 * sat], axis=1)

    def _discretise(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ns, h = self.n_states, self.dt
        phi = np.zeros((self.n, ns, ns))
        g0 = np.zeros((self.n, ns, 2))
        g1 = np.zeros((self.n, ns, 2))
        for j in range(self.n):
            a, b = self._linear(j)
            if self.discretisation == "euler":
                phi[j] = np.eye(ns) + h * a
                g0[j] = h * b
                continue
            big = np.zeros((ns + 4, ns + 4))
            big[:ns, :ns] = a * h
            big[:ns, ns : ns + 2] = b * h
            big[ns : ns + 2, ns + 2 :] = np.eye(2)
            e = expm(big)
            phi[j] = e[:ns, :ns]
            g0[j] = e[:ns, ns : ns + 2]
            if self.discretisation == "foh":
                g1[j] = e[:ns, ns + 2 :]
        return phi, g0, g1

    # ---------------------------------------------------------------- API
    def reset(
        self,
        y: np.ndarray,
        qd_hat: np.ndarray | None = None,
        perturbation_hat: np.ndarray | None = None,
    ) -> None:
        """Start at the measured position ``y``, zero velocity (or ``qd_hat``) estimate."""
        z = np.zeros((self.n, self.n_states))
        z[:, 0] = y
        if qd_hat is not None:
            z[:, 1] = qd_hat
        self.z = z
        self._y = [float(x) for x in y]

    @property
    def z(self) -> np.ndarray:
        """The observer state, shape (n, n_states): ``x1^``, ``x2^`` (and ``x3^`` for the SPO)."""
        return np.array(self._z)

    @z.setter
    def z(self, value: np.ndarray) -> None:
        self._z = np.asarray(value, dtype=float).tolist()

    def update(self, y: np.ndarray, v: np.ndarray) -> None:
        """Advance one sample period to the new measurement ``y``, ``v`` held over the period.

        Args:
            y: Measured positions at the end of the period, rad.
            v: Nominal acceleration ``alpha3 u_bar`` applied over the period, rad/s^2.
        """
        y1 = y.tolist() if isinstance(y, np.ndarray) else [float(x) for x in y]
        vl = v if isinstance(v, list) else [float(x) for x in v]
        y0 = self._y
        z_new = self._linear_step(y0, y1, vl)
        if z_new is not None:
            self._z = z_new
        else:
            y0a, y1a, va = np.array(y0), np.array(y1), np.array(vl)
            if self.discretisation == "euler":
                self.z = self.z + self.dt * self._rhs(self.z, y0a, va)
            else:
                self.z = self._integrate_nonlinear(y0a, y1a, va)
        self._y = y1

    def _linear_step(
        self, y0: list[float], y1: list[float], v: list[float]
    ) -> list[list[float]] | None:
        """The exact (or Euler) step of the linear boundary-layer dynamics, as plain floats.

        :func:`sliding_linear_step` (compiled, or its twin :func:`sliding_linear_step_py`) on
        this observer's state, rows and boundary layer: ``None`` outside the layer.
        """
        return sliding_linear_step(self._z, y0, y1, v, self._update_rows, self._eps_list)

    def _integrate_nonlinear(self, y0: np.ndarray, y1: np.ndarray, v: np.ndarray) -> np.ndarray:
        """RK4 over the period with the measurement interpolated as the discretisation says."""
        substeps = 20
        h = self.dt / substeps
        z = self.z
        slope = (y1 - y0) if self.discretisation == "foh" else np.zeros_like(y0)

        def y_at(frac: float) -> np.ndarray:
            return y0 + frac * slope

        for i in range(substeps):
            f0 = i / substeps
            fm = (i + 0.5) / substeps
            f1 = (i + 1) / substeps
            k1 = self._rhs(z, y_at(f0), v)
            k2 = self._rhs(z + 0.5 * h * k1, y_at(fm), v)
            k3 = self._rhs(z + 0.5 * h * k2, y_at(fm), v)
            k4 = self._rhs(z + h * k3, y_at(f1), v)
            z = z + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        return z

    @property
    def q_hat(self) -> np.ndarray:
        """Position estimate ``x1^``, rad."""
        return np.array([zj[0] for zj in self._z])

    @property
    def qd_hat(self) -> np.ndarray:
        """Velocity estimate ``x2^``, rad/s."""
        return np.array([zj[1] for zj in self._z])

    @property
    def perturbation_hat(self) -> np.ndarray:
        """Perturbation estimate: always zero for the SO, which has none."""
        return np.zeros(self.n)

    @property
    def error(self) -> np.ndarray:
        """``x1~ = x1^ - x1`` against the last measurement, rad."""
        return np.array([zj[0] - yj for zj, yj in zip(self._z, self._y)])

    def psi_list(self) -> list[float]:
        """Perturbation estimate as plain floats (the controllers' hot path)."""
        return [0.0] * self.n

    def plain_state(self) -> tuple[list[list[float]], list[float]]:
        """The state ``[x1^, x2^(, x3^)]`` per joint and the last measurement, plain floats.

        The observer's own lists, not copies (the controllers' hot path reads them every
        sample): read them, do not modify them. :attr:`z` gives a copy as an array.
        """
        return self._z, self._y

    @property
    def sat_error(self) -> np.ndarray:
        """``sat(x1~)`` of eq. (27)."""
        return np.clip(self.error / self._eps, -1.0, 1.0)


class SlidingPerturbationObserver(SlidingObserver):
    """The sliding perturbation observer, eqs. (21)-(22), with saturation (27).

    ``dx1^/dt = x2^ - k1 sat(x1~)``,
    ``dx2^/dt = v - k2 sat(x1~) + Psi^``,
    ``dx3^/dt = alpha3^2 (-x3^ + alpha3 x2^ + u_bar)``, with ``u_bar = v / alpha3``,
    ``Psi^ = alpha3 (-x3^ + alpha3 x2^)``.

    With the design of eq. (43) its errors inside the boundary layer follow eqs. (44) and (45):
    a constant perturbation is estimated without steady-state error, through the triple pole
    at ``-lambda_d``.

    Args:
        gains: The design, from :func:`agents.design`.
        dt: Sampling period, s.
        discretisation: ``"foh"``, ``"zoh"`` or ``"euler"`` (see the module docstring).
    """

    n_states = 3

    def __init__(self, gains: Gains, dt: float, discretisation: str = "foh") -> None:
        self._alpha = gains.alpha3
        self._alpha_list = [float(a) for a in gains.alpha3]
        super().__init__(gains, dt, discretisation)

    def _linear(self, j: int) -> tuple[np.ndarray, np.ndarray]:
        a = self._k1[j] / self._eps[j]
        b = self._k2[j] / self._eps[j]
        al = self._alpha[j]
        mat = np.array([[-a, 1.0, 0.0], [-b, al * al, -al], [0.0, al**3, -al * al]])
        return mat, np.array([[a, 0.0], [b, 1.0], [0.0, al]])

    def _rhs(self, z: np.ndarray, y: np.ndarray, v: np.ndarray) -> np.ndarray:
        al = self._alpha
        sat = np.clip((z[:, 0] - y) / self._eps, -1.0, 1.0)
        psi = al * (-z[:, 2] + al * z[:, 1])
        return np.stack(
            [
                z[:, 1] - self._k1 * sat,
                v - self._k2 * sat + psi,
                al * al * (-z[:, 2] + al * z[:, 1]) + al * v,
            ],
            axis=1,
        )

    def reset(
        self,
        y: np.ndarray,
        qd_hat: np.ndarray | None = None,
        perturbation_hat: np.ndarray | None = None,
    ) -> None:
        """Start at ``y`` with zero (or the given) velocity and perturbation estimates."""
        super().reset(y, qd_hat)
        psi = np.zeros(self.n) if perturbation_hat is None else np.asarray(perturbation_hat, float)
        # Psi^ = alpha3 (-x3^ + alpha3 x2^)  =>  x3^ = alpha3 x2^ - Psi^ / alpha3, eq. (16).
        z = self.z
        z[:, 2] = self._alpha * z[:, 1] - psi / self._alpha
        self.z = z

    @property
    def perturbation_hat(self) -> np.ndarray:
        """Perturbation estimate ``Psi^``, eq. (22), rad/s^2."""
        return np.array(self.psi_list())

    def psi_list(self) -> list[float]:
        """Perturbation estimate as plain floats (the controllers' hot path)."""
        psi = []
        for a, zj in zip(self._alpha_list, self._z):
            psi.append(a * (-zj[2] + a * zj[1]))
        return psi
