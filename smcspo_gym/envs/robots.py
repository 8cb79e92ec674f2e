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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smcspo_gym.envs import nominal, trajectories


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
        velocity_limit: Joint speed beyond which the physics is declared unstable, rad/s.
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
    velocity_limit: float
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
    mass_scale_range: tuple[float, float] = (0.1, 10.0)

    @property
    def n_joints(self) -> int:
        """Number of actuated joints."""
        return len(self.joint_names)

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
