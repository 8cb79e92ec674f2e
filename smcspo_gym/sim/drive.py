"""The drive model: what a PUMA-like drive adds to PyBullet's rigid bodies, per physics step.

PyBullet has no joint friction and no rotor inertia (its URDF ``friction`` attribute has no
effect on the motion, and it models no armature); this module adds
them, exactly. It is the contract that ``_substeps.c`` mirrors operation for operation: a change
here must be made there too, and ``tests/sim/test_native_substeps.py`` asserts that the two
agree bit for bit.

- **Viscous friction** ``-B qd``, link side, applied at every physics step so that it acts
  through ``M + A`` like every other torque.
- **Rotor inertia** (armature) ``A = diag(Jm G^2)``. With ``M`` PyBullet's mass matrix and ``h``
  its bias torque (gravity, Coriolis), the torque handed to PyBullet is
  ``tau' = M (M + A)^-1 (tau - h) + h = tau - A qdd``, so that PyBullet's acceleration is
  ``qdd = (M + A)^-1 (tau - h)``.
- **Coulomb friction** with true stick/slip, as a velocity-level complementarity problem, the way
  time-stepping rigid-body engines treat friction. Over one physics step ``dt``,
  ``qd+ = v_free - W f`` with ``W = dt (M + A)^-1``; each joint's friction torque ``f_j`` lies in
  ``[Tc-_j, Tc+_j]`` and either holds the joint still (``qd+_j = 0``) or sits at the bound that
  opposes its motion. The box-constrained problem has a unique solution because ``W`` is
  positive definite; :func:`solve_box_friction` solves it by projected Gauss-Seidel. A joint at
  rest stays exactly at rest while the torque on it is below the breakaway level.
- **Sigmoid friction** (Gaz et al. 2019's joint friction model, identified on the Franka Emika
  Panda): per joint ``tau_f = p1 / (1 + exp(-p2 (qd + p3))) - p1 / (1 + exp(-p2 p3))``, the
  torque the motor must supply on top of the rigid body's (zero at rest, smooth, increasing with
  ``qd``, no stiction), so ``-tau_f(qd)`` acts on the link, like the viscous term, at every
  physics step (:func:`sigmoid_torque`). The constant ``p1 / (1 + exp(-p2 p3))`` is computed
  once (:meth:`Drive.of`), the same float for both substep loops.
- **Payload**: a point mass at the arm's payload link, applied by the engine adapter at reset.
- **Actuator lag** (optional): a first-order lag of time constant ``T`` between the commanded
  torque ``tau`` and the motor torque ``tau_a``, ``T tau_a' = tau - tau_a``, integrated exactly
  over each physics step ``h`` for the command held over the control step: the state follows
  ``tau_a += g (tau - tau_a)`` with ``g = 1 - exp(-h/T)``, and the motor torque of the step, to
  which the terms above are added, is the exact mean of ``tau_a`` over it,
  ``tau_a + c (tau - tau_a)`` with ``c = 1 - (T/h) g`` (from the state at the step's start), so
  that the torque impulse of every physics step is exact (:func:`lag_gains`, :func:`lag_step`).
  ``T = 0`` means no lag: the motor torque is ``tau``, and the lag arithmetic is skipped (not
  merely made exact), so results without a lag are unchanged to the bit.

Torques, friction and the armature correction are recomputed at every physics step (not held
over PyBullet's ``numSubSteps``), which is more accurate for the same step size.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from agents import validation
from smcspo_gym.sim import linalg
from smcspo_gym.sim.linalg import Matrix

#: The drive's torque terms, each on or off (the payload is a mass, not a torque term).
TERMS = ("viscous", "coulomb", "armature", "sigmoid")


def _per_joint(name: str, value: object, n: int, constraint: str) -> np.ndarray | None:
    """``value`` as ``n`` checked floats, or ``None`` for no term (None or zeros).

    The check is :func:`agents.validation.per_joint`'s.
    """
    if value is None:
        return None
    array = validation.per_joint_array(f"drive {name}", value, n, constraint)
    return array if np.any(array) else None


def _coulomb(value: object, n: int) -> np.ndarray | None:
    """Coulomb levels of shape (n, 2), each column checked, or ``None`` for no term."""
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    if array.shape != (n, 2):
        raise ValueError(
            f"drive coulomb must have shape {(n, 2)} for {n} joints, got {array.shape}"
        )
    for k, side in enumerate(("Tc+", "Tc-")):
        validation.per_joint(f"drive coulomb {side}", array[:, k], n)
    return array if np.any(array) else None


@dataclass(frozen=True)
class Drive:
    """The drive parameters of one arm, link side; a term that is ``None`` is off.

    Build it with :meth:`of`, which validates the shapes and turns all-zero terms off.

    Attributes:
        n: Number of joints.
        viscous: Viscous coefficient ``B G^2`` per joint, N*m*s/rad.
        coulomb_hi: Coulomb level for ``qd > 0`` per joint, N*m, ``>= 0``.
        coulomb_lo: Coulomb level for ``qd < 0`` per joint, N*m, ``<= 0``.
        armature: Reflected rotor inertia ``Jm G^2`` per joint, kg*m^2, ``>= 0``.
        payload_kg: Point mass at the payload link, kg.
        sigmoid_amplitude: Sigmoid friction ``p1`` per joint, N*m.
        sigmoid_slope: Sigmoid friction ``p2`` per joint, s/rad, ``> 0``.
        sigmoid_offset: Sigmoid friction ``p3`` per joint, rad/s.
        sigmoid_zero: ``p1 / (1 + exp(-p2 p3))`` per joint, N*m: the model's value at rest,
            subtracted so that the friction is zero there.
    """

    n: int
    viscous: tuple[float, ...] | None = None
    coulomb_hi: tuple[float, ...] | None = None
    coulomb_lo: tuple[float, ...] | None = None
    armature: tuple[float, ...] | None = None
    payload_kg: float = 0.0
    sigmoid_amplitude: tuple[float, ...] | None = None
    sigmoid_slope: tuple[float, ...] | None = None
    sigmoid_offset: tuple[float, ...] | None = None
    sigmoid_zero: tuple[float, ...] | None = None

    @classmethod
    def of(
        cls,
        n: int,
        *,
        viscous: Sequence[float] | np.ndarray | None = None,
        coulomb: Sequence[Sequence[float]] | np.ndarray | None = None,
        armature: Sequence[float] | np.ndarray | None = None,
        payload_kg: float = 0.0,
        sigmoid: Sequence[Sequence[float]] | np.ndarray | None = None,
    ) -> Drive:
        """A validated drive from per-joint arrays.

        Args:
            n: Number of joints.
            viscous: Shape (n,), or ``None``.
            coulomb: Shape (n, 2): ``(Tc+ >= 0, Tc- <= 0)`` per joint, or ``None``.
            armature: Shape (n,), ``>= 0``, or ``None``.
            payload_kg: ``>= 0``.
            sigmoid: Shape (n, 3): ``(p1, p2 > 0, p3)`` per joint of the sigmoid friction
                model, or ``None``; all-zero amplitudes ``p1`` turn it off.

        Raises:
            ValueError: For a wrong shape, a non-finite value, a Coulomb level of the wrong sign,
                a negative rotor inertia or payload, a sigmoid slope that is not positive.
        """
        v = _per_joint("viscous", viscous, n, "finite")
        c = _coulomb(coulomb, n)
        a = _per_joint("armature", armature, n, "non-negative")
        if c is not None and (np.any(c[:, 0] < 0.0) or np.any(c[:, 1] > 0.0)):
            raise ValueError(
                f"drive coulomb levels must be (Tc+ >= 0, Tc- <= 0) per joint, got {c.tolist()}"
            )
        payload = float(payload_kg)
        if not (math.isfinite(payload) and payload >= 0.0):
            raise ValueError(f"drive payload_kg must be finite and >= 0, got {payload_kg!r}")
        sig = None if sigmoid is None else np.asarray(sigmoid, dtype=float)
        if sig is not None:
            if sig.shape != (n, 3):
                raise ValueError(
                    f"drive sigmoid must have shape {(n, 3)} for {n} joints (p1, p2, p3 per "
                    f"joint), got {sig.shape}"
                )
            if not np.all(np.isfinite(sig)):
                raise ValueError(f"drive sigmoid must be finite, got {sig.tolist()}")
            if np.any(sig[:, 1] <= 0.0):
                raise ValueError(f"drive sigmoid slopes p2 must be > 0, got {sig[:, 1].tolist()}")
            if not np.any(sig[:, 0]):
                sig = None
        zero = None
        if sig is not None:
            zero = tuple(p1 / (1.0 + math.exp(-p2 * p3)) for p1, p2, p3 in sig.tolist())
        return cls(
            n=int(n),
            viscous=None if v is None else tuple(v.tolist()),
            coulomb_hi=None if c is None else tuple(c[:, 0].tolist()),
            coulomb_lo=None if c is None else tuple(c[:, 1].tolist()),
            armature=None if a is None else tuple(a.tolist()),
            payload_kg=payload,
            sigmoid_amplitude=None if sig is None else tuple(sig[:, 0].tolist()),
            sigmoid_slope=None if sig is None else tuple(sig[:, 1].tolist()),
            sigmoid_offset=None if sig is None else tuple(sig[:, 2].tolist()),
            sigmoid_zero=zero,
        )

    @property
    def sigmoid(self) -> np.ndarray | None:
        """The sigmoid friction parameters, shape (n, 3): ``(p1, p2, p3)`` per joint, or None."""
        if self.sigmoid_amplitude is None:
            return None
        return np.array([self.sigmoid_amplitude, self.sigmoid_slope, self.sigmoid_offset]).T

    @property
    def state_free(self) -> bool:
        """Whether no torque term depends on the state: the torque applied is the one commanded."""
        return (
            self.viscous is None
            and self.armature is None
            and self.coulomb_hi is None
            and self.sigmoid_amplitude is None
        )

    def terms(self) -> dict[str, bool]:
        """Which torque terms of :data:`TERMS` are on."""
        return {
            "viscous": self.viscous is not None,
            "coulomb": self.coulomb_hi is not None,
            "armature": self.armature is not None,
            "sigmoid": self.sigmoid_amplitude is not None,
        }


def inverse_torque(drive: Drive, qd: Sequence[float], qdd: Sequence[float]) -> list[float]:
    """The drive's share of the motor torque that moves the joints at ``qd`` with ``qdd``, N*m.

    ``B qd + A qdd + s + f`` per joint, the terms of :func:`joint_torque` solved for the motor
    torque: the viscous ``B qd``, the armature ``A qdd``, the sigmoid friction
    ``s = tau_f(qd)`` (:func:`sigmoid_torque`) and the Coulomb level ``f`` that opposes the
    motion, ``Tc+`` for ``qd > 0`` and ``Tc-`` for ``qd < 0``. At ``qd = 0`` the joint is about to
    move the way ``qdd`` points, so ``f`` is the level that opposes that (``Tc+`` for ``qdd > 0``,
    ``Tc-`` for ``qdd < 0``), and at ``qd = qdd = 0`` it is 0: friction holds a joint at rest with
    no help (any torque within ``[Tc-, Tc+]`` would do; 0 is the least). The rigid-body share
    (``M qdd + h``, payload and mass scale included) is the engine's. Terms that are off add 0.
    A new drive term adds its torque here too.
    """
    out = [0.0] * drive.n
    if drive.viscous is not None:
        out = [t + b * v for t, b, v in zip(out, drive.viscous, qd)]
    if drive.armature is not None:
        out = [t + a * x for t, a, x in zip(out, drive.armature, qdd)]
    if drive.sigmoid_amplitude is not None:
        out = [t + f for t, f in zip(out, sigmoid_torque(drive, list(qd)))]
    if drive.coulomb_hi is not None:
        assert drive.coulomb_lo is not None
        levels = []
        for v, a, hi, lo in zip(qd, qdd, drive.coulomb_hi, drive.coulomb_lo):
            way = v if v != 0.0 else a
            levels.append(hi if way > 0.0 else lo if way < 0.0 else 0.0)
        out = [t + f for t, f in zip(out, levels)]
    return out


def check_time_constant(value: object) -> float:
    """An actuator time constant as a float ``>= 0`` (s), or a ``ValueError`` naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"actuator_time_constant must be a number of seconds, got {value!r}")
    t = float(value)
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"actuator_time_constant must be a finite number >= 0 s, got {value!r}")
    return t


def lag_gains(time_constant: float, dt: float) -> tuple[float, float]:
    """The actuator lag's gains per physics step ``dt``: ``(g, c)``, or ``(0, 0)`` for ``T = 0``.

    ``g = 1 - exp(-dt/T)`` advances the state of ``T tau_a' = tau - tau_a`` exactly over ``dt``
    for a ``tau`` held constant; ``c = 1 - (T/dt) g`` gives the exact mean of ``tau_a`` over the
    step. Computed once, in Python, for both substep loops.
    """
    if time_constant == 0.0:
        return 0.0, 0.0
    g = -math.expm1(-dt / time_constant)
    return g, 1.0 - (time_constant / dt) * g


def lag_step(
    lag: list[float], tau: list[float], g: float, c: float
) -> tuple[list[float], list[float]]:
    """One physics step of the actuator lag: the new state and the motor torque of the step.

    Per joint, the state ``tau_a + g (tau - tau_a)`` and the torque ``tau_a + c (tau - tau_a)``
    (:func:`lag_gains`). ``_substeps.c`` repeats this operation for operation.
    """
    motor = [a + c * (t - a) for a, t in zip(lag, tau)]
    return [a + g * (t - a) for a, t in zip(lag, tau)], motor


def sigmoid_torque(drive: Drive, qd: list[float]) -> list[float]:
    """Gaz et al.'s friction per joint, ``p1 / (1 + exp(-p2 (qd + p3))) - p1 / (1 + exp(-p2 p3))``.

    The torque the motor supplies against friction, N*m (zero at rest, the sign of ``qd`` away
    from it); the link receives ``-tau_f``. ``_substeps.c`` repeats this operation for operation.
    Only for a drive with the term on.
    """
    return [
        a / (1.0 + math.exp(-b * (v + c))) - z
        for a, b, c, z, v in zip(
            drive.sigmoid_amplitude,  # type: ignore[arg-type]
            drive.sigmoid_slope,  # type: ignore[arg-type]
            drive.sigmoid_offset,  # type: ignore[arg-type]
            drive.sigmoid_zero,  # type: ignore[arg-type]
            qd,
        )
    ]


def solve_box_friction(
    w: Matrix, v_free: list[float], lo: list[float], hi: list[float], f0: list[float]
) -> list[float]:
    """Solve the joint-friction complementarity problem by projected Gauss-Seidel.

    Finds ``f`` with ``lo <= f <= hi`` such that, with ``v = v_free - w @ f``, each joint has
    ``v_j = 0`` (stick, ``f_j`` inside its box), or ``v_j > 0`` and ``f_j = hi_j``, or ``v_j < 0``
    and ``f_j = lo_j`` (slip).

    Args:
        w: Delassus matrix ``dt (M + A)^-1``, symmetric positive definite, (n, n).
        v_free: Joint velocities after the step without friction, (n,).
        lo: Lower friction bounds (``Tc-``, <= 0), (n,).
        hi: Upper friction bounds (``Tc+``, >= 0), (n,).
        f0: Warm start, (n,).

    Returns:
        The friction torques, (n,).
    """
    n = len(v_free)
    f = [min(max(f0[j], lo[j]), hi[j]) for j in range(n)]
    tol = 1e-13 * max(1e-300, max(max(hi), -min(lo)))
    for _ in range(100):
        change = 0.0
        for j in range(n):
            row = w[j]
            v = v_free[j]
            for i in range(n):
                v -= row[i] * f[i]
            new = min(max(f[j] + v / row[j], lo[j]), hi[j])
            d = abs(new - f[j])
            if d > change:
                change = d
            f[j] = new
        if change <= tol:
            break
    return f


def joint_torque(
    drive: Drive,
    tau: list[float],
    q: list[float],
    qd: list[float],
    friction: list[float],
    dt: float,
    mass_matrix: Callable[[list[float]], Matrix],
    bias_torque: Callable[[list[float], list[float]], list[float]],
) -> tuple[list[float], list[float]]:
    """The torque to hand the engine for one physics step, given the motor torque ``tau``.

    Adds viscous, sigmoid and Coulomb friction and the rotor-inertia correction of the module
    docstring, in that order.
    With ``qdd = (M + A)^-1 (tau_net - h)``, the armature torque ``M (M + A)^-1 (tau_net - h) + h``
    equals ``tau_net - A qdd``, which is what is computed. Plain floats: this runs at every physics
    step, and ``_substeps.c`` repeats it operation for operation.

    Args:
        drive: The drive parameters.
        tau: Motor torque per joint, N*m.
        q: Joint positions at the start of the step, rad.
        qd: Joint velocities at the start of the step, rad/s.
        friction: The Coulomb torques of the last physics step (the solver's warm start).
        dt: The physics step, s.
        mass_matrix: ``q -> M(q)``, the engine's rigid-body mass matrix.
        bias_torque: ``(q, qd) -> h(q, qd)``, the engine's gravity plus Coriolis torque.

    Returns:
        The torque to apply, and the Coulomb friction torques of this step (``friction``
        unchanged without Coulomb friction).
    """
    visc = drive.viscous
    net = list(tau) if visc is None else [t - b * v for t, b, v in zip(tau, visc, qd)]
    if drive.sigmoid_amplitude is not None:
        net = [t - f for t, f in zip(net, sigmoid_torque(drive, qd))]
    arm = drive.armature
    hi = drive.coulomb_hi
    if arm is None and hi is None:
        return net, friction
    lo = drive.coulomb_lo
    h = None
    if hi is not None and not any(qd):
        # At rest: if friction can hold every joint, its exact solution is the static torque
        # (no viscous term at rest), and the arm stays exactly still.
        h = bias_torque(q, qd)
        static = [t - x for t, x in zip(net, h)]
        if all(lw <= s <= u for s, lw, u in zip(static, lo, hi)):  # type: ignore[arg-type]
            return list(h), static
    m = mass_matrix(q)
    if h is None:
        h = bias_torque(q, qd)
    # (M + A)^-1: the diagonal added inside the closed form (n <= 3) or the Cholesky factor.
    m_inv = linalg.inv_spd(
        m, arm, name="the mass matrix M(q) + A" if arm is not None else "the mass matrix M(q)"
    )
    qdd = linalg.matvec(m_inv, [a - b for a, b in zip(net, h)])
    if hi is not None:
        v_free = [v + dt * a for v, a in zip(qd, qdd)]
        # Fast path: every joint slips in the direction of its free motion.
        f = [u if v > 0.0 else lw for u, lw, v in zip(hi, lo, v_free)]  # type: ignore[arg-type]
        dv = linalg.matvec(m_inv, f)
        for vf, d in zip(v_free, dv):
            if (vf - dt * d) * vf <= 0.0:
                w = [[dt * x for x in row] for row in m_inv]
                f = solve_box_friction(w, v_free, list(lo), list(hi), friction)  # type: ignore[arg-type]
                dv = linalg.matvec(m_inv, f)
                break
        friction = f
        net = [a - b for a, b in zip(net, f)]
        qdd = [a - b for a, b in zip(qdd, dv)]
    if arm is None:
        return net, friction
    return [t - a * x for t, a, x in zip(net, arm, qdd)], friction
