"""The PyBullet simulator of one arm: physics substeps, friction, rotor inertia and payload.

This module knows nothing of Gymnasium. It owns one PyBullet connection (``BulletClient``) and
the body loaded in it; no global client id is used anywhere.

What PyBullet lacks, and how it is added here (see REFERENCE.md, section 2):

- Rotor inertia (armature) ``A = diag(Jm G^2)``, exactly. With ``M`` PyBullet's mass matrix and
  ``h`` its bias torque (gravity, Coriolis), the torque handed to PyBullet is
  ``tau' = M (M + A)^-1 (tau - h) + h``, so that PyBullet's acceleration is ``(M + A)^-1 (tau - h)``.
- Viscous friction ``-B qd``, applied explicitly at every physics step (the URDF damping is 0), so
  that it acts through ``M + A`` like every other torque.
- Coulomb friction with true stick/slip, as a velocity-level complementarity problem, the way
  time-stepping rigid-body engines treat friction. Over one physics step ``dt``,
  ``qd+ = v_free - W f`` with ``W = dt (M + A)^-1``; each joint's friction torque ``f_j`` lies in
  ``[Tc-_j, Tc+_j]`` and either holds the joint still (``qd+_j = 0``) or sits at the bound that
  opposes its motion. The box-constrained problem has a unique solution because ``W`` is
  positive definite; it is solved by projected Gauss-Seidel. A joint at rest stays exactly at
  rest while the torque on it is below the breakaway level.

Torques, friction and the armature correction are recomputed at every physics step (not held
over PyBullet's ``numSubSteps``), which is more accurate for the same step size.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

import numpy as np
import pybullet
from pybullet_utils import bullet_client

from smcspo_gym.robots import RobotSpec

GRAVITY = 9.81


def asset_path(name: str) -> str:
    """Absolute path of a file in ``assets/``.

    In a source tree or an editable install that is ``<repo>/assets``; a wheel installs the same
    folder as the ``smcspo_gym.assets`` package.
    """
    source = Path(__file__).resolve().parents[1] / "assets" / name
    if source.is_file():
        return str(source)
    return str(resources.files("smcspo_gym.assets").joinpath(name))


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence PyBullet's C-level prints (the known 'Bad inertia tensor' warnings) while loading."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def solve_box_friction(
    w: np.ndarray, v_free: np.ndarray, lo: np.ndarray, hi: np.ndarray, f0: np.ndarray
) -> np.ndarray:
    """Solve the joint-friction complementarity problem by projected Gauss-Seidel.

    Finds ``f`` with ``lo <= f <= hi`` such that, with ``v = v_free - w @ f``, each joint has
    ``v_j = 0`` (stick, ``f_j`` inside its box), or ``v_j > 0`` and ``f_j = hi_j``, or ``v_j < 0``
    and ``f_j = lo_j`` (slip).

    Args:
        w: Delassus matrix ``dt (M + A)^-1``, symmetric positive definite, shape (n, n).
        v_free: Joint velocities after the step without friction, shape (n,).
        lo: Lower friction bounds (``Tc-``, <= 0), shape (n,).
        hi: Upper friction bounds (``Tc+``, >= 0), shape (n,).
        f0: Warm start, shape (n,).

    Returns:
        The friction torques, shape (n,).
    """
    n = len(v_free)
    f = [min(max(float(f0[j]), float(lo[j])), float(hi[j])) for j in range(n)]
    wl = w.tolist()
    vf = v_free.tolist()
    lol = lo.tolist()
    hil = hi.tolist()
    scale = max(1e-300, max(abs(x) for x in hil + lol))
    for _ in range(100):
        change = 0.0
        for j in range(n):
            row = wl[j]
            v = vf[j] - sum(row[i] * f[i] for i in range(n))
            new = min(max(f[j] + v / row[j], lol[j]), hil[j])
            change = max(change, abs(new - f[j]))
            f[j] = new
        if change <= 1e-13 * scale:
            break
    return np.array(f)


class Simulator:
    """One arm in its own PyBullet world, stepped by joint torques.

    Args:
        spec: The arm's drive and limit data.
        physics_hz: Physics rate, Hz.
        gravity: Whether gravity (9.81 m/s^2 along -z) acts.
        viscous: Link-side viscous coefficients, N*m*s/rad, shape (n,), or ``None``.
        coulomb: Link-side Coulomb levels, shape (n, 2): ``(Tc+ >= 0, Tc- <= 0)``, or ``None``.
        armature: Link-side reflected rotor inertia, kg*m^2, shape (n,), or ``None``.
        payload_kg: Point mass at the spec's payload link, kg.
        gui: Connect with PyBullet's GUI instead of headless DIRECT mode.
    """

    def __init__(
        self,
        spec: RobotSpec,
        *,
        physics_hz: float,
        gravity: bool,
        viscous: np.ndarray | None,
        coulomb: np.ndarray | None,
        armature: np.ndarray | None,
        payload_kg: float,
        gui: bool = False,
    ) -> None:
        self.spec = spec
        self.n = spec.n_joints
        self.physics_dt = 1.0 / physics_hz
        self.gravity = gravity
        self.viscous = None if viscous is None or not np.any(viscous) else np.asarray(viscous, float)
        self.coulomb = None if coulomb is None or not np.any(coulomb) else np.asarray(coulomb, float)
        self.armature = (
            None if armature is None or not np.any(armature) else np.asarray(armature, float)
        )
        self.payload_kg = float(payload_kg)
        mode = pybullet.GUI if gui else pybullet.DIRECT
        with _quiet_stdout():
            self._client = bullet_client.BulletClient(connection_mode=mode)
        self._cid = self._client._client
        self._body = -1
        self._joints: list[int] = []
        self._friction = np.zeros(self.n)
        self._zeros = [0.0] * self.n

    # ------------------------------------------------------------------ set-up
    @property
    def client_id(self) -> int:
        """The PyBullet physics client id owned by this simulator."""
        return self._cid

    def reset(self, q: np.ndarray, qd: np.ndarray) -> None:
        """Rebuild the world from scratch and place the arm at ``(q, qd)``.

        A fresh ``resetSimulation`` + ``loadURDF`` is deterministic, where ``resetJointState``
        after a run is not reliably so (bullet3 #2442).
        """
        pb, cid = pybullet, self._cid
        pb.resetSimulation(physicsClientId=cid)
        pb.setTimeStep(self.physics_dt, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=cid
        )
        pb.setGravity(0.0, 0.0, -GRAVITY if self.gravity else 0.0, physicsClientId=cid)
        with _quiet_stdout():
            body = pb.loadURDF(
                asset_path(self.spec.urdf),
                useFixedBase=True,
                flags=pb.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=cid,
            )
        self._body = body
        names = {}
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            info = pb.getJointInfo(body, j, physicsClientId=cid)
            names[info[1].decode()] = j
            names["link:" + info[12].decode()] = j
        self._joints = [names[name] for name in self.spec.joint_names]
        self.lower = np.array(
            [pb.getJointInfo(body, j, physicsClientId=cid)[8] for j in self._joints]
        )
        self.upper = np.array(
            [pb.getJointInfo(body, j, physicsClientId=cid)[9] for j in self._joints]
        )
        for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
            pb.changeDynamics(
                body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                maxJointVelocity=1e4,
                physicsClientId=cid,
            )
        # In calls of their own: passed beside the damping arguments, they are silently dropped.
        for link, diagonal in self.spec.restore_inertia.items():
            pb.changeDynamics(body, link, localInertiaDiagonal=list(diagonal), physicsClientId=cid)
        if self.payload_kg > 0.0:
            pb.changeDynamics(
                body, names["link:" + self.spec.payload_link], mass=self.payload_kg,
                physicsClientId=cid,
            )
        # Every joint starts with a velocity motor that holds it; switch it off once.
        pb.setJointMotorControlArray(
            body, self._joints, pb.VELOCITY_CONTROL, forces=self._zeros, physicsClientId=cid
        )
        for j, qj, qdj in zip(self._joints, q, qd):
            pb.resetJointState(body, j, float(qj), float(qdj), physicsClientId=cid)
        self._friction = np.zeros(self.n)

    # ------------------------------------------------------------------ dynamics
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and velocities, rad and rad/s."""
        states = pybullet.getJointStates(self._body, self._joints, physicsClientId=self._cid)
        return (
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """PyBullet's rigid-body mass matrix at ``q`` (without rotor inertia)."""
        return np.array(
            pybullet.calculateMassMatrix(self._body, list(map(float, q)), physicsClientId=self._cid)
        )

    def bias_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Gravity plus Coriolis/centrifugal torque ``h(q, qd)`` (inverse dynamics at qdd = 0)."""
        return np.array(
            pybullet.calculateInverseDynamics(
                self._body, list(map(float, q)), list(map(float, qd)), self._zeros,
                physicsClientId=self._cid,
            )
        )

    def joint_torque(self, tau: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The torque to hand PyBullet for one physics step, given the motor torque ``tau``.

        Adds viscous and Coulomb friction and the rotor-inertia correction described in the
        module docstring.
        """
        net = tau if self.viscous is None else tau - self.viscous * qd
        if self.armature is None and self.coulomb is None:
            return net
        m = self.mass_matrix(q)
        h = self.bias_torque(q, qd)
        m_total = m if self.armature is None else m + np.diag(self.armature)
        if self.coulomb is not None:
            w = self.physics_dt * np.linalg.inv(m_total)
            v_free = qd + w @ (net - h)
            self._friction = solve_box_friction(
                w, v_free, self.coulomb[:, 1], self.coulomb[:, 0], self._friction
            )
            net = net - self._friction
        if self.armature is None:
            return net
        return m @ np.linalg.solve(m_total, net - h) + h

    def step(self, tau: np.ndarray, n_substeps: int) -> None:
        """Hold the motor torque ``tau`` (N*m) for ``n_substeps`` physics steps."""
        pb, cid, body, joints = pybullet, self._cid, self._body, self._joints
        tau = np.asarray(tau, dtype=float)
        for _ in range(n_substeps):
            q, qd = self.state()
            applied = self.joint_torque(tau, q, qd)
            pb.setJointMotorControlArray(
                body, joints, pb.TORQUE_CONTROL, forces=applied.tolist(), physicsClientId=cid
            )
            pb.stepSimulation(physicsClientId=cid)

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
        self, width: int, height: int, target: tuple[float, float, float], distance: float,
        yaw: float, pitch: float,
    ) -> np.ndarray:
        """An RGB image, shape (height, width, 3), uint8, from PyBullet's TinyRenderer."""
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            target, distance, yaw, pitch, 0.0, 2, physicsClientId=self._cid
        )
        proj = pybullet.computeProjectionMatrixFOV(
            50.0, width / height, 0.05, 20.0, physicsClientId=self._cid
        )
        _, _, rgba, _, _ = pybullet.getCameraImage(
            width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER,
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

