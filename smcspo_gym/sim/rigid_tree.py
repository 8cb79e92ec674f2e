"""The rigid-body dynamics of a URDF's actuated chain: :class:`RigidTree`, no PyBullet.

:class:`RigidTree` is the rigid-body model of an arm with the actuated joints free and every
other joint fixed at its zero (built from a parsed URDF, :mod:`smcspo_gym.sim.urdf`):

- :meth:`RigidTree.mass_matrix`: ``M(q)`` by the composite-rigid-body algorithm (Walker and Orin
  1982; Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 6), in the compiled extension
  ``smcspo_gym.sim._rigid`` when it is built, else in numpy (:meth:`RigidTree.mass_matrix_numpy`,
  the reference implementation; ``tests/sim/test_urdf.py`` checks that both agree and that
  they equal PyBullet's ``calculateMassMatrix``);
- :meth:`RigidTree.inverse_dynamics`: ``M(q) qdd + C(q, qd) qd + g(q)`` by the recursive
  Newton-Euler algorithm (Luh, Walker and Paul 1980), in numpy.

The URDF conventions followed (ROS ``urdf`` specification): a joint's frame is its child link's
frame, placed by ``<origin xyz rpy>`` (fixed axes roll-pitch-yaw, ``R = Rz(y) Ry(p) Rx(r)``,
:func:`rpy_matrix`) in the parent link's frame.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from agents import validation

try:
    from smcspo_gym.sim import _rigid
except ImportError:  # not built: the numpy implementation serves
    _rigid = None


class UrdfTree(Protocol):
    """What :meth:`RigidTree.build` reads of a parsed URDF (:class:`smcspo_gym.sim.urdf.Urdf`)."""

    root: str
    joints: Sequence[Any]
    links: Mapping[str, Any]


def rpy_matrix(rpy: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues' formula)."""
    x, y, z = (float(a) for a in axis)
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    return np.array(
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    )


@dataclass(frozen=True)
class RigidTree:
    """The rigid-body model of a URDF with some rotary joints actuated and the rest fixed.

    Each actuated joint moves one *body*: its child link and every link attached to it by joints
    that are not actuated (fixed at their zero). Body ``k``'s joint frame sits at ``origins[k]``
    (rotation, translation) in its parent body's frame (the root link's for ``parent[k] = -1``),
    turns about ``axes[k]``, and carries ``masses[k]`` at ``coms[k]`` with ``inertias[k]``
    about that centre, all in body ``k``'s frame. Plain numbers: a tree pickles and compares.

    Attributes:
        joint_names: The actuated joints, in tree order.
        parent: Parent body index per body (-1: the root).
        rotations: The fixed rotation of each joint frame in its parent body frame, row-major 9.
        translations: The fixed translation, 3 per body.
        axes: The unit joint axes, 3 per body.
        masses: Body masses, kg.
        coms: Body centres of mass in the body frame, 3 per body.
        inertias: Body inertia tensors about the centre of mass, body frame, row-major 9.
    """

    joint_names: tuple[str, ...]
    parent: tuple[int, ...]
    rotations: tuple[tuple[float, ...], ...]
    translations: tuple[tuple[float, ...], ...]
    axes: tuple[tuple[float, ...], ...]
    masses: tuple[float, ...]
    coms: tuple[tuple[float, ...], ...]
    inertias: tuple[tuple[float, ...], ...]
    _packed: bytes | None = field(default=None, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        packed = None
        if _rigid is not None and 0 < len(self.parent) <= 64:
            packed = _rigid.pack(
                [float(b) for b in self.parent],
                [x for r in self.rotations for x in r],
                [x for t in self.translations for x in t],
                [x for a in self.axes for x in a],
                list(self.masses),
                [x for c in self.coms for x in c],
                [x for i in self.inertias for x in i],
            )
        object.__setattr__(self, "_packed", packed)

    @property
    def compiled(self) -> bool:
        """Whether :meth:`mass_matrix` runs in the compiled extension ``_rigid``."""
        return self._packed is not None

    @property
    def n(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @classmethod
    def build(cls, urdf: UrdfTree, actuated: tuple[str, ...]) -> RigidTree:
        """The tree of ``urdf`` with ``actuated`` (rotary, in tree order) free, the rest fixed."""
        names = set(actuated)
        body_of: dict[str, int] = {urdf.root: -1}
        # Pose of each link in its body's frame.
        pose: dict[str, tuple[np.ndarray, np.ndarray]] = {urdf.root: (np.eye(3), np.zeros(3))}
        parent, rots, trans, axes = [], [], [], []
        for joint in urdf.joints:  # tree order: a joint's parent link is placed before it
            b_parent = body_of[joint.parent]
            r_parent, p_parent = pose[joint.parent]
            r_joint = r_parent @ rpy_matrix(joint.rpy)
            p_joint = p_parent + r_parent @ np.array(joint.xyz)
            if joint.name in names:
                parent.append(b_parent)
                rots.append(tuple(r_joint.ravel().tolist()))
                trans.append(tuple(p_joint.tolist()))
                axes.append(tuple(float(a) for a in joint.axis))
                body_of[joint.child] = len(parent) - 1
                pose[joint.child] = (np.eye(3), np.zeros(3))
            else:
                body_of[joint.child] = b_parent
                pose[joint.child] = (r_joint, p_joint)
        n = len(parent)
        mass = np.zeros(n)
        first = np.zeros((n, 3))
        second = np.zeros((n, 3, 3))  # inertia about the body origin
        for name, link in urdf.links.items():
            b = body_of[name]
            if b < 0 or link.mass == 0.0 and not any(link.inertia):
                continue
            r, p = pose[name]
            c = p + r @ np.array(link.com)
            inertia = r @ link.inertia_matrix() @ r.T
            mass[b] += link.mass
            first[b] += link.mass * c
            second[b] += inertia + link.mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        coms, inertias = [], []
        for b in range(n):
            c = first[b] / mass[b] if mass[b] > 0.0 else np.zeros(3)
            about_com = second[b] - mass[b] * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
            coms.append(tuple(c.tolist()))
            inertias.append(tuple(about_com.ravel().tolist()))
        return cls(
            joint_names=tuple(actuated),
            parent=tuple(parent),
            rotations=tuple(rots),
            translations=tuple(trans),
            axes=tuple(axes),
            masses=tuple(mass.tolist()),
            coms=tuple(coms),
            inertias=tuple(inertias),
        )

    # ------------------------------------------------------------------ kinematics
    def _poses(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (n, 3, 3) and origin (n, 3) of every body frame at ``q``."""
        n = self.n
        rot = np.zeros((n, 3, 3))
        pos = np.zeros((n, 3))
        for k in range(n):
            r0 = np.array(self.rotations[k]).reshape(3, 3)
            p0 = np.array(self.translations[k])
            r_joint = r0 @ axis_rotation(np.array(self.axes[k]), float(q[k]))
            b = self.parent[k]
            if b < 0:
                rot[k], pos[k] = r_joint, p0
            else:
                rot[k], pos[k] = rot[b] @ r_joint, pos[b] + rot[b] @ p0
        return rot, pos

    def mass_matrix_numpy(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` by the composite-rigid-body algorithm, in numpy (the reference), (n, n).

        For each body ``i``, the composite of ``i`` and its descendants (mass ``m``, centre
        ``c``, inertia ``I`` about ``c``, world frame); the momentum it gets from a unit rate of
        joint ``i`` is ``m z_i x (c - p_i)`` (linear) and ``I z_i + (c - p_j) x m z_i x (c - p_i)``
        (angular, about ``p_j``); ``M_ji`` is its component along ``z_j`` for every ancestor
        ``j`` of ``i`` (and ``j = i``).
        """
        n = self.n
        rot, pos = self._poses(np.asarray(q, dtype=float))
        axis = np.array([rot[k] @ np.array(self.axes[k]) for k in range(n)])
        m = np.array(self.masses)
        c = np.array([pos[k] + rot[k] @ np.array(self.coms[k]) for k in range(n)])
        inertia = np.array(
            [rot[k] @ np.array(self.inertias[k]).reshape(3, 3) @ rot[k].T for k in range(n)]
        )
        # Composite bodies, leaves first (parents have smaller indices than their children).
        cm, cc, ci = m.copy(), c.copy(), inertia.copy()
        for k in range(n - 1, -1, -1):
            b = self.parent[k]
            if b < 0:
                continue
            total = cm[b] + cm[k]
            centre = (cm[b] * cc[b] + cm[k] * cc[k]) / total if total > 0.0 else cc[b]
            ci[b] = ci[b] + _shift(cm[b], cc[b] - centre) + ci[k] + _shift(cm[k], cc[k] - centre)
            cm[b], cc[b] = total, centre
        out = np.zeros((n, n))
        for i in range(n):
            linear = cm[i] * np.cross(axis[i], cc[i] - pos[i])
            j = i
            while j >= 0:
                angular = ci[i] @ axis[i] + np.cross(cc[i] - pos[j], linear)
                out[j, i] = out[i, j] = float(axis[j] @ angular)
                j = self.parent[j]
        return out

    def mass_matrix(self, q: np.ndarray | list[float]) -> np.ndarray:
        """``M(q)``, kg*m^2, (n, n): compiled when ``_rigid`` is built, else numpy."""
        packed = self._packed
        if packed is None:
            return self.mass_matrix_numpy(np.asarray(q, dtype=float))
        out = np.empty((self.n, self.n))
        _rigid.mass_matrix_into(packed, q, out)
        return out

    def mass_matrix_rows(self, q: list[float] | np.ndarray) -> list[list[float]]:
        """:meth:`mass_matrix` as nested lists of plain floats."""
        packed = self._packed
        if packed is None:
            return self.mass_matrix_numpy(np.asarray(q, dtype=float)).tolist()
        return _rigid.mass_matrix(packed, q)

    def __getstate__(self) -> dict[str, object]:
        state = dict(self.__dict__)
        state.pop("_packed", None)  # rebuilt where it is unpickled (the extension may differ)
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)
        self.__post_init__()

    def inverse_dynamics(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        gravity: tuple[float, float, float] = (0.0, 0.0, -9.81),
    ) -> np.ndarray:
        """``M(q) qdd + C(q, qd) qd + g(q)`` by recursive Newton-Euler, N*m, (n,).

        World-frame vectors: the base accelerates at ``-gravity``; each body's angular velocity
        and acceleration, and its centre's acceleration, are propagated out from the root, and
        the forces and moments back in; the joint torque is the moment about the joint axis.
        """
        n = self.n
        q, qd, qdd = (_vector(name, x, n) for name, x in (("q", q), ("qd", qd), ("qdd", qdd)))
        rot, pos = self._poses(q)
        axis = np.array([rot[k] @ np.array(self.axes[k]) for k in range(n)])
        omega = np.zeros((n, 3))
        alpha = np.zeros((n, 3))
        acc = np.zeros((n, 3))  # acceleration of the body-frame origin
        base_acc = -np.array(gravity, dtype=float)
        for k in range(n):
            b = self.parent[k]
            w_p = np.zeros(3) if b < 0 else omega[b]
            a_p = np.zeros(3) if b < 0 else alpha[b]
            o_p = np.zeros(3) if b < 0 else pos[b]
            v_p = base_acc if b < 0 else acc[b]
            r = pos[k] - o_p
            acc[k] = v_p + np.cross(a_p, r) + np.cross(w_p, np.cross(w_p, r))
            omega[k] = w_p + axis[k] * qd[k]
            alpha[k] = a_p + axis[k] * qdd[k] + np.cross(w_p, axis[k] * qd[k])
        force = np.zeros((n, 3))
        moment = np.zeros((n, 3))  # about the body-frame origin
        for k in range(n):
            m = self.masses[k]
            d = rot[k] @ np.array(self.coms[k])
            inertia = rot[k] @ np.array(self.inertias[k]).reshape(3, 3) @ rot[k].T
            a_c = acc[k] + np.cross(alpha[k], d) + np.cross(omega[k], np.cross(omega[k], d))
            force[k] = m * a_c
            moment[k] = (
                inertia @ alpha[k] + np.cross(omega[k], inertia @ omega[k]) + np.cross(d, m * a_c)
            )
        tau = np.zeros(n)
        for k in range(n - 1, -1, -1):
            tau[k] = float(axis[k] @ moment[k])
            b = self.parent[k]
            if b >= 0:
                force[b] += force[k]
                moment[b] += moment[k] + np.cross(pos[k] - pos[b], force[k])
        return tau


def _shift(mass: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term ``m (|d|^2 E - d d^T)``."""
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _vector(name: str, value: Any, n: int) -> np.ndarray:
    """``value`` as ``n`` finite floats, or a ``ValueError`` naming the argument ``name``."""
    if isinstance(value, (str, bytes)) or np.ndim(value) != 1:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    try:
        return np.array(validation.per_joint(name, value, n))
    except ValueError:
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}") from None
