"""The paper's controllers as policy-like agents: SMCSPO (eqs. (31)-(37)), SMC (53), CTM (54).

Each agent follows Stable-Baselines3's ``PolicyPredictor`` protocol,
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``,
so a classical controller and a trained policy go through the same evaluation code.

Agents are built from a nominal model (anything with ``n_joints`` and ``inertia(q)``) and a
control period; they know nothing of the simulator. The observation layout they read is the
smcspo-gym one: ``[q_measured, q_ref, qd_ref, qdd_ref]`` (``4n``), plus ``qd_measured`` with a
velocity sensor (``5n``). Torques are ``u = I(q_measured) @ a`` for a commanded acceleration
``a`` (eqs. (12), (52)). What the agents share (observation checks, batches, episode starts,
``from_env``) is :class:`agents.policy.AgentBase`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from agents import observers as _observers
from agents.design import Gains, design
from agents.observers import Estimate, Observer, SlidingObserver, SlidingPerturbationObserver
from agents.observers.base import check_sampling
from agents.policy import AgentBase, NominalModel, paper_defaults


def smcspo_law_py(
    z: list[list[float]],
    y: list[float],
    psi: list[float],
    values: list[float],
    n: int,
    gains: list[tuple[float, ...]],
) -> tuple[list[float], list[float]]:
    """SMCSPO's law per joint on the SPO state: eq. (37)'s ``alpha3 u_bar``, eq. (31)'s ``s^``.

    The Python twin of the compiled ``agents._laws.smcspo_law`` (the same operations in the same
    order, bit for bit), which serves when it is built.

    Args:
        z: The observer state per joint (``x1^``, ``x2^``, ...).
        y: The last measured positions, rad.
        psi: ``Psi^`` per joint, rad/s^2.
        values: The observation, ``[q, q_ref, qd_ref, qdd_ref, ...]``.
        n: Number of joints.
        gains: Per joint ``(k1, eps_o, K, eps_c, c, x1_gain, k2 + c k1)`` (see :class:`SMCSPO`).

    Returns:
        ``v`` (rad/s^2) and ``s^`` (rad/s), one float per joint.
    """
    v = []
    s_hat = []
    for zj, yj, ps, q_ref, qd_ref, qdd_ref, g in zip(
        z, y, psi, values[n : 2 * n], values[2 * n : 3 * n], values[3 * n : 4 * n], gains
    ):
        k1, eps_o, big_k, eps_c, c, x1_gain, sat_gain = g
        x1, x2 = zj[0], zj[1]
        x1_err = x1 - yj
        # sat() of eq. (27), written out as _sat() is (this is the hot path).
        r = x1_err / eps_o
        sat_o = -1.0 if r < -1.0 else 1.0 if r > 1.0 else r
        correction = x1_gain * x1_err if abs(x1_err) <= eps_o else sat_gain * sat_o
        # eq. (31) with the observer-consistent derivative (see the SMCSPO class docstring).
        s = x2 - k1 * sat_o - qd_ref + c * (x1 - q_ref)
        r = s / eps_c
        sat_s = -1.0 if r < -1.0 else 1.0 if r > 1.0 else r
        # eq. (37), times alpha3.
        v.append(-big_k * sat_s + correction + qdd_ref - c * (x2 - qd_ref) - ps)
        s_hat.append(s)
    return v, s_hat


try:  # the compiled twin, when built (pyproject.toml's agents._laws)
    from agents._laws import smcspo_law
except ImportError:
    smcspo_law = smcspo_law_py


def _sat(x: float) -> float:
    """The saturation of eq. (27): ``x`` clipped to ``[-1, 1]``, as ``min(max(x, -1.0), 1.0)``."""
    return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x


def _law_observer(
    observer: str | Observer,
    nominal_model: NominalModel,
    dt: float,
    lambda_d: np.ndarray,
    robust_gain: Any,
    observer_kwargs: dict[str, Any] | None,
    n: int,
) -> Observer:
    """The observer a law runs on: built by :func:`agents.observers.make`, or the one given.

    ``observer_kwargs`` go to ``make`` (``lambda_d`` there overrides the law's); a robust gain of
    the law is handed on as the observer's ``bound_option`` (the SO/SPO's ``robust_gain``, the
    HGO's ``psi_max``, Levant's ``psi_bound``) unless ``observer_kwargs`` sets it.
    """
    if isinstance(observer, str):
        kwargs = dict(observer_kwargs or {})
        obs_lambda = kwargs.pop("lambda_d", lambda_d)
        bound_key = _observers.observer_class(observer).bound_option
        if robust_gain is not None and bound_key is not None and bound_key not in kwargs:
            kwargs[bound_key] = robust_gain
        return _observers.make(observer, nominal_model, dt, obs_lambda, **kwargs)
    if observer_kwargs:
        raise TypeError("observer_kwargs is for an observer given by name, not an instance")
    methods = (getattr(observer, "reset", None), getattr(observer, "update", None))
    if not all(callable(m) for m in methods):
        raise TypeError(
            f"observer must be one of {_observers.NAMES} or an object with reset(q0) and "
            f"update(q_meas, u), got {observer!r}"
        )
    if getattr(observer, "n", n) != n:
        raise ValueError(f"the observer estimates {observer.n} joints, the law has {n}")
    return observer


class SMCSPO(AgentBase):
    """Sliding Mode Control with Sliding Perturbation Observer, eqs. (21)-(22) and (31)-(37).

    Uses measured positions only. Per joint, with the SPO's estimates (``x1^``, ``x2^``, ``Psi^``)
    and ``x1~ = x1^ - x1``:

    - eq. (31): ``s^ = e^' + c e^``, ``e^ = x1^ - x1d``, ``e^' = x2^ - k1 sat(x1~) - x1d'``
      (the derivative of ``e^`` taken along the observer, not ``x2^ - x1d'``: only this reading
      makes eqs. (36) and (37) agree);
    - eq. (37): ``alpha3 u_bar = -K sat(s^) + [k2/eps_o + c k1/eps_o - (k1/eps_o)^2] x1~ + x1d''
      - c (x2^ - x1d') - Psi^``;
    - eq. (12) with ``B = I^-1``: the torque ``u = I(q) (alpha3 u_bar)``.

    Outside the observer boundary layer the bracketed term becomes ``(k2 + c k1) sat(x1~)``, the
    same derivation with ``d sat / dt = 0``.

    Args:
        nominal_model: ``I(q)`` that the controller may know.
        dt: Control period, s.
        lambda_d: Pole location, rad/s. Default: the paper's for ``nominal_model.robot``.
        robust_gain: Upper bound of ``|Psi|``, rad/s^2, per joint. Default: the paper's.
        observer: ``"spo"`` (eqs. (21)-(22), the paper's SMCSPO) or ``"so"`` (eq. (15): SMC on
            sliding-observer estimates, no perturbation estimate).
        discretisation: The observer's, see :mod:`agents.observers` (default ``"foh"``).
    """

    def __init__(
        self,
        nominal_model: NominalModel,
        dt: float,
        lambda_d: float | Sequence[float] | None = None,
        robust_gain: float | Sequence[float] | None = None,
        observer: str = "spo",
        discretisation: str = "foh",
    ) -> None:
        super().__init__(nominal_model, dt)
        lambda_d, robust_gain = paper_defaults(nominal_model, lambda_d, robust_gain)
        gains = design(
            np.broadcast_to(lambda_d, (self.n,)), np.broadcast_to(robust_gain, (self.n,))
        )
        self.gains: Gains = gains
        self.lambda_d = gains.lambda_d
        check_sampling(observer if observer in ("spo", "so") else "", self.lambda_d, self.dt)
        if observer == "spo":
            self.observer: SlidingObserver = SlidingPerturbationObserver(gains, dt, discretisation)
        elif observer == "so":
            self.observer = SlidingObserver(gains, dt, discretisation)
        else:
            raise ValueError(f"observer must be 'spo' or 'so', got {observer!r}")
        g = gains
        self._x1_gain = g.k2 / g.eps_o + g.c * g.k1 / g.eps_o - (g.k1 / g.eps_o) ** 2
        # Per joint, as plain floats: k1, eps_o, K, eps_c, c, the eq. (37) gain on x1~ inside
        # the observer boundary layer, and the one on sat(x1~) outside it, k2 + c k1.
        self._joint_gains = [
            (k1, eps_o, big_k, eps_c, c, x1_gain, k2 + c * k1)
            for k1, k2, eps_o, big_k, eps_c, c, x1_gain in zip(
                *(a.tolist() for a in (g.k1, g.k2, g.eps_o, g.K, g.eps_c, g.c, self._x1_gain))
            )
        ]
        self._v = [0.0] * self.n
        self._s_hat = [0.0] * self.n

    @property
    def estimate(self) -> Estimate:
        """The latest ``q_hat``, ``qd_hat``, ``perturbation_hat`` and ``s_hat``."""
        obs = self.observer
        return Estimate(obs.q_hat, obs.qd_hat, obs.perturbation_hat, np.array(self._s_hat))

    def reset(
        self, qd_hat: np.ndarray | None = None, perturbation_hat: np.ndarray | None = None
    ) -> None:
        """Clear all observer state. The next observation initialises the observer.

        Args:
            qd_hat: Initial velocity estimate (default zero).
            perturbation_hat: Initial perturbation estimate (default zero).
        """
        super().reset()
        self._init = (qd_hat, perturbation_hat)

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        n = self.n
        q = obs[:n]
        ob = self.observer
        if self._needs_reset:
            init = getattr(self, "_init", (None, None))
            ob.reset(q, *init)
            self._needs_reset = False
        else:
            ob.update(q, self._v)
        z_rows, y_meas = ob.plain_state()
        v, s_hat = smcspo_law(z_rows, y_meas, ob.psi_list(), values, n, self._joint_gains)
        self._s_hat = s_hat
        self._v = v
        return self._torque_of(q, v, values)

    def _torque_of(self, q: np.ndarray, v: list[float], values: list[float]) -> np.ndarray:
        """Eq. (12) with ``B = I^-1``: ``u = I(q) (alpha3 u_bar)``, on the cached ``I(q)``."""
        return self._solver.product(q, v)


class _ObserverLaw(AgentBase):
    """A law that runs either on measured velocity (no observer) or on any observer's estimates.

    With ``observer=`` the agent needs positions only: each sample the observer is advanced to
    the measured position with the acceleration commanded over the period just ended, and the
    law uses its ``q_hat``, ``qd_hat`` and cancels its ``perturbation_hat``.
    """

    needs_velocity = True

    def _setup_observer(
        self,
        observer: str | Observer | None,
        robust_gain: Any,
        observer_kwargs: dict[str, Any] | None,
        tuning: str | None = None,
    ) -> None:
        self.observer: Observer | None = None
        if tuning is not None:
            if not isinstance(observer, str):
                raise TypeError(
                    "tuning is for an observer given by name (observer='eso', ...); an observer "
                    "instance, or none, has its tuning already"
                )
            given = (observer_kwargs or {}).get("tuning", tuning)
            if given != tuning:
                raise ValueError(
                    f"tuning={tuning!r} and observer_kwargs={{'tuning': {given!r}}} disagree"
                )
            observer_kwargs = {**(observer_kwargs or {}), "tuning": tuning}
        if observer is None:
            if observer_kwargs:
                raise TypeError("observer_kwargs needs an observer= to go to")
            return
        self.observer = _law_observer(
            observer,
            self.nominal_model,
            self.dt,
            self.lambda_d,
            robust_gain,
            observer_kwargs,
            self.n,
        )
        self._accel = [0.0] * self.n
        self._torque = np.zeros(self.n)
        self._s_hat: np.ndarray | None = None

    @property
    def estimate(self) -> Estimate:
        """The observer's latest ``q_hat``, ``qd_hat``, ``perturbation_hat`` (and SMC's ``s_hat``).

        Raises:
            AttributeError: Without an observer (the law then reads the tachometer).
        """
        if self.observer is None:
            raise AttributeError(
                f"{type(self).__name__} without observer= reads measured velocity and has no "
                "estimate"
            )
        est = self.observer.estimate
        s_hat = getattr(self, "_s_hat", None)
        s_hat = None if s_hat is None else np.array(s_hat)
        return Estimate(est.q_hat, est.qd_hat, est.perturbation_hat, s_hat)

    def _observe(self, q: np.ndarray) -> tuple[list[float], list[float], list[float]]:
        """Advance the observer to ``q``; its ``q_hat``, ``qd_hat``, ``Psi^`` as plain floats."""
        ob = self.observer
        assert ob is not None
        if self._needs_reset:
            self._needs_reset = False
            est = ob.reset(q)
        elif callable(getattr(ob, "advance_accel", None)):
            ob.advance_accel(q, self._accel)  # v itself: no solve, no Estimate built
            return ob.estimate_lists()
        elif callable(getattr(ob, "update_accel", None)):
            est = ob.update_accel(q, self._accel)
        else:
            est = ob.update(q, self._torque)
        return est.q_hat.tolist(), est.qd_hat.tolist(), est.perturbation_hat.tolist()

    def _finish(self, q: np.ndarray, a: list[float]) -> np.ndarray:
        self._accel = a
        self._torque = self._solver.product(q, a)
        return self._torque


class SMC(_ObserverLaw):
    """Conventional sliding mode control, eq. (53), on measured velocity or on an observer.

    ``u = I(q) [-K sat(s / eps) - c e' + x1d'']`` with ``s = e' + c e``, ``e = q - q_d`` and
    ``e' = qd_measured - qd_d`` (the paper's tachometers). Gains: ``K`` is the robust gain (an
    upper bound of ``|Psi|``, as in eq. (49)) and ``K / eps = c = lambda_d``.

    With ``observer=`` (a name of :data:`agents.observers.NAMES` or an observer) it needs
    positions only: ``e = q^ - q_d``, ``e' = qd^ - qd_d`` from the observer, and the observer's
    ``Psi^`` is cancelled, ``u = I(q) [-K sat(s^/eps) - c e^' + x1d'' - Psi^]``.

    Without an observer, friction that the boundary layer does not reject leaves a tracking lag
    proportional to the reference velocity (PUMA560-v0, joint 1: ``e1 = -13.3 ms x qd_d`` for
    78 % of ``e1^2``). A measurement delay of ``d`` samples, against an undelayed reference,
    shifts the error the law sees by ``-d dt qd_d`` and so cancels ``d dt`` of that lag: the
    RMS error falls with the delay (5.69, 5.14, 4.61, 3.64 mrad at 0, 1, 2, 4 samples), which is
    the lead of the stale reading, not a benefit of the delay (``docs/conditions.md``).

    Args:
        nominal_model: ``I(q)`` that the controller may know.
        dt: Control period, s.
        lambda_d: Pole location, rad/s. Default: the paper's.
        robust_gain: ``K`` per joint, rad/s^2. Default: the paper's.
        observer: ``None`` (measured velocity, eq. (53) as in the paper) or an observer.
        observer_kwargs: Options for :func:`agents.observers.make` (e.g. ``tuning``,
            ``lambda_d``; default: the law's ``lambda_d``).
        tuning: The named observer's tuning rule, ``"poles"`` or ``"bandwidth"`` (see
            :mod:`agents.observers`), so that ``from_env(env, observer="eso",
            tuning="bandwidth")`` builds it; the same as ``observer_kwargs={"tuning": ...}``.
    """

    def __init__(
        self,
        nominal_model: NominalModel,
        dt: float,
        lambda_d: float | Sequence[float] | None = None,
        robust_gain: float | Sequence[float] | None = None,
        observer: str | Observer | None = None,
        observer_kwargs: dict[str, Any] | None = None,
        tuning: str | None = None,
    ) -> None:
        self.needs_velocity = observer is None
        super().__init__(nominal_model, dt)
        lambda_d, robust_gain = paper_defaults(nominal_model, lambda_d, robust_gain)
        lam, k = np.broadcast_arrays(
            np.broadcast_to(np.asarray(lambda_d, float), (self.n,)),
            np.broadcast_to(np.asarray(robust_gain, float), (self.n,)),
        )
        if np.any(lam <= 0) or np.any(k <= 0):
            raise ValueError("lambda_d and robust_gain must be positive")
        self.lambda_d = lam.copy()
        self.gains = {"K": k.copy(), "eps": k / lam, "c": lam.copy()}
        self._gain_lists = tuple(self.gains[key].tolist() for key in ("K", "eps", "c"))
        self._setup_observer(observer, k.copy(), observer_kwargs, tuning)

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        n = self.n
        if self.observer is not None:
            q = obs[:n]
            q_hat, qd_hat, psi_hat = self._observe(q)
            a, s_hat = [], []
            for qh, qdh, psi, q_ref, qd_ref, qdd_ref, big_k, eps, c in zip(
                q_hat,
                qd_hat,
                psi_hat,
                values[n : 2 * n],
                values[2 * n : 3 * n],
                values[3 * n : 4 * n],
                *self._gain_lists,
            ):
                e, edot = qh - q_ref, qdh - qd_ref
                s = edot + c * e
                s_hat.append(s)
                a.append(-big_k * _sat(s / eps) - c * edot + qdd_ref - psi)
            self._s_hat = s_hat
            return self._finish(q, a)
        self._needs_reset = False
        a = []
        for q, q_ref, qd_ref, qdd_ref, qd, big_k, eps, c in zip(
            *(values[i * n : (i + 1) * n] for i in range(5)),
            *self._gain_lists,
        ):
            e, edot = q - q_ref, qd - qd_ref
            s = edot + c * e
            a.append(-big_k * _sat(s / eps) - c * edot + qdd_ref)
        return self._solver.product(obs[:n], a)


class CTM(_ObserverLaw):
    """The computed torque method, eq. (54), on measured velocity or on an observer.

    ``u = I(q) [x1d'' - Kp e - Kv e']``, ``Kp = lambda_d^2``, ``Kv = 2 lambda_d``: the error
    dynamics of eq. (56) have a double pole at ``-lambda_d``.

    With ``observer=`` it needs positions only: ``e``, ``e'`` from the observer's ``q^``,
    ``qd^`` and ``u = I(q) [x1d'' - Kp e^ - Kv e^' - Psi^]``. On the ESO this is linear active
    disturbance rejection control (ADRC, Gao 2003; Han 2009), with the controller and observer
    poles both at ``-lambda_d``.

    Args:
        nominal_model: ``I(q)`` that the controller may know.
        dt: Control period, s.
        lambda_d: Pole location, rad/s. Default: the paper's.
        observer: ``None`` (measured velocity, eq. (54) as in the paper) or an observer.
        observer_kwargs: Options for :func:`agents.observers.make`.
        tuning: The named observer's tuning rule, ``"poles"`` or ``"bandwidth"``, as for
            :class:`SMC`.
    """

    def __init__(
        self,
        nominal_model: NominalModel,
        dt: float,
        lambda_d: float | Sequence[float] | None = None,
        observer: str | Observer | None = None,
        observer_kwargs: dict[str, Any] | None = None,
        tuning: str | None = None,
    ) -> None:
        self.needs_velocity = observer is None
        super().__init__(nominal_model, dt)
        lambda_d, _ = paper_defaults(nominal_model, lambda_d, 1.0)
        lam = np.broadcast_to(np.asarray(lambda_d, float), (self.n,)).copy()
        if np.any(lam <= 0):
            raise ValueError("lambda_d must be positive")
        self.lambda_d = lam
        self.gains = {"Kp": lam * lam, "Kv": 2.0 * lam}
        self._gain_lists = (self.gains["Kp"].tolist(), self.gains["Kv"].tolist())
        self._setup_observer(observer, None, observer_kwargs, tuning)

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        n = self.n
        if self.observer is not None:
            q = obs[:n]
            q_hat, qd_hat, psi_hat = self._observe(q)
            a = [
                qdd_ref - kp * (qh - q_ref) - kv * (qdh - qd_ref) - psi
                for qh, qdh, psi, q_ref, qd_ref, qdd_ref, kp, kv in zip(
                    q_hat,
                    qd_hat,
                    psi_hat,
                    values[n : 2 * n],
                    values[2 * n : 3 * n],
                    values[3 * n : 4 * n],
                    *self._gain_lists,
                )
            ]
            return self._finish(q, a)
        self._needs_reset = False
        a = []
        for q, q_ref, qd_ref, qdd_ref, qd, kp, kv in zip(
            *(values[i * n : (i + 1) * n] for i in range(5)),
            *self._gain_lists,
        ):
            a.append(qdd_ref - kp * (q - q_ref) - kv * (qd - qd_ref))
        return self._solver.product(obs[:n], a)
