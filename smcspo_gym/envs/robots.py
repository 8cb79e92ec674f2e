"""Per-arm data that a URDF cannot hold: drive parameters, sensing, references, models, defaults.

The rigid-body data of each plant lives in its URDF under ``assets/``. What lives here is all
that differs per arm and is not rigid-body data: the drive data (gear ratio G, rotor inertia Jm,
viscous B and Coulomb Tc friction), the torque limits of the action space, the paper's sensing
and timing defaults, the default reference, the controllers' nominal models, the camera and the
residual-RL defaults. No module branches on a robot's name: a new arm is a new
:class:`RobotSpec` (``tests/env/test_envs.py`` builds a one-joint arm from data alone).

PUMA 560 drive data are the Corke & Armstrong-Helouvry values as catalogued on the motor side by
roboticstoolbox-python (``Puma560.py``); ``tests/sim/test_puma_model.py`` checks them against the
toolbox. They are converted to the link side here, once:

- reflected rotor inertia ``Jm * G**2``;
- viscous friction ``B * G**2``;
- Coulomb friction ``|G| * Tc``, ordered ``(for qd > 0, for qd < 0)``.

Any other arm is a :meth:`RobotSpec.from_urdf` away: its rigid-body data from its URDF, the rest
from keyword fields with defaults (``docs/arms.md``), and ``smcspo_gym.register_arm`` makes it a
Gymnasium id.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smcspo_gym.envs import nominal, trajectories
from smcspo_gym.envs.residual_scale import default_residual_scale
from smcspo_gym.sim import drive as drive_model
from smcspo_gym.sim import urdf as urdf_model


@dataclass(frozen=True)
class Camera:
    """Where ``render()`` looks from: PyBullet's ``computeViewMatrixFromYawPitchRoll`` inputs.

    Attributes:
        target: The point looked at, m.
        distance: Camera distance from the target, m.
        yaw: Degrees about the vertical.
        pitch: Degrees of elevation (negative: looking down).
    """

    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distance: float = 1.0
    yaw: float = 0.0
    pitch: float = -30.0

    def as_kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments of :meth:`Simulator.render`."""
        return {
            "target": self.target,
            "distance": self.distance,
            "yaw": self.yaw,
            "pitch": self.pitch,
        }


@dataclass(frozen=True)
class RobotSpec:
    """Everything about one arm that is not rigid-body data.

    Attributes:
        name: Short robot name, also the key of the paper's controller defaults.
        urdf: File name under ``assets/``.
        joint_names: Actuated URDF joints, in order.
        payload_link: URDF link that carries the ``payload_kg`` point mass.
        restore_inertia: Link index -> principal inertia (kg*m^2) that PyBullet zeroes on load
            because it violates the triangle inequality, to be restored with ``changeDynamics``.
        gear_ratio: Motor-to-link gear ratio G per joint (sign gives direction only).
        rotor_inertia: Jm per joint on the motor side, kg*m^2.
        viscous_motor: B per joint on the motor side, N*m*s/rad.
        coulomb_motor: (Tc for qd > 0, Tc for qd < 0) per joint on the motor side, N*m.
        viscous_link: Link-side viscous coefficient override, N*m*s/rad (SCARA's 5.5 is given on
            the link side directly). ``None`` means ``B * G**2``.
        torque_limit: Symmetric link-side torque limit per joint, N*m (the action space).
        velocity_limit: Joint speed beyond which the episode ends (the physics is declared
            unstable, or the arm's rated speed is exceeded), rad/s: one for all joints, or one
            per joint.
        control_hz: The paper's control rate.
        physics_hz: Default physics rate (see the env docstring for the accuracy measured).
        encoder_counts: Default encoder counts per motor revolution, ``None`` for ideal.
        coulomb_default: Default of the env's ``coulomb_friction`` option.
        gravity_default: Default of the env's ``gravity`` option.
        reference: Factory of the default reference trajectory (the paper's for its arms).
        nominal_models: ``spec -> {name: model}``, the controllers' nominal models; the first
            is the default (``"paper"`` for the paper's arms).
        camera: Where ``render()`` looks from.
        residual_scale: Residual-RL default: residual torque per unit action, N*m per joint.
        tachometer_ripple: Default relative tachometer ripple (the paper's 5 %).
        tachometer_segments: Ripple periods per motor revolution.
        position_limits: ``(lower, upper)`` per joint, rad, or ``None`` for the URDF's as
            PyBullet reads them. A continuous joint's are ``(-inf, inf)``.
        fixed_joints: Movable URDF joints that are not actuated: the simulator loads a copy of
            the URDF with these made ``fixed`` at their zero.
        massless_links: Links without ``<inertial>``, massless by the URDF specification, which
            the simulator sets to zero mass (PyBullet would give them 1 kg).
        restore_inertia_links: Link name -> principal inertia that PyBullet zeroes on load,
            like ``restore_inertia`` but by name.
        home: The home pose, rad, or ``None`` (the start of the default reference).
        sigmoid_friction: Gaz et al. 2019's joint friction model, ``(p1, p2, p3)`` per joint
            (:mod:`smcspo_gym.sim.drive`), link side, or ``None``; the env's
            ``sigmoid_friction`` option switches it.
        mass_scale_range: The env's ``mass_scale`` values, ``(low, high)``, where the plant
            works: above ``high`` Bullet's inverse dynamics may find a scaled link inertia
            asymmetric by a rounding error and raise (``SystemError`` at the first step);
            below ``low`` the explicit drive terms (viscous friction on a near-massless link)
            are unstable at the default physics rate.
    """

    name: str
    urdf: str
    joint_names: tuple[str, ...]
    payload_link: str
    restore_inertia: dict[int, tuple[float, float, float]]
    gear_ratio: tuple[float, ...]
    rotor_inertia: tuple[float, ...]
    viscous_motor: tuple[float, ...]
    coulomb_motor: tuple[tuple[float, float], ...]
    torque_limit: tuple[float, ...]
    velocity_limit: float | tuple[float, ...]
    control_hz: float
    physics_hz: float
    encoder_counts: float | None
    coulomb_default: bool
    gravity_default: bool
    reference: Callable[[], trajectories.Trajectory]
    nominal_models: Callable[[RobotSpec], Mapping[str, Any]]
    camera: Camera
    residual_scale: tuple[float, ...]
    viscous_link: tuple[float, ...] | None = None
    tachometer_ripple: float = 0.05
    tachometer_segments: int = field(default=7)
    position_limits: tuple[tuple[float, float], ...] | None = None
    fixed_joints: tuple[str, ...] = ()
    massless_links: tuple[str, ...] = ()
    restore_inertia_links: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    home: tuple[float, ...] | None = None
    sigmoid_friction: tuple[tuple[float, float, float], ...] | None = None
    mass_scale_range: tuple[float, float] = (0.1, 10.0)

    @property
    def n_joints(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

    @property
    def velocity_limits(self) -> tuple[float, ...]:
        """:attr:`velocity_limit` per joint, rad/s."""
        v = self.velocity_limit
        if isinstance(v, (int, float)):
            return (float(v),) * self.n_joints
        return tuple(float(x) for x in v)

    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str], **fields: Any) -> RobotSpec:
        """The spec of any arm from its URDF, and what a URDF cannot hold as ``fields``.

        The URDF is read and checked with the standard library (no PyBullet call); every field
        is checked too, so bad input raises ``ValueError`` naming the problem before any
        simulation starts. The fields, their defaults and the design rules are those of
        :func:`urdf_spec` (and ``docs/arms.md``).
        """
        return urdf_spec(path, **fields)

    @property
    def reflected_inertia(self) -> np.ndarray:
        """Link-side reflected rotor inertia ``Jm * G**2``, kg*m^2."""
        return np.array([jm * g * g for jm, g in zip(self.rotor_inertia, self.gear_ratio)])

    @property
    def viscous(self) -> np.ndarray:
        """Link-side viscous friction coefficient per joint, N*m*s/rad."""
        if self.viscous_link is not None:
            return np.array(self.viscous_link, dtype=float)
        return np.array([b * g * g for b, g in zip(self.viscous_motor, self.gear_ratio)])

    @property
    def coulomb(self) -> np.ndarray:
        """Link-side Coulomb levels, shape (n, 2): column 0 for qd > 0 (>= 0), 1 for qd < 0."""
        return np.array(
            [(abs(g) * tp, abs(g) * tn) for (tp, tn), g in zip(self.coulomb_motor, self.gear_ratio)]
        )


def _puma_nominal_models(spec: RobotSpec) -> dict[str, Any]:
    """Section 9's slender-rod model, and the same plus the catalogued reflected rotor inertia."""
    paper = nominal.PumaSlenderRod()
    return {
        "paper": paper,
        "paper+motor": nominal.AddedInertia(paper, tuple(spec.reflected_inertia.tolist())),
    }


def _scara_nominal_models(spec: RobotSpec) -> dict[str, Any]:
    """Section 8's model, eq. (51): the plant itself."""
    return {"paper": nominal.ScaraInertia()}


PUMA560 = RobotSpec(
    name="PUMA560",
    urdf="puma560.urdf",
    joint_names=("joint1", "joint2", "joint3"),
    payload_link="payload",
    # Link 1 (0, 0.35, 0) and link 3 (0.066, 0.086, 0.0125) violate the triangle inequality.
    restore_inertia={0: (0.0, 0.35, 0.0), 2: (0.066, 0.086, 0.0125)},
    gear_ratio=(-62.6111, 107.815, -53.7063),
    rotor_inertia=(200e-6, 200e-6, 200e-6),
    viscous_motor=(1.48e-3, 0.817e-3, 1.38e-3),
    coulomb_motor=((0.395, -0.435), (0.126, -0.071), (0.132, -0.105)),
    torque_limit=(100.0, 200.0, 100.0),
    velocity_limit=20.0,
    control_hz=600.0,
    physics_hz=6000.0,
    encoder_counts=5000,
    coulomb_default=True,
    gravity_default=True,
    reference=trajectories.paper_puma,
    nominal_models=_puma_nominal_models,
    camera=Camera(target=(0.2, 0.0, 0.6), distance=2.0, yaw=50.0, pitch=-20.0),
    # Comparable to the Corke Coulomb levels (24.7, 13.6, 7.1 N*m), the error the residual learns.
    residual_scale=(30.0, 15.0, 8.0),
    # Measured (issue 19): Bullet's inverse dynamics refuses mass_scale 27.29, 29.40, 30.13, ...
    # (the lowest failures of 1300 values in 1..40; 150 too), for a link inertia asymmetric by
    # 7e-15 kg*m^2; every value tried below 27.29 works, and down to 1e-12 (the reflected rotor
    # inertia keeps the joints' inertia up). A margin under 27.29, and 0.01 at the bottom.
    mass_scale_range=(0.01, 20.0),
)

SCARA = RobotSpec(
    name="SCARA",
    urdf="scara.urdf",
    joint_names=("joint1", "joint2"),
    payload_link="payload",
    restore_inertia={},
    gear_ratio=(1.0, 1.0),
    rotor_inertia=(0.0, 0.0),
    viscous_motor=(0.0, 0.0),
    viscous_link=(5.5, 5.5),
    # The paper's Section 8 plant has no Coulomb friction; a number given to the env's
    # ``coulomb_friction`` option is the level used, and ``True`` has no catalogue to draw on.
    coulomb_motor=((0.0, 0.0), (0.0, 0.0)),
    torque_limit=(50.0, 50.0),
    velocity_limit=20.0 * math.pi,
    control_hz=1000.0,
    physics_hz=10000.0,
    encoder_counts=None,
    coulomb_default=False,
    gravity_default=True,
    reference=trajectories.paper_scara,
    nominal_models=_scara_nominal_models,
    camera=Camera(target=(0.25, 0.0, 0.0), distance=1.0, yaw=0.0, pitch=-70.0),
    # About ten times SCARA's peak perturbation torque along the paper's motion (the viscous
    # friction, 5.5 N*m*s at 0.27 rad/s: about 1.5 N*m), within its 50 N*m limits.
    residual_scale=(10.0, 10.0),
    # Measured (issue 19): no Bullet failure from 1 to 1e9 (its inertias are diagonal, exactly
    # symmetric); below 0.0093 the 5.5 N*m*s/rad viscous friction on the near-massless links is
    # unstable at 10 kHz (the arm leaves its velocity limit in the first step). A margin of 5x.
    mass_scale_range=(0.05, 1000.0),
)

ROBOTS: dict[str, RobotSpec] = {spec.name: spec for spec in (PUMA560, SCARA)}


# ---------------------------------------------------------------------------- any arm, from a URDF
@dataclass(frozen=True)
class NominalModels:
    """A spec's ``nominal_models`` that hands out models built beforehand (picklable).

    Attributes:
        models: ``(name, model)`` pairs; the first is the default.
    """

    models: tuple[tuple[str, Any], ...]

    def __call__(self, spec: RobotSpec) -> dict[str, Any]:
        """The models by name, in order."""
        return dict(self.models)


@dataclass(frozen=True)
class CopyOf:
    """A spec's ``reference`` factory that hands out a fresh copy of one trajectory (picklable)."""

    trajectory: Any

    def __call__(self) -> Any:
        """A deep copy of the trajectory (a stateful reference is never shared between envs)."""
        return copy.deepcopy(self.trajectory)


@dataclass(frozen=True)
class DefaultReference:
    """A spec's ``reference`` factory for :func:`default_reference` (picklable, comparable)."""

    home: tuple[float, ...]
    limits: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float, ...]
    amplitude: float
    omega: float

    def __call__(self) -> trajectories.Harmonic:
        """A new default reference."""
        return default_reference(
            self.home, self.limits, self.velocity_limits, self.amplitude, self.omega
        )


#: ``from_urdf``'s fields and their defaults (``None``: derived, see :func:`urdf_spec`).
URDF_FIELDS: dict[str, Any] = {
    "name": None,
    "joints": None,
    "torque_limit": None,
    "position_limits": None,
    "velocity_limit": None,
    "viscous": None,
    "coulomb": None,
    "armature": None,
    "sigmoid_friction": None,
    "gear_ratio": None,
    "control_hz": 1000.0,
    "physics_hz": None,
    "encoder_counts": None,
    "gravity": True,
    "home": None,
    "reference": None,
    "reference_amplitude": 0.25,
    "reference_omega": math.pi / 2,
    "camera": None,
    "payload_link": None,
    "nominal_models": None,
    "lambda_d": None,
    "robust_gain": None,
    "robust_gain_factor": 3.0,
    "residual_scale": None,
    "tachometer_ripple": 0.05,
    "tachometer_segments": 7,
}

#: The least default robust gain, rad/s^2 (for a perturbation that vanishes along the reference).
MIN_ROBUST_GAIN = 1.0


def _per_joint_array(
    name: str, value: Any, n: int, *, positive: bool = False, minimum: float | None = None
) -> np.ndarray:
    """``value`` (a number, or one per joint) as a finite float array of shape (n,)."""
    if isinstance(value, (str, bytes, bool)):
        raise ValueError(f"{name} must be a number or {n} numbers (one per joint), got {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or {n} numbers, got {value!r}") from None
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise ValueError(
            f"{name} must be a number or {n} numbers (one per joint), got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array.tolist()}")
    if positive and np.any(array <= 0.0):
        raise ValueError(f"{name} must be positive, got {array.tolist()}")
    if minimum is not None and np.any(array < minimum):
        raise ValueError(f"{name} must be >= {minimum:g}, got {array.tolist()}")
    return array


def _coulomb_pairs(value: Any, n: int) -> np.ndarray:
    """Coulomb levels as (n, 2) ``(Tc+ >= 0, Tc- <= 0)``: from one level, n levels or n pairs."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"coulomb must be numbers, got {value!r}") from None
    if array.ndim <= 1:
        levels = _per_joint_array("coulomb", value, n, minimum=0.0)
        return np.stack([levels, -levels], axis=1)
    if array.shape != (n, 2) or not np.all(np.isfinite(array)):
        raise ValueError(
            f"coulomb must be a level, {n} levels or {n} (Tc+, Tc-) pairs, got shape {array.shape}"
        )
    if np.any(array[:, 0] < 0.0) or np.any(array[:, 1] > 0.0):
        raise ValueError(f"coulomb pairs must be (Tc+ >= 0, Tc- <= 0), got {array.tolist()}")
    return array


def default_reference(
    home: Sequence[float],
    limits: Sequence[tuple[float, float]],
    velocity_limits: Sequence[float],
    amplitude: float = 0.25,
    omega: float = math.pi / 2,
) -> trajectories.Harmonic:
    """The default reference of an arm from a URDF: a cosine excursion from the home pose.

    ``q_j(t) = home_j + a_j (1 - cos(omega t))``, eq. (57)'s form: it starts at rest at the home
    pose and swings out to ``home_j + 2 a_j`` and back every ``2 pi / omega``. Each joint swings
    to the side with more room, with ``|a_j| = min(amplitude, 0.4 room_j, 0.5 vmax_j / omega)``:
    the far end stays within 80 % of the room to the limit, and the peak speed ``|a_j| omega``
    within half the joint's velocity limit.
    """
    offsets, amplitudes = [], []
    for h, (lo, hi), vmax in zip(home, limits, velocity_limits):
        up, down = hi - h, h - lo
        room = max(up, down)
        a = min(amplitude, 0.4 * room, 0.5 * vmax / omega)
        a = a if up >= down else -a
        offsets.append(h + a)
        amplitudes.append(a)
    return trajectories.Harmonic(
        offset=offsets, amplitude=amplitudes, omega=omega, phase=-math.pi / 2
    )


def reference_torques(
    tree: urdf_model.RigidTree,
    reference: Any,
    drive: drive_model.Drive,
    gravity: bool,
    seconds: float,
    samples: int = 101,
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(q, qdd, tau)`` at ``samples`` instants of a reference tracked exactly over ``seconds``.

    At perfect tracking the plant moves as the reference, so its torque is the inverse dynamics
    ``tau = M qdd + h + B qd + A qdd + f`` (:meth:`RigidTree.inverse_dynamics`,
    :func:`~smcspo_gym.sim.drive.inverse_torque`).
    """
    g = (0.0, 0.0, -9.81 if gravity else 0.0)
    out = []
    for t in np.linspace(0.0, seconds, samples):
        q, qd, qdd = (np.asarray(x, dtype=float) for x in reference(float(t)))
        tau = tree.inverse_dynamics(q, qd, qdd, g) + np.array(
            drive_model.inverse_torque(drive, qd.tolist(), qdd.tolist())
        )
        out.append((q, qdd, tau))
    return out


def peak_perturbation(
    model: Any, samples: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> np.ndarray:
    """The peak ``|Psi|`` per joint along a reference tracked exactly, rad/s^2.

    Eq. (2) at each sample ``(q, qdd, tau)`` of :func:`reference_torques`:
    ``Psi = qdd - I_nom(q)^-1 tau`` for the nominal model ``I_nom``, everything the model leaves
    out (gravity, Coriolis, the drive, the inertia error).
    """
    peak = np.zeros(len(samples[0][0]))
    for q, qdd, tau in samples:
        psi = qdd - np.linalg.solve(np.asarray(model.inertia(q), dtype=float), tau)
        peak = np.maximum(peak, np.abs(psi))
    return peak


def urdf_spec(path: str | os.PathLike[str], **fields: Any) -> RobotSpec:
    """A :class:`RobotSpec` from a URDF and the fields a URDF cannot hold (``from_urdf``).

    Args:
        path: The URDF file. Mesh files are found as PyBullet finds them (relative to it).
        **fields: Each optional (defaults in :data:`URDF_FIELDS`):

            - ``name``: robot name (default: the URDF's ``<robot name>``).
            - ``joints``: the actuated joints, in the URDF's tree order (default: every
              ``revolute`` joint). ``continuous`` joints may be listed (no position limits);
              every other movable joint is fixed at its zero in the simulation.
            - ``torque_limit``: N*m, one or one per joint (default: the URDF's ``effort``).
            - ``position_limits``: ``(lower, upper)`` per joint, rad, within the URDF's
              (default: the URDF's; a continuous joint's are unbounded).
            - ``velocity_limit``: rad/s, one or per joint (default: the URDF's ``velocity``);
              the episode ends when a joint goes faster.
            - ``viscous``: link-side viscous friction, N*m*s/rad (default none).
            - ``coulomb``: link-side Coulomb friction: a level, one per joint, or
              ``(Tc+, Tc-)`` pairs, N*m (default none; the env's ``coulomb_friction`` option
              defaults to on when given).
            - ``armature``: link-side reflected rotor inertia ``Jm G^2``, kg*m^2 (default none).
            - ``sigmoid_friction``: Gaz et al. 2019's joint friction model, ``(p1, p2, p3)`` per
              joint, ``tau_f = p1 / (1 + exp(-p2 (qd + p3))) - p1 / (1 + exp(-p2 p3))`` N*m
              (:mod:`smcspo_gym.sim.drive`; default none).
            - ``gear_ratio``: motor-to-link ratio per joint (default 1), used by the encoders
              and the tachometer ripple only (the drive data above are link side).
            - ``control_hz`` (default 1000), ``physics_hz`` (default 10 x ``control_hz``).
            - ``encoder_counts``: counts per motor revolution, or ``None`` (ideal, default).
            - ``gravity``: default of the env's ``gravity`` option (default True).
            - ``home``: home pose, rad (default: 0, moved inside the limits if 0 is not).
            - ``reference``: a trajectory ``t -> (q, qd, qdd)`` (default:
              :func:`default_reference` with ``reference_amplitude`` (0.25 rad) and
              ``reference_omega`` (pi/2 rad/s)).
            - ``camera``: a :class:`Camera` (default: framed on the arm's reach).
            - ``payload_link``: the link that carries ``payload_kg`` (default: the child link
              of the last actuated joint).
            - ``nominal_models``: extra models by name, each an object with ``inertia(q)`` or a
              callable ``q -> I(q)`` (picklable for vector envs); ``"rigid"`` (the URDF's mass
              matrix, the default) and ``"diagonal"`` (its diagonal at ``home``) always come
              first.
            - ``lambda_d``: the controllers' pole, rad/s (default: eq. (47) with the control
              period as the dominant delay, ``control_hz / 15``).
            - ``robust_gain``: rad/s^2, one or per joint, for every model (default, per model:
              ``robust_gain_factor`` (3) times the peak ``|Psi|`` along the default reference
              tracked exactly (:func:`peak_perturbation`, over one period of the default
              reference, or the first 8 s of one given), at least :data:`MIN_ROBUST_GAIN`).
            - ``residual_scale``: residual-RL torque per unit action (default: what the joints
              take, :func:`~smcspo_gym.envs.residual_scale.default_residual_scale`).
            - ``tachometer_ripple`` (0.05), ``tachometer_segments`` (7).

    Raises:
        ValueError: For a URDF that is missing or does not parse, a joint that is not in it or
            cannot be actuated, a field of the wrong shape or sign, a limit the URDF lacks and
            no field gives. No PyBullet call is made.
    """
    unknown = sorted(set(fields) - set(URDF_FIELDS))
    if unknown:
        raise ValueError(
            f"unknown from_urdf field(s) {unknown}; the fields are {list(URDF_FIELDS)}"
        )
    f = {**URDF_FIELDS, **fields}
    doc = urdf_model.parse(path)
    by_name = {j.name: j for j in doc.joints}
    if f["joints"] is None:
        names = tuple(j.name for j in doc.joints if j.type == "revolute")
        if not names:
            raise ValueError(f"{doc.path} has no revolute joint to actuate; pass joints=")
    else:
        if isinstance(f["joints"], str):
            raise ValueError(f"joints must be a sequence of joint names, got {f['joints']!r}")
        names = tuple(f["joints"])
        if not names:
            raise ValueError("joints must name at least one joint")
        for name in names:
            joint = doc.joint(name)  # ValueError naming the joints there are
            if joint.type not in urdf_model.ROTARY:
                raise ValueError(
                    f"joint {name!r} is {joint.type}; only revolute and continuous joints can "
                    "be actuated (torque-driven)"
                )
        if len(set(names)) != len(names):
            raise ValueError(f"joints lists a joint twice: {list(names)}")
        order = [j.name for j in doc.joints if j.name in set(names)]
        if list(names) != order:
            raise ValueError(
                f"list the joints in the URDF's tree order: {order}, not {list(names)}"
            )
    n = len(names)
    joints = [by_name[name] for name in names]
    fixed = tuple(
        j.name for j in doc.joints if j.type not in ("fixed",) and j.name not in set(names)
    )

    # Limits.
    if f["torque_limit"] is None:
        missing = [j.name for j in joints if not j.effort]
        if missing:
            raise ValueError(f"joints {missing} have no <limit effort>: pass torque_limit=")
        torque = np.array([float(j.effort) for j in joints])  # type: ignore[arg-type]
    else:
        torque = _per_joint_array("torque_limit", f["torque_limit"], n, positive=True)
    if f["velocity_limit"] is None:
        missing = [j.name for j in joints if not j.velocity]
        if missing:
            raise ValueError(f"joints {missing} have no <limit velocity>: pass velocity_limit=")
        velocity = np.array([float(j.velocity) for j in joints])  # type: ignore[arg-type]
    else:
        velocity = _per_joint_array("velocity_limit", f["velocity_limit"], n, positive=True)
    urdf_limits = [
        (-math.inf, math.inf) if j.type == "continuous" else (float(j.lower), float(j.upper))  # type: ignore[arg-type]
        for j in joints
    ]
    for j, (lo, hi) in zip(joints, urdf_limits):
        if not lo < hi:
            raise ValueError(
                f"joint {j.name!r} has <limit lower={lo:g} upper={hi:g}>: no room to move"
            )
    if f["position_limits"] is None:
        limits = urdf_limits
    else:
        try:
            given = np.asarray(f["position_limits"], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"position_limits must be {n} (lower, upper) pairs, got {f['position_limits']!r}"
            ) from None
        if given.shape != (n, 2) or np.any(np.isnan(given)):
            raise ValueError(
                f"position_limits must be {n} (lower, upper) pairs, got shape {given.shape}"
            )
        limits = []
        for j, (lo, hi), (ulo, uhi) in zip(joints, given.tolist(), urdf_limits):
            if not lo < hi:
                raise ValueError(f"position_limits of {j.name!r}: lower {lo:g} >= upper {hi:g}")
            if lo < ulo or hi > uhi:
                raise ValueError(
                    f"position_limits of {j.name!r} [{lo:g}, {hi:g}] reach beyond the URDF's "
                    f"[{ulo:g}, {uhi:g}] (the engine stops the joint there)"
                )
            limits.append((lo, hi))

    # Home pose and reference.
    if f["home"] is None:
        home = []
        for lo, hi in limits:
            margin = 0.1 * (hi - lo) if math.isfinite(hi - lo) else 0.0
            home.append(min(max(0.0, lo + margin), hi - margin))
        home_arr = np.array(home)
    else:
        home_arr = _per_joint_array("home", f["home"], n)
    for j, h, (lo, hi) in zip(joints, home_arr.tolist(), limits):
        if not lo < h < hi:
            raise ValueError(
                f"home of {j.name!r} is {h:g} rad, not inside its limits [{lo:g}, {hi:g}]"
            )
    amplitude = float(f["reference_amplitude"])
    omega = float(f["reference_omega"])
    if not (math.isfinite(amplitude) and amplitude > 0.0 and math.isfinite(omega) and omega > 0.0):
        raise ValueError(
            f"reference_amplitude and reference_omega must be positive, got {amplitude!r}, "
            f"{omega!r}"
        )
    if f["reference"] is None:
        reference: Callable[[], Any] = DefaultReference(
            tuple(home_arr.tolist()), tuple(limits), tuple(velocity.tolist()), amplitude, omega
        )
    else:
        if not callable(f["reference"]):
            raise ValueError(
                f"reference must be a callable t -> (q, qd, qdd), got {f['reference']!r}"
            )
        trajectories.evaluate(f["reference"], 0.0, n)  # ValueError naming a fault
        reference = CopyOf(f["reference"])

    # Drive.
    gear = (
        np.ones(n)
        if f["gear_ratio"] is None
        else _per_joint_array("gear_ratio", f["gear_ratio"], n)
    )
    if np.any(gear == 0.0):
        raise ValueError(f"gear_ratio must be non-zero, got {gear.tolist()}")
    viscous = (
        None if f["viscous"] is None else _per_joint_array("viscous", f["viscous"], n, minimum=0.0)
    )
    armature = (
        None
        if f["armature"] is None
        else _per_joint_array("armature", f["armature"], n, minimum=0.0)
    )
    coulomb = None if f["coulomb"] is None else _coulomb_pairs(f["coulomb"], n)
    sigmoid = None
    if f["sigmoid_friction"] is not None:
        try:
            sigmoid = np.asarray(f["sigmoid_friction"], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"sigmoid_friction must be {n} (p1, p2, p3) triples, got {f['sigmoid_friction']!r}"
            ) from None
    drive = drive_model.Drive.of(
        n, viscous=viscous, coulomb=coulomb, armature=armature, sigmoid=sigmoid
    )

    control_hz = float(f["control_hz"])
    physics_hz = 10.0 * control_hz if f["physics_hz"] is None else float(f["physics_hz"])
    for key, value in (("control_hz", control_hz), ("physics_hz", physics_hz)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{key} must be a positive rate in Hz, got {value!r}")

    # Rigid body and nominal models.
    for link in doc.triangle_violations():
        if any(doc.links[link].inertia[k] for k in (1, 2, 4)):
            raise ValueError(
                f"link {link!r} has an inertia that breaks the triangle inequality and is not "
                "diagonal: PyBullet would zero it; fix the URDF"
            )
    tree = urdf_model.RigidTree.build(doc, names)
    m_home = tree.mass_matrix(home_arr)
    if np.min(np.linalg.eigvalsh(m_home)) <= 0.0:
        raise ValueError(
            f"the URDF's mass matrix at home is singular: a joint moves no mass or inertia "
            f"(diagonal {np.diag(m_home).tolist()})"
        )
    robot = str(f["name"] or doc.name or os.path.splitext(os.path.basename(doc.path))[0])
    lambda_d = control_hz / 15.0 if f["lambda_d"] is None else float(f["lambda_d"])
    if not (math.isfinite(lambda_d) and lambda_d > 0.0):
        raise ValueError(f"lambda_d must be positive, got {f['lambda_d']!r}")
    factor = float(f["robust_gain_factor"])
    if not (math.isfinite(factor) and factor > 0.0):
        raise ValueError(f"robust_gain_factor must be positive, got {f['robust_gain_factor']!r}")
    fixed_gain = (
        None
        if f["robust_gain"] is None
        else tuple(_per_joint_array("robust_gain", f["robust_gain"], n, positive=True).tolist())
    )
    candidates: list[tuple[str, Any]] = [
        ("rigid", nominal.RigidBodyInertia(tree, robot=robot)),
        ("diagonal", nominal.ConstantInertia.diagonal_of(m_home, robot=robot)),
    ]
    for key, model in dict(f["nominal_models"] or {}).items():
        if key in ("rigid", "diagonal"):
            raise ValueError(f"nominal_models may not replace {key!r}")
        if not hasattr(model, "inertia"):
            if not callable(model):
                raise ValueError(f"nominal model {key!r} must have inertia(q) or be callable")
            model = nominal.FunctionInertia(model, n, robot=robot, name=str(key))
        elif getattr(model, "n_joints", n) != n:
            raise ValueError(f"nominal model {key!r} has {model.n_joints} joints, the arm {n}")
        candidates.append((str(key), model))
    seconds = 2.0 * math.pi / omega if f["reference"] is None else 8.0
    samples = (
        None
        if fixed_gain is not None
        else reference_torques(tree, reference(), drive, bool(f["gravity"]), seconds)
    )
    models = []
    for key, model in candidates:
        if samples is not None:
            peak = peak_perturbation(model, samples)
            gain = tuple(np.maximum(factor * peak, MIN_ROBUST_GAIN).tolist())
        else:
            gain = fixed_gain
        gains = {"lambda_d": lambda_d, "robust_gain": gain}
        models.append((key, _with_gains(model, gains)))

    # The rest.
    payload = joints[-1].child if f["payload_link"] is None else str(f["payload_link"])
    if payload not in doc.links:
        raise ValueError(f"payload_link {payload!r} is not a link of {doc.path}")
    if f["camera"] is None:
        reach = sum(math.sqrt(sum(x * x for x in j.xyz)) for j in doc.joints) or 1.0
        camera = Camera(target=(0.0, 0.0, 0.4 * reach), distance=2.2 * reach, yaw=50.0, pitch=-20.0)
    elif isinstance(f["camera"], Camera):
        camera = f["camera"]
    else:
        raise ValueError(f"camera must be a Camera, got {f['camera']!r}")
    residual = (
        default_residual_scale(m_home, velocity, control_hz, torque, armature)
        if f["residual_scale"] is None
        else _per_joint_array("residual_scale", f["residual_scale"], n, positive=True)
    )
    encoder = f["encoder_counts"]
    if encoder is not None:
        encoder = float(encoder)
        if not (math.isfinite(encoder) and encoder >= 1.0):
            raise ValueError(f"encoder_counts must be >= 1 (or None), got {f['encoder_counts']!r}")
    coulomb_motor = (
        tuple((0.0, 0.0) for _ in range(n))
        if coulomb is None
        else tuple(
            (hi / abs(g), lo / abs(g)) for (hi, lo), g in zip(coulomb.tolist(), gear.tolist())
        )
    )
    return RobotSpec(
        name=robot,
        urdf=doc.path,
        joint_names=names,
        payload_link=payload,
        restore_inertia={},
        gear_ratio=tuple(gear.tolist()),
        rotor_inertia=tuple(
            (0.0,) * n
            if armature is None
            else (a / (g * g) for a, g in zip(armature.tolist(), gear.tolist()))
        ),
        viscous_motor=(0.0,) * n,
        coulomb_motor=coulomb_motor,
        torque_limit=tuple(torque.tolist()),
        velocity_limit=tuple(velocity.tolist()),
        control_hz=control_hz,
        physics_hz=physics_hz,
        encoder_counts=encoder,
        coulomb_default=coulomb is not None,
        gravity_default=bool(f["gravity"]),
        reference=reference,
        nominal_models=NominalModels(tuple(models)),
        camera=camera,
        residual_scale=tuple(residual.tolist()),
        viscous_link=(0.0,) * n if viscous is None else tuple(viscous.tolist()),
        tachometer_ripple=float(f["tachometer_ripple"]),
        tachometer_segments=int(f["tachometer_segments"]),
        position_limits=tuple(limits),
        fixed_joints=fixed,
        massless_links=doc.massless_links,
        restore_inertia_links=dict(doc.triangle_violations()),
        home=tuple(home_arr.tolist()),
        sigmoid_friction=(
            None if drive.sigmoid is None else tuple(tuple(r) for r in drive.sigmoid.tolist())
        ),
    )


def _with_gains(model: Any, gains: dict[str, Any]) -> Any:
    """``model`` with ``default_gains`` set, if it is one of our dataclasses (else unchanged)."""
    if dataclasses.is_dataclass(model) and "default_gains" in {
        x.name for x in dataclasses.fields(model)
    }:
        return dataclasses.replace(model, default_gains=gains)  # type: ignore[type-var]
    return model


# -------------------------------------------------------------------------- the Franka Emika Panda
#: Gaz et al. 2019's joint friction parameters of the Panda, ``(p1 [N*m], p2 [s/rad],
#: p3 [rad/s])`` per joint: supplementary material Table I of C. Gaz, M. Cognetti, A. Oliva,
#: P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the Franka Emika Panda Robot With
#: Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019
#: (repository marcocognetti/FrankaEmikaPandaDynModel, GPL-3.0; the published values are used,
#: none of its code).
PANDA_FRICTION: tuple[tuple[float, float, float], ...] = (
    (0.54615, 5.1181, 0.039533),
    (0.87224, 9.0657, 0.025882),
    (0.64068, 10.136, -0.04607),
    (1.2794, 5.5903, 0.036194),
    (0.83904, 8.3469, 0.026226),
    (0.30301, 17.133, -0.021047),
    (0.56489, 10.336, 0.0035526),
)

#: Franka's "ready" pose, the Panda's home pose and the start of its default reference, rad.
PANDA_HOME: tuple[float, ...] = (
    0.0,
    -math.pi / 4,
    0.0,
    -3 * math.pi / 4,
    0.0,
    math.pi / 2,
    math.pi / 4,
)

#: The Panda's default controller gains, by the paper's own procedure (as for the SCARA): the
#: pole ``lambda_d`` by eq. (47) with the 1 ms control period as the dominant delay
#: (``1 / (15 * 1 ms) = 66.7`` rad/s), and robust gains of three times the peak ``|Psi|`` of
#: eq. (2) for the ``"rigid"`` nominal model along the default reference tracked exactly
#: (:func:`peak_perturbation`: gravity, Coriolis terms and Gaz et al.'s friction through
#: ``M^-1``): peaks 5.66, 14.8, 6.99, 46.9, 132, 89.2, 412 rad/s^2 on joints 1-7, gains 17, 45,
#: 21, 141, 396, 268, 1236 rad/s^2. The closed loop's measured peak ``|Psi|`` on Panda-v0 stays
#: below these (``tests/env/test_panda.py``). The ``"diagonal"`` model's peaks (1.39, 8.54,
#: 5.25, 24.5, 76.0, 82.5, 183 rad/s^2) are below a third of them too.
PANDA_GAINS: dict[str, Any] = {
    "lambda_d": 1000.0 / 15.0,
    "robust_gain": (17.0, 45.0, 21.0, 141.0, 396.0, 268.0, 1236.0),
}


def _panda() -> RobotSpec:
    """The Panda's spec: ``assets/panda.urdf`` and the data of :data:`PANDA_FRICTION` & co."""
    from smcspo_gym.sim.simulator import asset_path

    return urdf_spec(
        asset_path("panda.urdf"),
        name="Panda",
        joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
        sigmoid_friction=PANDA_FRICTION,
        control_hz=1000.0,
        physics_hz=4000.0,
        encoder_counts=None,
        gravity=True,
        home=PANDA_HOME,
        payload_link="panda_link8",
        camera=Camera(target=(0.0, 0.0, 0.5), distance=2.0, yaw=50.0, pitch=-20.0),
        lambda_d=PANDA_GAINS["lambda_d"],
        robust_gain=PANDA_GAINS["robust_gain"],
    )


#: The Franka Emika Panda (``Panda-v0``): ``assets/panda.urdf`` (``scripts/generate_panda_urdf.py``,
#: Gaz et al. 2019's identified dynamics), the datasheet's limits (torque 87, 87, 87, 87, 12, 12,
#: 12 N*m; positions; speeds 2.175 rad/s on joints 1-4 and 2.61 on 5-7), Gaz et al.'s friction,
#: control at 1 kHz (Franka's torque interface), physics at 4 kHz, gravity on. Sensing: ideal
#: positions (Franka publishes no encoder resolution), no gear ratios (Franka publishes none:
#: 1, so the tachometer ripple has ``tachometer_segments`` periods per joint revolution).
PANDA = _panda()

ROBOTS[PANDA.name] = PANDA
