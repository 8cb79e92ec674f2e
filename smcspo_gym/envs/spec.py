"""The spec of one arm: :class:`RobotSpec`, everything about it that is not rigid-body data.

The rigid-body data of each plant lives in its URDF. What a spec holds is all that differs per
arm and is not rigid-body data: the drive data (gear ratio G, rotor inertia Jm, viscous B and
Coulomb Tc friction), the torque limits of the action space, the sensing and timing defaults,
the default reference, the controllers' nominal models, the camera and the residual-RL
defaults. No module branches on a robot's name: a new arm is a new :class:`RobotSpec`, and
:meth:`RobotSpec.from_urdf` builds one from any URDF (:mod:`smcspo_gym.envs.urdf_arm`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from smcspo_gym.envs import trajectories, urdf_arm
from smcspo_gym.envs.spec_factories import Camera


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
        :func:`~smcspo_gym.envs.urdf_arm.spec_fields` (and ``docs/arms.md``).
        """
        return cls(**urdf_arm.spec_fields(path, **fields))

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


def urdf_spec(path: str | os.PathLike[str], **fields: Any) -> RobotSpec:
    """A :class:`RobotSpec` from a URDF and the fields a URDF cannot hold: ``from_urdf``."""
    return RobotSpec.from_urdf(path, **fields)
