"""The PyBullet simulator of one arm: physics substeps, friction, rotor inertia and payload.

This module knows nothing of Gymnasium. It owns one PyBullet connection (``BulletClient``) and
the body loaded in it; no global client id is used anywhere.

What PyBullet lacks, and how it is added here (see REFERENCE.md, section 2):

- Rotor inertia (armature) ``A = diag(Jm G^2)``, exactly. With ``M`` PyBullet's mass matrix and
  ``h`` its bias torque (gravity, Coriolis), the torque handed to PyBullet is
  ``tau' = M (M + A)^-1 (tau - h) + h``, so that PyBullet's acceleration is
  ``(M + A)^-1 (tau - h)``.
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

The physics steps of :meth:`Simulator.step` run in C when the optional extension
``smcspo_gym.sim._substeps`` (``_substeps.c``) was built at install. It makes the same PyBullet
calls and the same floating-point operations in the same order as :meth:`Simulator._step_python` and
:meth:`Simulator.joint_torque`, the reference implementation here, so both give bit-identical
states (``tests/test_native_substeps.py``). A change to the physics must be made in both.
"""

from __future__ import annotations

import contextlib
import os
import sys
import warnings
from collections.abc import Iterator, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.sim import linalg
from smcspo_gym.sim.linalg import Matrix

GRAVITY = 9.81

#: Largest arm the compiled substep loop serves (its closed-form inverse goes up to 3x3).
NATIVE_MAX_JOINTS = 3

try:
    from smcspo_gym.sim import _substeps
except ImportError:  # not built (no C compiler at install time): the Python loop is used
    _substeps = None


def native_available() -> bool:
    """Whether the compiled physics loop ``smcspo_gym.sim._substeps`` is built and importable."""
    return _substeps is not None


def asset_path(name: str) -> str:
    """Absolute path of a file in ``assets/``.

    In a source tree or an editable install that is ``<repo>/assets``; a wheel installs the same
    folder as the ``smcspo_gym.assets`` package.
    """
    source = Path(__file__).resolve().parents[2] / "assets" / name
    if source.is_file():
        return str(source)
    return str(resources.files("smcspo_gym.assets").joinpath(name))


@contextlib.contextmanager
def _silenced(fd: int) -> Iterator[None]:
    """Silence C-level prints on file descriptor ``fd`` (PyBullet's banner and load warnings)."""
    stream = sys.stdout if fd == 1 else sys.stderr
    try:
        stream.flush()
        saved = os.dup(fd)
    except (AttributeError, OSError, ValueError):
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def quiet_stdout() -> contextlib.AbstractContextManager[None]:
    """Silence PyBullet's stdout prints (the known 'Bad inertia tensor' warnings, 'argv[0]=')."""
    return _silenced(1)


# pybullet prints its build banner on stderr when imported; keep it out of every error message.
with _silenced(2):
    import pybullet
    from pybullet_utils import bullet_client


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
        native: Run :meth:`step`'s physics loop in the compiled extension (bit-identical, a few
            times faster): ``None`` (default) when it is built and the arm has at most three
            joints, ``False`` never (the Python reference), ``True`` always (``RuntimeError``
            if it cannot).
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
        native: bool | None = None,
    ) -> None:
        self.spec = spec
        self.n = spec.n_joints
        self.physics_dt = 1.0 / physics_hz
        self.gravity = gravity
        self.viscous = (
            None if viscous is None or not np.any(viscous) else np.asarray(viscous, float)
        )
        self.coulomb = (
            None if coulomb is None or not np.any(coulomb) else np.asarray(coulomb, float)
        )
        self.armature = (
            None if armature is None or not np.any(armature) else np.asarray(armature, float)
        )
        self.payload_kg = float(payload_kg)
        # Plain-float copies for the per-physics-step hot path.
        self._viscous = None if self.viscous is None else self.viscous.tolist()
        self._armature = None if self.armature is None else self.armature.tolist()
        self._coulomb_hi = None if self.coulomb is None else self.coulomb[:, 0].tolist()
        self._coulomb_lo = None if self.coulomb is None else self.coulomb[:, 1].tolist()
        if native and _substeps is None:
            raise RuntimeError(
                "native=True, but the compiled extension smcspo_gym.sim._substeps is not built; "
                "reinstall smcspo-gym where a C compiler is available, or pass native=None"
            )
        if native and self.n > NATIVE_MAX_JOINTS:
            raise RuntimeError(
                f"native=True, but the compiled extension serves at most {NATIVE_MAX_JOINTS} "
                f"joints and this arm has {self.n}; pass native=None"
            )
        if native is None and _substeps is None:
            warnings.warn(
                "smcspo_gym.sim._substeps (the compiled physics loop) is not built: the physics "
                "runs in Python, with the same results, about twice as slowly; reinstall "
                "smcspo-gym where a C compiler is available to build it",
                RuntimeWarning,
                stacklevel=2,
            )
        #: Whether :meth:`step` runs in the compiled extension.
        self.native = (
            _substeps is not None and self.n <= NATIVE_MAX_JOINTS if native is None else native
        )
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

    # ------------------------------------------------------------------ set-up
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
        with quiet_stdout():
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
            payload = names["link:" + self.spec.payload_link]
            pb.changeDynamics(body, payload, mass=self.payload_kg, physicsClientId=cid)
            # A point mass: PyBullet gives a shapeless link a small inertia of its own with the
            # mass; zero it (in a call of its own, before any mass-matrix query).
            pb.changeDynamics(
                body, payload, localInertiaDiagonal=[0.0, 0.0, 0.0], physicsClientId=cid
            )
        # Every joint starts with a velocity motor that holds it; switch it off once.
        pb.setJointMotorControlArray(
            body, self._joints, pb.VELOCITY_CONTROL, forces=self._zeros, physicsClientId=cid
        )
        for j, qj, qdj in zip(self._joints, q, qd):
            pb.resetJointState(body, j, float(qj), float(qdj), physicsClientId=cid)
        self._friction = [0.0] * self.n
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

    def joint_torque(self, tau: list[float], q: list[float], qd: list[float]) -> list[float]:
        """The torque to hand PyBullet for one physics step, given the motor torque ``tau``.

        Adds viscous and Coulomb friction and the rotor-inertia correction described in the
        module docstring. With ``qdd = (M + A)^-1 (tau_net - h)``, the armature torque
        ``M (M + A)^-1 (tau_net - h) + h`` equals ``tau_net - A qdd``, which is what is computed.
        Plain floats: this runs at every physics step.
        """
        visc = self._viscous
        net = list(tau) if visc is None else [t - b * v for t, b, v in zip(tau, visc, qd)]
        arm = self._armature
        hi = self._coulomb_hi
        if arm is None and hi is None:
            return net
        cid = self._cid
        h = None
        if hi is not None and not any(qd):
            # At rest: if friction can hold every joint, its exact solution is the static torque
            # (no viscous term at rest), and the arm stays exactly still.
            h = pybullet.calculateInverseDynamics(
                self._body, q, qd, self._zeros, physicsClientId=cid
            )
            static = [t - x for t, x in zip(net, h)]
            if all(lw <= s <= u for s, lw, u in zip(static, self._coulomb_lo, hi)):
                self._friction = static
                return list(h)
        m = pybullet.calculateMassMatrix(self._body, q, physicsClientId=cid)
        if h is None:
            h = pybullet.calculateInverseDynamics(
                self._body, q, qd, self._zeros, physicsClientId=cid
            )
        m_inv = linalg.inv(m, arm)  # (M + A)^-1, the diagonal added inside the closed form
        qdd = linalg.matvec(m_inv, [a - b for a, b in zip(net, h)])
        if hi is not None:
            lo = self._coulomb_lo
            dt = self.physics_dt
            v_free = [v + dt * a for v, a in zip(qd, qdd)]
            # Fast path: every joint slips in the direction of its free motion.
            f = [u if v > 0.0 else lw for u, lw, v in zip(hi, lo, v_free)]
            dv = linalg.matvec(m_inv, f)
            for vf, d in zip(v_free, dv):
                if (vf - dt * d) * vf <= 0.0:
                    w = [[dt * x for x in row] for row in m_inv]
                    f = solve_box_friction(w, v_free, lo, hi, self._friction)
                    dv = linalg.matvec(m_inv, f)
                    break
            self._friction = f
            net = [a - b for a, b in zip(net, f)]
            qdd = [a - b for a, b in zip(qdd, dv)]
        if arm is None:
            return net
        return [t - a * x for t, a, x in zip(net, arm, qdd)]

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
            )
        else:
            q, qd = self._step_python(tau_list, n_substeps)
        self._q, self._qd = q, qd
        return q, qd

    def _step_python(self, tau: list[float], n_substeps: int) -> tuple[list[float], list[float]]:
        """The physics substeps of :meth:`step` in Python: the reference implementation."""
        pb, cid, body, joints = pybullet, self._cid, self._body, self._joints
        torque_mode = pybullet.TORQUE_CONTROL
        q, qd = self._q, self._qd
        # Without viscous, armature and Coulomb terms the torque is tau whatever the state, and
        # the joints need reading only after the last step.
        state_free = self._viscous is None and self._armature is None and self._coulomb_hi is None
        for k in range(n_substeps):
            applied = self.joint_torque(tau, q, qd)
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
