"""The PyBullet adapter of one arm: its own client, state I/O and the substep loop.

This module knows nothing of Gymnasium. It owns one PyBullet connection (``BulletClient``) and
the body loaded in it; no global client id is used anywhere. What PyBullet lacks (friction,
rotor inertia) is the drive model of :mod:`smcspo_gym.sim.drive`, applied at every physics step.
The world is built at each reset by :mod:`smcspo_gym.sim.world`; which compiled extensions are
built, and the warning when they are not, is :mod:`smcspo_gym.sim.native` (both re-exported here).

The physics steps of :meth:`Simulator.step` run in C when the optional extension
``smcspo_gym.sim._substeps`` (``_substeps.c``) was built at install. It makes the same PyBullet
calls and the same floating-point operations in the same order as :meth:`Simulator._step_python`
and :func:`smcspo_gym.sim.drive.joint_torque`, the reference implementation, so both give
bit-identical states (``tests/sim/test_native_substeps.py``). A change to the physics must be
made in both. It serves any arm up to :data:`NATIVE_MAX_JOINTS` (16) joints: above 3x3 it
inverts ``M + A`` with the Cholesky routines of ``agents/smallmat.h``, the header of the kernel
:mod:`agents.kernel`, whose Python twin the Python loop uses
(:func:`~smcspo_gym.sim.linalg.inv_spd`).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Sequence

import numpy as np

from smcspo_gym.sim import drive as drive_model
from smcspo_gym.sim import native as native_diagnostics
from smcspo_gym.sim import world
from smcspo_gym.sim.drive import Drive, solve_box_friction
from smcspo_gym.sim.native import (
    NATIVE_MAX_JOINTS,
    NATIVE_MAX_JOINTS_INVERSE,
    native_available,
    not_built_message,
    shadowed_builds,
)
from smcspo_gym.sim.world import GRAVITY, Arm, asset_path, bullet_client, pybullet, quiet_stdout

try:
    from smcspo_gym.sim import _substeps
except ImportError:  # not built (no C compiler at install time): the Python loop is used
    _substeps = None

__all__ = [
    "GRAVITY",
    "NATIVE_MAX_JOINTS",
    "NATIVE_MAX_JOINTS_INVERSE",
    "Arm",
    "Simulator",
    "asset_path",
    "native_available",
    "not_built_message",
    "quiet_stdout",
    "shadowed_builds",
    "solve_box_friction",
]


def _native_choice(native: bool | None, n: int, arm: str | None) -> bool:
    """Whether an arm of ``n`` joints runs the compiled loop, for ``Simulator``'s ``native``."""
    limit = NATIVE_MAX_JOINTS
    if native and _substeps is None:
        raise RuntimeError(
            "native=True, but the compiled extension smcspo_gym.sim._substeps is not built "
            f"here; pass native=None ({not_built_message(arm, substeps_built=False)})"
        )
    if native and n > limit:
        raise RuntimeError(
            f"native=True, but the compiled extension serves at most {limit} joints "
            f"and this arm has {n}; pass native=None"
        )
    if native is None and _substeps is None:
        # stacklevel 3: the line that made the Simulator (through __init__ and this function)
        native_diagnostics.warn_not_built(arm, substeps_built=False, stacklevel=3)
    return _substeps is not None and n <= limit if native is None else bool(native)


class Simulator:
    """One arm in its own PyBullet world, stepped by joint torques.

    Args:
        spec: The arm: its URDF, actuated joints, payload link and inertias to restore.
        physics_hz: Physics rate, Hz.
        gravity: Whether gravity (9.81 m/s^2 along -z) acts.
        viscous: Link-side viscous coefficients, N*m*s/rad, shape (n,), or ``None``.
        coulomb: Link-side Coulomb levels, shape (n, 2): ``(Tc+ >= 0, Tc- <= 0)``, or ``None``.
        armature: Link-side reflected rotor inertia, kg*m^2, shape (n,), or ``None``.
        payload_kg: Point mass at the spec's payload link, kg.
        actuator_time_constant: Time constant ``T`` of a first-order lag between the commanded
            and the applied motor torque, s (0: none). See :mod:`~smcspo_gym.sim.drive`: over
            each physics step ``h`` the lag state follows
            ``tau_a += (1 - exp(-h/T)) (tau - tau_a)``, and the motor torque of the step is the
            exact mean of ``tau_a`` over it. The state starts at 0 at every reset.
        sigmoid_friction: Gaz et al.'s joint friction, shape (n, 3): ``(p1, p2, p3)`` per joint
            (:mod:`~smcspo_gym.sim.drive`), or ``None``.
        mass_scale: Factor on the mass and the inertia diagonal of every link of the rigid body
            (the plant, not any nominal model), applied at reset after ``restore_inertia`` and
            before the payload (the payload mass is not scaled, nor is the rotor inertia
            ``armature``, which is drive data). 1: the URDF's values, untouched.
        gui: Connect with PyBullet's GUI instead of headless DIRECT mode.
        native: Run :meth:`step`'s physics loop in the compiled extension (bit-identical, a few
            times faster): ``None`` (default) when it is built and serves the arm (at most
            :data:`NATIVE_MAX_JOINTS`, 16, joints, every drive term included), ``False`` never
            (the Python reference), ``True`` always (``RuntimeError`` if it cannot).
    """

    def __init__(
        self,
        spec: Arm,
        *,
        physics_hz: float,
        gravity: bool,
        viscous: np.ndarray | None,
        coulomb: np.ndarray | None,
        armature: np.ndarray | None,
        payload_kg: float,
        actuator_time_constant: float = 0.0,
        sigmoid_friction: np.ndarray | None = None,
        mass_scale: float = 1.0,
        gui: bool = False,
        native: bool | None = None,
    ) -> None:
        self.spec = spec
        self.n = len(spec.joint_names)
        self.physics_dt = 1.0 / physics_hz
        self.gravity = gravity
        #: The drive model's parameters (:mod:`smcspo_gym.sim.drive`).
        self.drive = Drive.of(
            self.n,
            viscous=viscous,
            coulomb=coulomb,
            armature=armature,
            payload_kg=payload_kg,
            sigmoid=sigmoid_friction,
        )
        #: The actuator lag's time constant, s (0: none), and its gains per physics step.
        self.actuator_time_constant = drive_model.check_time_constant(actuator_time_constant)
        self._lag_gain, self._lag_mean = drive_model.lag_gains(
            self.actuator_time_constant, self.physics_dt
        )
        scale = float(mass_scale)
        if not (math.isfinite(scale) and scale > 0.0):
            raise ValueError(f"mass_scale must be a positive finite number, got {mass_scale!r}")
        #: Factor on every link's mass and inertia (1: the URDF's).
        self.mass_scale = scale
        # Plain lists for the compiled loop, which reads them with the list API.
        d = self.drive
        self._viscous = None if d.viscous is None else list(d.viscous)
        self._armature = None if d.armature is None else list(d.armature)
        self._coulomb_hi = None if d.coulomb_hi is None else list(d.coulomb_hi)
        self._coulomb_lo = None if d.coulomb_lo is None else list(d.coulomb_lo)
        self._sigmoid = (
            None
            if d.sigmoid_amplitude is None
            else tuple(
                list(x)  # type: ignore[arg-type]
                for x in (d.sigmoid_amplitude, d.sigmoid_slope, d.sigmoid_offset, d.sigmoid_zero)
            )
        )
        #: Whether :meth:`step` runs in the compiled extension.
        self.native = _native_choice(native, self.n, getattr(spec, "name", None))
        self._calls = (
            pybullet.getJointStates,
            pybullet.setJointMotorControlArray,
            pybullet.stepSimulation,
            pybullet.calculateMassMatrix,
            pybullet.calculateInverseDynamics,
        )
        mode = pybullet.GUI if gui else pybullet.DIRECT
        with quiet_stdout():
            self._client = bullet_client.BulletClient(connection_mode=mode)
        self._cid = self._client._client
        self._body = -1
        self._joints: list[int] = []
        self._friction = [0.0] * self.n
        self._zeros = [0.0] * self.n
        self._q, self._qd = [0.0] * self.n, [0.0] * self.n
        self._lag = [0.0] * self.n

    # ------------------------------------------------------------------ set-up
    @property
    def viscous(self) -> np.ndarray | None:
        """Link-side viscous coefficients, N*m*s/rad, or ``None`` (off)."""
        d = self.drive.viscous
        return None if d is None else np.array(d)

    @property
    def coulomb(self) -> np.ndarray | None:
        """Link-side Coulomb levels, shape (n, 2): ``(Tc+, Tc-)``, or ``None`` (off)."""
        d = self.drive
        return None if d.coulomb_hi is None else np.array([d.coulomb_hi, d.coulomb_lo]).T

    @property
    def armature(self) -> np.ndarray | None:
        """Link-side reflected rotor inertia, kg*m^2, or ``None`` (off)."""
        d = self.drive.armature
        return None if d is None else np.array(d)

    @property
    def sigmoid_friction(self) -> np.ndarray | None:
        """Gaz et al.'s friction parameters, shape (n, 3): ``(p1, p2, p3)``, or ``None`` (off)."""
        return self.drive.sigmoid

    @property
    def payload_kg(self) -> float:
        """Point mass at the payload link, kg; a new value takes effect at the next reset."""
        return self.drive.payload_kg

    @payload_kg.setter
    def payload_kg(self, value: float) -> None:
        d = self.drive
        self.drive = Drive.of(
            self.n,
            viscous=d.viscous,
            coulomb=None if d.coulomb_hi is None else np.array([d.coulomb_hi, d.coulomb_lo]).T,
            armature=d.armature,
            payload_kg=value,
            sigmoid=d.sigmoid,
        )

    @property
    def client_id(self) -> int:
        """The PyBullet physics client id owned by this simulator."""
        return self._cid

    @property
    def body_id(self) -> int:
        """The arm's PyBullet body id (valid after :meth:`reset`)."""
        return self._body

    @property
    def joint_ids(self) -> list[int]:
        """PyBullet indices of the actuated joints, in order (valid after :meth:`reset`)."""
        return list(self._joints)

    @property
    def friction_torque(self) -> list[float]:
        """The Coulomb friction torques of the last physics step, N*m (zero without Coulomb)."""
        return list(self._friction)

    @property
    def actuator_torque(self) -> list[float]:
        """The actuator lag's state after the last physics step, N*m (zero after a reset).

        ``tau (1 - exp(-t/T))`` at ``t`` after a reset for a command ``tau`` held since. Without
        a lag, the last commanded torque.
        """
        return list(self._lag)

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Rebuild the world from scratch and place the arm at ``(q, qd)``.

        A fresh ``resetSimulation`` + ``loadURDF`` is deterministic, where ``resetJointState``
        after a run is not reliably so (bullet3 #2442). :func:`smcspo_gym.sim.world.build`
        builds the world.
        """
        pb, cid = pybullet, self._cid
        loaded = world.build(
            cid,
            self.spec,
            physics_dt=self.physics_dt,
            gravity=self.gravity,
            mass_scale=self.mass_scale,
            payload_kg=self.payload_kg,
        )
        self._body, self._joints = loaded.body, loaded.joints
        #: Position limits of the actuated joints, rad (the spec's, or the URDF's).
        self.lower, self.upper = loaded.lower, loaded.upper
        # Every joint starts with a velocity motor that holds it; switch it off once.
        pb.setJointMotorControlArray(
            self._body, self._joints, pb.VELOCITY_CONTROL, forces=self._zeros, physicsClientId=cid
        )
        for j, qj, qdj in zip(self._joints, q, qd):
            pb.resetJointState(self._body, j, float(qj), float(qdj), physicsClientId=cid)
        self._friction = [0.0] * self.n
        self._lag = [0.0] * self.n
        self._q, self._qd = self.joint_state()

    # ------------------------------------------------------------------ dynamics
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities, rad and rad/s."""
        q, qd = self.joint_state()
        return np.array(q), np.array(qd)

    def joint_state(self) -> tuple[list[float], list[float]]:
        """:meth:`state` as plain floats."""
        states = pybullet.getJointStates(self._body, self._joints, physicsClientId=self._cid)
        return [s[0] for s in states], [s[1] for s in states]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """PyBullet's rigid-body mass matrix at ``q`` (without rotor inertia)."""
        return np.array(
            pybullet.calculateMassMatrix(self._body, list(map(float, q)), physicsClientId=self._cid)
        )

    def bias_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Gravity plus Coriolis/centrifugal torque ``h(q, qd)`` (inverse dynamics at qdd = 0)."""
        return np.array(
            pybullet.calculateInverseDynamics(
                self._body,
                list(map(float, q)),
                list(map(float, qd)),
                self._zeros,
                physicsClientId=self._cid,
            )
        )

    def inverse_dynamics(
        self, q: Sequence[float], qd: Sequence[float], qdd: Sequence[float]
    ) -> np.ndarray:
        """The motor torque that gives the joints the acceleration ``qdd`` at ``(q, qd)``, N*m.

        The same model the physics runs: PyBullet's ``calculateInverseDynamics`` on this
        simulator's own body (gravity, the links' masses with ``mass_scale`` and the payload:
        ``M qdd + h``) plus the drive's share, :func:`~smcspo_gym.sim.drive.inverse_torque`
        (viscous ``B qd``, armature ``A qdd``, the Coulomb level opposing the motion; at
        ``qd = 0`` the one opposing ``qdd``, and none at ``qd = qdd = 0``). The actuator lag
        is not inverted: this is the torque the motor must produce, not the command that
        leads it. Valid after :meth:`reset`.
        """
        n = self.n
        parts = []
        for name, x in (("q", q), ("qd", qd), ("qdd", qdd)):
            try:
                a = np.asarray(x, dtype=float)
            except (TypeError, ValueError):  # "abc", None, a mapping: name the argument
                a = None
            if a is None or a.shape != (n,) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be {n} finite numbers, got {x!r}")
            parts.append(a.tolist())
        rigid = pybullet.calculateInverseDynamics(
            self._body, parts[0], parts[1], parts[2], physicsClientId=self._cid
        )
        drive = drive_model.inverse_torque(self.drive, parts[1], parts[2])
        return np.array([r + d for r, d in zip(rigid, drive)])

    def joint_torque(self, tau: list[float], q: list[float], qd: list[float]) -> list[float]:
        """The torque to hand PyBullet for one physics step: :func:`drive.joint_torque` here.

        Updates :attr:`friction_torque` (the Coulomb solver's warm start for the next step).
        """
        applied, self._friction = drive_model.joint_torque(
            self.drive,
            tau,
            q,
            qd,
            self._friction,
            self.physics_dt,
            self._mass_matrix_rows,
            self._bias_rows,
        )
        return applied

    def _mass_matrix_rows(self, q: list[float]) -> list[list[float]]:
        return pybullet.calculateMassMatrix(self._body, q, physicsClientId=self._cid)

    def _bias_rows(self, q: list[float], qd: list[float]) -> list[float]:
        return pybullet.calculateInverseDynamics(
            self._body, q, qd, self._zeros, physicsClientId=self._cid
        )

    def step(self, tau: Sequence[float], n_substeps: int) -> tuple[list[float], list[float]]:
        """Hold the motor torque ``tau`` (N*m) for ``n_substeps`` physics steps.

        Each physics step applies :meth:`joint_torque` at the joint state it starts from. The
        first starts from the state the last :meth:`reset` or :meth:`step` left (kept here, so
        that each physics step costs one joint-state read, not two): change the PyBullet state
        only through this class. When no torque term depends on the state (viscous friction,
        armature and Coulomb friction all off), the joints are read only after the last step.

        With the compiled extension ``smcspo_gym.sim._substeps`` (``native``), the loop runs in C;
        it makes the same PyBullet calls and the same floating-point operations in the same
        order as :meth:`_step_python`, so the two give bit-identical states.

        Returns:
            The joint positions and velocities after the last physics step, plain floats.
        """
        tau_list = [float(x) for x in tau]
        if len(tau_list) != self.n:
            raise ValueError(f"expected {self.n} joint torques, got {len(tau_list)}")
        if self.native:
            q, qd = _substeps.run(
                self._calls,
                self._body,
                self._joints,
                self._cid,
                pybullet.TORQUE_CONTROL,
                self._zeros,
                tau_list,
                n_substeps,
                self._q,
                self._qd,
                self._viscous,
                self._armature,
                self._coulomb_hi,
                self._coulomb_lo,
                self.physics_dt,
                self._friction,
                self._lag_gain,
                self._lag_mean,
                self._lag,
                self._sigmoid,
            )
        else:
            q, qd = self._step_python(tau_list, n_substeps)
        if not self._lag_gain and n_substeps > 0:
            self._lag = tau_list  # no lag: the motor torque is the command
        self._q, self._qd = q, qd
        return q, qd

    def _step_python(self, tau: list[float], n_substeps: int) -> tuple[list[float], list[float]]:
        """The physics substeps of :meth:`step` in Python: the reference implementation."""
        pb, cid, body, joints = pybullet, self._cid, self._body, self._joints
        torque_mode = pybullet.TORQUE_CONTROL
        q, qd = self._q, self._qd
        # Without viscous, sigmoid, armature and Coulomb terms the torque is tau whatever the
        # state, and the joints need reading only after the last step.
        state_free = self.drive.state_free
        gain, mean = self._lag_gain, self._lag_mean
        motor = tau
        for k in range(n_substeps):
            if gain:
                # The actuator lag, exact over the step (drive.lag_gains), before the drive terms.
                self._lag, motor = drive_model.lag_step(self._lag, tau, gain, mean)
            applied = self.joint_torque(motor, q, qd)
            pb.setJointMotorControlArray(
                body, joints, torque_mode, forces=applied, physicsClientId=cid
            )
            pb.stepSimulation(physicsClientId=cid)
            if not state_free or k == n_substeps - 1:
                q, qd = self.joint_state()
        return q, qd

    # ------------------------------------------------------------------ output
    def link_position(self, link_name: str) -> np.ndarray:
        """World position of a URDF link's frame, m."""
        for j in range(pybullet.getNumJoints(self._body, physicsClientId=self._cid)):
            info = pybullet.getJointInfo(self._body, j, physicsClientId=self._cid)
            if info[12].decode() == link_name:
                state = pybullet.getLinkState(
                    self._body, j, computeForwardKinematics=True, physicsClientId=self._cid
                )
                return np.array(state[4])
        raise KeyError(link_name)

    def render(
        self,
        width: int,
        height: int,
        target: tuple[float, float, float],
        distance: float,
        yaw: float,
        pitch: float,
    ) -> np.ndarray:
        """An RGB image, shape (height, width, 3), uint8, from PyBullet's TinyRenderer."""
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            target, distance, yaw, pitch, 0.0, 2, physicsClientId=self._cid
        )
        proj = pybullet.computeProjectionMatrixFOV(
            50.0, width / height, 0.05, 20.0, physicsClientId=self._cid
        )
        _, _, rgba, _, _ = pybullet.getCameraImage(
            width,
            height,
            view,
            proj,
            renderer=pybullet.ER_TINY_RENDERER,
            physicsClientId=self._cid,
        )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)
        return np.ascontiguousarray(rgba[:, :, :3])

    def close(self) -> None:
        """Disconnect from PyBullet. Safe to call twice."""
        if self._cid >= 0:
            with contextlib.suppress(pybullet.error):
                pybullet.disconnect(physicsClientId=self._cid)
            self._cid = -1
            self._client._client = -1

    @property
    def connected(self) -> bool:
        """Whether the PyBullet connection is open."""
        return self._cid >= 0 and pybullet.getConnectionInfo(self._cid)["isConnected"] == 1
