"""The world build of :class:`~smcspo_gym.sim.simulator.Simulator`: PyBullet, quietly, and the arm.

:func:`build` rebuilds one client's world from scratch: the engine's settings, the URDF (a copy
with the non-actuated joints fixed where the arm has some), and the link data PyBullet gets wrong
or the drive model owns (damping off, inertias restored, massless links, the mass scale, the
payload). PyBullet's traps are documented where they bite: arguments that are silently dropped
when passed together, inertias reset by a mass change.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Protocol

import numpy as np

GRAVITY = 9.81

#: URDF copies with non-actuated joints fixed, per (path, joints), made once per process.
_FIXED_COPIES: dict[tuple[str, tuple[str, ...]], str] = {}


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
    from pybullet_utils import bullet_client  # noqa: F401 - imported here, quietly, for the simulator


class Arm(Protocol):
    """What the simulator reads of an arm's description (a RobotSpec has it all)."""

    @property
    def urdf(self) -> str: ...  # noqa: D102 - file name under assets/
    @property
    def joint_names(self) -> tuple[str, ...]: ...  # noqa: D102 - actuated joints, in order
    @property
    def payload_link(self) -> str: ...  # noqa: D102 - the link that carries the payload
    @property
    def restore_inertia(self) -> Mapping[int, tuple[float, float, float]]: ...  # noqa: D102


@dataclass(frozen=True)
class Body:
    """The arm as :func:`build` loaded it.

    Attributes:
        body: PyBullet's body id.
        joints: PyBullet indices of the actuated joints, in order.
        lower: Lower position limits of the actuated joints, rad.
        upper: Upper position limits, rad.
    """

    body: int
    joints: list[int]
    lower: np.ndarray
    upper: np.ndarray


def asset_path(name: str) -> str:
    """Absolute path of a file in ``assets/``.

    In a source tree or an editable install that is ``<repo>/assets``; a wheel installs the same
    folder as the ``smcspo_gym.assets`` package.
    """
    source = Path(__file__).resolve().parents[2] / "assets" / name
    if source.is_file():
        return str(source)
    return str(resources.files("smcspo_gym.assets").joinpath(name))


def fixed_urdf(path: str, fixed: tuple[str, ...]) -> str:
    """The path of a copy of the URDF with the joints ``fixed`` made fixed (cached)."""
    key = (path, fixed)
    if key not in _FIXED_COPIES:
        from smcspo_gym.sim import urdf

        _FIXED_COPIES[key] = urdf.fixed_copy(path, fixed)
    return _FIXED_COPIES[key]


def build(
    cid: int, spec: Arm, *, physics_dt: float, gravity: bool, mass_scale: float, payload_kg: float
) -> Body:
    """Rebuild client ``cid``'s world from scratch with the arm ``spec`` in it (see the module).

    A fresh ``resetSimulation`` + ``loadURDF`` is deterministic, where ``resetJointState`` after
    a run is not reliably so (bullet3 #2442). The joints are left where the URDF puts them, with
    their velocity motors on: the caller places the arm.
    """
    pb = pybullet
    pb.resetSimulation(physicsClientId=cid)
    pb.setTimeStep(physics_dt, physicsClientId=cid)
    pb.setPhysicsEngineParameter(
        numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=cid
    )
    pb.setGravity(0.0, 0.0, -GRAVITY if gravity else 0.0, physicsClientId=cid)
    path = asset_path(spec.urdf)
    fixed = tuple(getattr(spec, "fixed_joints", ()))
    if fixed:  # movable joints that are not actuated: a copy of the URDF with them fixed
        path = fixed_urdf(path, fixed)
    with quiet_stdout():
        body = pb.loadURDF(
            path, useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid
        )
    names = {}
    for j in range(pb.getNumJoints(body, physicsClientId=cid)):
        info = pb.getJointInfo(body, j, physicsClientId=cid)
        names[info[1].decode()] = j
        names["link:" + info[12].decode()] = j
    joints = [names[name] for name in spec.joint_names]
    lower, upper = _position_limits(cid, body, joints, getattr(spec, "position_limits", None))
    _clear_damping(cid, body)
    _restore_inertias(cid, body, spec, names)
    if mass_scale != 1.0:
        _scale_masses(cid, body, mass_scale)
    if payload_kg > 0.0:
        payload = names["link:" + spec.payload_link]
        pb.changeDynamics(body, payload, mass=payload_kg, physicsClientId=cid)
        # A point mass: PyBullet gives a shapeless link a small inertia of its own with the
        # mass; zero it (in a call of its own, before any mass-matrix query).
        pb.changeDynamics(body, payload, localInertiaDiagonal=[0.0, 0.0, 0.0], physicsClientId=cid)
    return Body(body, joints, lower, upper)


def _position_limits(
    cid: int, body: int, joints: list[int], limits: object
) -> tuple[np.ndarray, np.ndarray]:
    """The spec's position limits, or the URDF's as PyBullet reads them (``limits`` None)."""
    if limits is None:
        info = [pybullet.getJointInfo(body, j, physicsClientId=cid) for j in joints]
        return np.array([i[8] for i in info]), np.array([i[9] for i in info])
    pairs = list(limits)  # type: ignore[call-overload]
    return (
        np.array([lo for lo, _ in pairs], dtype=float),
        np.array([hi for _, hi in pairs], dtype=float),
    )


def _clear_damping(cid: int, body: int) -> None:
    """No damping of PyBullet's own: friction is the drive model's."""
    pb = pybullet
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
    # PyBullet keeps a URDF's <dynamics damping> when jointDamping is passed beside the other
    # arguments above; zero it in a call of its own.
    for j in range(pb.getNumJoints(body, physicsClientId=cid)):
        if pb.getJointInfo(body, j, physicsClientId=cid)[6] != 0.0:
            pb.changeDynamics(body, j, jointDamping=0.0, physicsClientId=cid)


def _restore_inertias(cid: int, body: int, spec: Arm, names: dict[str, int]) -> None:
    """The inertias PyBullet reads wrong, and the massless links, as the spec gives them."""
    pb = pybullet
    # In calls of their own: passed beside the damping arguments, they are silently dropped.
    for link, diagonal in spec.restore_inertia.items():
        pb.changeDynamics(body, link, localInertiaDiagonal=list(diagonal), physicsClientId=cid)
    # Links without <inertial> are massless (URDF); PyBullet gives them 1 kg and unit inertia.
    for link in getattr(spec, "massless_links", ()):
        index = names.get("link:" + link)
        if index is not None:
            pb.changeDynamics(body, index, mass=0.0, physicsClientId=cid)
            pb.changeDynamics(
                body, index, localInertiaDiagonal=[0.0, 0.0, 0.0], physicsClientId=cid
            )
    for link, diagonal in getattr(spec, "restore_inertia_links", {}).items():
        index = names.get("link:" + link)
        if index is not None:
            pb.changeDynamics(body, index, localInertiaDiagonal=list(diagonal), physicsClientId=cid)


def _scale_masses(cid: int, body: int, scale: float) -> None:
    """Multiply every link's mass and inertia diagonal by ``scale`` (at reset).

    Read after the inertias are restored, so the restored inertias are scaled too. Mass and
    inertia are set in calls of their own (PyBullet drops arguments it takes together with
    others, and setting a mass can reset a shapeless link's inertia).
    """
    pb = pybullet
    for link in range(-1, pb.getNumJoints(body, physicsClientId=cid)):
        info = pb.getDynamicsInfo(body, link, physicsClientId=cid)
        mass, inertia = info[0], info[2]
        pb.changeDynamics(body, link, mass=scale * mass, physicsClientId=cid)
        pb.changeDynamics(
            body, link, localInertiaDiagonal=[scale * x for x in inertia], physicsClientId=cid
        )
