"""Per-arm data that a URDF cannot hold: drive parameters, sensor defaults and limits.

The rigid-body data of each plant lives in its URDF under ``assets/``. What lives here is the
drive data (gear ratio G, rotor inertia Jm, viscous B and Coulomb Tc friction), the torque limits
of the action space, and the paper's sensing and timing defaults.

PUMA 560 drive data are the Corke & Armstrong-Helouvry values as catalogued on the motor side by
roboticstoolbox-python (``Puma560.py``); ``tests/test_puma_model.py`` checks them against the
toolbox. They are converted to the link side here, once:

- reflected rotor inertia ``Jm * G**2``;
- viscous friction ``B * G**2``;
- Coulomb friction ``|G| * Tc``, ordered ``(for qd > 0, for qd < 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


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
    viscous_link: tuple[float, ...] | None = None
    tachometer_ripple: float = 0.05
    tachometer_segments: int = field(default=7)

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
)

ROBOTS: dict[str, RobotSpec] = {spec.name: spec for spec in (PUMA560, SCARA)}
