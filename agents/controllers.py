"""The paper's controllers as policy-like agents: SMCSPO (eqs. (31)-(37)), SMC (53), CTM (54).

Each agent follows Stable-Baselines3's ``PolicyPredictor`` protocol,
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``,
so a classical controller and a trained policy go through the same evaluation code.

Agents are built from a nominal model (anything with ``n_joints`` and ``inertia(q)``) and a
control period; they know nothing of the simulator. The observation layout they read is the
smcspo-gym one: ``[q_measured, q_ref, qd_ref, qdd_ref]`` (``4n``), plus ``qd_measured`` with a
velocity sensor (``5n``). Torques are ``u = I(q_measured) @ a`` for a commanded acceleration
``a`` (eqs. (12), (52)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Protocol, Self

import numpy as np

from agents import observers as _observers
from agents.design import Gains, design, model_gains, per_joint_gain
from agents.observers import Estimate, Observer, SlidingObserver, SlidingPerturbationObserver
from agents.observers.base import check_sampling


class NominalModel(Protocol):
    """What an agent may know of the plant: the inertia matrix ``I(q)``."""

    n_joints: int

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix at ``q``, shape (n, n)."""
        ...


_FLOAT64 = np.dtype(np.float64)


def _sat(x: float) -> float:
    """The saturation of eq. (27): ``x`` clipped to ``[-1, 1]``, as ``min(max(x, -1.0), 1.0)``."""
    return -1.0 if x < -1.0 else 1.0 if x > 1.0 else x


def _paper_defaults(model: Any, lambda_d: Any, robust_gain: Any) -> tuple[Any, Any]:
    robot = getattr(model, "robot", None)
    paper = model_gains(model)  # the paper's, or those a URDF arm's model carries
    if lambda_d is None:
        lambda_d = paper.get("lambda_d")
    if robust_gain is None:
        robust_gain = paper.get("robust_gain")
    if lambda_d is None or robust_gain is None:
        raise ValueError(
            f"no paper defaults for robot {robot!r}: pass lambda_d and robust_gain explicitly"
        )
    n = int(model.n_joints)
    return per_joint_gain("lambda_d", lambda_d, n), per_joint_gain("robust_gain", robust_gain, n)


def _check_single_env(env: Any, agent: str) -> None:
    """A TypeError if ``env`` is a vector env (gymnasium or SB3): one agent serves one env."""
    num_envs = getattr(env, "num_envs", None)
    if num_envs is None:
        return
    raise TypeError(
        f"{agent} serves one env, but got the vector env {type(env).__name__} of {num_envs} "
        f"sub-env(s): an agent is stateful (its observer follows one arm), so build one agent per "
        f"sub-env, e.g. [{agent}.from_env(e) for e in vec.envs] for a gymnasium SyncVectorEnv or "
        f"an SB3 DummyVecEnv, or [{agent}.from_env(gym.make(env_id)) for _ in range(n)]"
    )


def _env_parts(
    env: Any, nominal: str | NominalModel | None, agent: str = "agent"
) -> tuple[NominalModel, float, int]:
    """Read the nominal model, control period and observation size of an env, by name only.

    ``nominal=None`` is the env's default model, ``env.unwrapped.nominal_model`` (the paper's
    on its arms, ``"rigid"`` on an arm from a URDF).
    """
    _check_single_env(env, agent)
    base = env.unwrapped
    if nominal is None:
        nominal = base.nominal_model
    if isinstance(nominal, str):
        models = getattr(base, "nominal_models", {"paper": base.nominal_model})
        if nominal not in models:
            raise ValueError(f"nominal must be one of {sorted(models)}, got {nominal!r}")
        model = models[nominal]
    else:
        model = nominal
    return model, float(base.dt), int(np.prod(env.observation_space.shape))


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
    the law is handed on as the SO/SPO's ``robust_gain``, the HGO's ``psi_max`` and Levant's
    ``psi_bound`` unless ``observer_kwargs`` sets them.
    """
    if isinstance(observer, str):
        kwargs = dict(observer_kwargs or {})
        obs_lambda = kwargs.pop("lambda_d", lambda_d)
        bound_key = {"so": "robust_gain", "spo": "robust_gain", "hgo": "psi_max"}.get(
            observer, "psi_bound" if observer == "levant" else None
        )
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


class _Agent:
    """Observation parsing, batching and reset handling shared by the three controllers."""

    needs_velocity = False

    def __init__(self, nominal_model: NominalModel, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive control period in seconds, got {dt!r}")
        self.nominal_model = nominal_model
        self.dt = float(dt)
        self.n = int(nominal_model.n_joints)
        self._needs_reset = True
        n = self.n
        self._sizes = (5 * n,) if self.needs_velocity else (4 * n, 5 * n)
        self._shapes = tuple((size,) for size in self._sizes)

    @classmethod
    def from_env(cls, env: Any, nominal: str | NominalModel | None = None, **kwargs: Any) -> Self:
        """Build from ``env.unwrapped.nominal_model`` (or ``nominal_models[nominal]``) and ``dt``.

        Args:
            env: A smcspo-gym env (or any env exposing those attributes).
            nominal: ``None`` (default): the env's default model (``"paper"`` on the paper's
                arms, ``"rigid"`` on an arm from a URDF such as the Panda); or a name of
                ``env.unwrapped.nominal_models`` (``"paper"``, ``"paper+motor"`` (PUMA: plus
                reflected rotor inertia), ``"rigid"``, ``"diagonal"``), or a nominal model.
            **kwargs: Passed to the constructor (``lambda_d``, ``robust_gain``, ...).

        Raises:
            ValueError: If the env's observation does not suit the agent, e.g. SMC or CTM on a
                position-only env.
        """
        model, dt, size = _env_parts(env, nominal, cls.__name__)
        agent = cls(model, dt, **kwargs)
        agent._check_obs_size(size)
        return agent

    def _check_obs_size(self, size: int) -> None:
        n = self.n
        allowed = self._sizes
        if size in allowed:
            return
        name = type(self).__name__
        if self.needs_velocity and size == 4 * n:
            raise ValueError(
                f"{name} uses measured joint velocity (eq. (53)/(54), the paper's tachometers), "
                f"but the observation has only {size} = 4n entries (position-only): make the env "
                f"with velocity_sensor=True, e.g. gym.make(env_id, velocity_sensor=True), or run "
                f"the law on an observer, e.g. {name}.from_env(env, observer='eso')"
            )
        raise ValueError(
            f"{name} expects an observation of {' or '.join(map(str, allowed))} entries "
            f"([q, q_ref, qd_ref, qdd_ref{', qd_measured' if self.needs_velocity else ''}] with "
            f"n = {n} joints), got {size}"
        )

    def reset(self) -> None:
        """Clear all internal state; the next ``predict`` starts a new episode."""
        self._needs_reset = True

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint torques (N*m) for an observation, SB3 ``PolicyPredictor`` style.

        A batch of one observation (shape ``(1, d)``, as from a one-env VecEnv) gives a batch of
        one action. ``episode_start[0]`` true resets the agent first; so does the first call.

        ``predict`` before :meth:`reset` is therefore safe, and not refused as an observer's
        ``update`` before ``reset(q0)`` is: an observer cannot start without the first measured
        position, which ``update`` is not given, while an agent takes it from its first
        observation and starts its observer there, exactly as after ``reset()`` (bit for bit;
        ``tests/controllers/test_agent_api.py``). SB3's ``evaluate_policy`` relies on this: it
        calls ``predict`` with ``episode_start`` and never ``reset``. What is not safe is a new
        episode without either: call ``reset()`` or pass ``episode_start`` at its first step.

        Args:
            observation: The env's observation, shape ``(d,)`` or ``(1, d)``.
            state: Unused (the agent keeps its own state); returned as given.
            episode_start: Optional array of one bool.
            deterministic: Unused: the controllers are deterministic.

        Returns:
            The torques and ``state``.

        Raises:
            ValueError: For an observation of the wrong size, a non-finite one, or a batch of
                more than one (an agent holds one observer: use one agent per env).
        """
        if (
            episode_start is None
            and type(observation) is np.ndarray
            and observation.shape in self._shapes
            and observation.dtype is _FLOAT64  # (another equal dtype object: the general path)
        ):
            values = observation.tolist()
            if math.isfinite(sum(values)):
                return self._act(observation, values), state  # fast path: one valid observation
        obs = np.asarray(observation, dtype=float)
        batched = obs.ndim == 2
        if batched:
            if obs.shape[0] != 1:
                raise ValueError(
                    f"{type(self).__name__} is stateful and serves one env; got a batch of "
                    f"{obs.shape[0]} observations: use one agent per env"
                )
            obs = obs[0]
        if obs.ndim != 1:
            raise ValueError(f"observation must be 1-D (or a batch of one), got shape {obs.shape}")
        self._check_obs_size(obs.size)
        if not np.all(np.isfinite(obs)):
            raise ValueError(f"observation has non-finite entries: {obs}")
        if episode_start is not None and bool(np.asarray(episode_start).ravel()[0]):
            self._needs_reset = True
        action = self._act(obs, obs.tolist())
        return (action[None, :] if batched else action), state

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        """Torques for one valid observation, given also as plain floats (``obs.tolist()``)."""
        raise NotImplementedError


class SMCSPO(_Agent):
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
        lambda_d, robust_gain = _paper_defaults(nominal_model, lambda_d, robust_gain)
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
        v = []
        s_hat = []
        for zj, y, psi, q_ref, qd_ref, qdd_ref, gains in zip(
            ob._z,
            ob._y,
            ob.psi_list(),
            values[n : 2 * n],
            values[2 * n : 3 * n],
            values[3 * n : 4 * n],
            self._joint_gains,
        ):
            k1, eps_o, big_k, eps_c, c, x1_gain, sat_gain = gains
            x1, x2 = zj[0], zj[1]
            x1_err = x1 - y
            # sat() of eq. (27), written out as _sat() is (this is the hot path).
            r = x1_err / eps_o
            sat_o = -1.0 if r < -1.0 else 1.0 if r > 1.0 else r
            correction = x1_gain * x1_err if abs(x1_err) <= eps_o else sat_gain * sat_o
            # eq. (31) with the observer-consistent derivative (see the class docstring).
            s = x2 - k1 * sat_o - qd_ref + c * (x1 - q_ref)
            r = s / eps_c
            sat_s = -1.0 if r < -1.0 else 1.0 if r > 1.0 else r
            # eq. (37), times alpha3.
            v.append(-big_k * sat_s + correction + qdd_ref - c * (x2 - qd_ref) - psi)
            s_hat.append(s)
        self._s_hat = s_hat
        self._v = v
        # eq. (12) with B = I^-1: u = I(q) (alpha3 u_bar). ``dot`` is the same BLAS product as @.
        return self.nominal_model.inertia(q).dot(v)


class _ObserverLaw(_Agent):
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
        return Estimate(est.q_hat, est.qd_hat, est.perturbation_hat, getattr(self, "_s_hat", None))

    def _observe(self, q: np.ndarray) -> Estimate:
        ob = self.observer
        assert ob is not None
        if self._needs_reset:
            self._needs_reset = False
            return ob.reset(q)
        update_accel = getattr(ob, "update_accel", None)
        if callable(update_accel):
            return update_accel(q, self._accel)
        return ob.update(q, self._torque)

    def _finish(self, q: np.ndarray, a: list[float]) -> np.ndarray:
        self._accel = a
        self._torque = self.nominal_model.inertia(q).dot(a)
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
        lambda_d, robust_gain = _paper_defaults(nominal_model, lambda_d, robust_gain)
        lam, k = np.broadcast_arrays(
            np.broadcast_to(np.asarray(lambda_d, float), (self.n,)),
            np.broadcast_to(np.asarray(robust_gain, float), (self.n,)),
        )
        if np.any(lam <= 0) or np.any(k <= 0):
            raise ValueError("lambda_d and robust_gain must be positive")
        self.lambda_d = lam.copy()
        self.gains = {"K": k.copy(), "eps": k / lam, "c": lam.copy()}
        self._setup_observer(observer, k.copy(), observer_kwargs, tuning)

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        n = self.n
        g = self.gains
        if self.observer is not None:
            q = obs[:n]
            est = self._observe(q)
            a, s_hat = [], []
            for qh, qdh, psi, q_ref, qd_ref, qdd_ref, big_k, eps, c in zip(
                est.q_hat.tolist(),
                est.qd_hat.tolist(),
                est.perturbation_hat.tolist(),
                values[n : 2 * n],
                values[2 * n : 3 * n],
                values[3 * n : 4 * n],
                g["K"].tolist(),
                g["eps"].tolist(),
                g["c"].tolist(),
            ):
                e, edot = qh - q_ref, qdh - qd_ref
                s = edot + c * e
                s_hat.append(s)
                a.append(-big_k * _sat(s / eps) - c * edot + qdd_ref - psi)
            self._s_hat = np.array(s_hat)
            return self._finish(q, a)
        self._needs_reset = False
        a = []
        for q, q_ref, qd_ref, qdd_ref, qd, big_k, eps, c in zip(
            *(values[i * n : (i + 1) * n] for i in range(5)),
            g["K"].tolist(),
            g["eps"].tolist(),
            g["c"].tolist(),
        ):
            e, edot = q - q_ref, qd - qd_ref
            s = edot + c * e
            a.append(-big_k * _sat(s / eps) - c * edot + qdd_ref)
        return self.nominal_model.inertia(obs[:n]).dot(a)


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
        lambda_d, _ = _paper_defaults(nominal_model, lambda_d, 1.0)
        lam = np.broadcast_to(np.asarray(lambda_d, float), (self.n,)).copy()
        if np.any(lam <= 0):
            raise ValueError("lambda_d must be positive")
        self.lambda_d = lam
        self.gains = {"Kp": lam * lam, "Kv": 2.0 * lam}
        self._setup_observer(observer, None, observer_kwargs, tuning)

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        n = self.n
        g = self.gains
        if self.observer is not None:
            q = obs[:n]
            est = self._observe(q)
            a = [
                qdd_ref - kp * (qh - q_ref) - kv * (qdh - qd_ref) - psi
                for qh, qdh, psi, q_ref, qd_ref, qdd_ref, kp, kv in zip(
                    est.q_hat.tolist(),
                    est.qd_hat.tolist(),
                    est.perturbation_hat.tolist(),
                    values[n : 2 * n],
                    values[2 * n : 3 * n],
                    values[3 * n : 4 * n],
                    g["Kp"].tolist(),
                    g["Kv"].tolist(),
                )
            ]
            return self._finish(q, a)
        self._needs_reset = False
        a = []
        for q, q_ref, qd_ref, qdd_ref, qd, kp, kv in zip(
            *(values[i * n : (i + 1) * n] for i in range(5)),
            g["Kp"].tolist(),
            g["Kv"].tolist(),
        ):
            a.append(qdd_ref - kp * (q - q_ref) - kv * (qd - qd_ref))
        return self.nominal_model.inertia(obs[:n]).dot(a)
