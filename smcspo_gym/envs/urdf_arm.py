"""An arm from any URDF: the fields of its :class:`~smcspo_gym.envs.spec.RobotSpec`.

:func:`spec_fields` (what ``RobotSpec.from_urdf`` calls) reads the URDF with the standard
library, runs the stages of :mod:`smcspo_gym.envs.urdf_stages` on it and the fields given, and
designs the default gains (:mod:`smcspo_gym.envs.gain_design`). :data:`URDF_FIELDS` holds the
fields and their defaults, once (``docs/arms.md``).

The fields:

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
  :func:`~smcspo_gym.envs.spec_factories.default_reference` with
  ``reference_amplitude`` (0.25 rad) and ``reference_omega`` (pi/2 rad/s)).
- ``camera``: a :class:`~smcspo_gym.envs.spec_factories.Camera` (default: framed
  on the arm's reach).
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
  tracked exactly (:func:`~smcspo_gym.envs.gain_design.peak_perturbation`, over one
  period of the default reference, or the first 8 s of one given), at least
  :data:`~smcspo_gym.envs.gain_design.MIN_ROBUST_GAIN`).
- ``residual_scale``: residual-RL torque per unit action (default: what the joints
  take, :func:`~smcspo_gym.envs.residual_scale.default_residual_scale`).
- ``tachometer_ripple`` (0.05), ``tachometer_segments`` (7).
- ``repair_inertia``: replace every link inertia that breaks the triangle
  inequality by the nearest consistent one, with a warning (default False: a
  diagonal one is restored as it is, any other refused; see
  :func:`~smcspo_gym.envs.urdf_stages.consistent_inertias`).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from agents.validation import per_joint
from smcspo_gym.envs import gain_design
from smcspo_gym.envs import urdf_stages as stages
from smcspo_gym.envs.residual_scale import default_residual_scale
from smcspo_gym.envs.spec_factories import NominalModels
from smcspo_gym.sim import urdf as urdf_model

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
    "repair_inertia": False,
}


def spec_fields(path: str | os.PathLike[str], **fields: Any) -> dict[str, Any]:
    """The fields of a :class:`~smcspo_gym.envs.spec.RobotSpec` from a URDF (``from_urdf``).

    Args:
        path: The URDF file. Mesh files are found as PyBullet finds them
            (:func:`~smcspo_gym.sim.urdf.resolve_mesh`).
        **fields: Each optional, as listed in this module's docstring (defaults in
            :data:`URDF_FIELDS`).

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
    names, joints, fixed = stages.select_joints(doc, f["joints"])
    n = len(names)
    torque = stages.urdf_limit(joints, "effort", "torque_limit", f["torque_limit"])
    velocity = stages.urdf_limit(joints, "velocity", "velocity_limit", f["velocity_limit"])
    limits = stages.position_limits(joints, f["position_limits"])
    home = stages.home_pose(joints, limits, f["home"])
    reference, seconds = stages.reference_factory(
        f["reference"], home, limits, velocity, f["reference_amplitude"], f["reference_omega"]
    )
    terms = stages.drive_terms(f, names)
    control_hz, physics_hz = stages.rates(f["control_hz"], f["physics_hz"])
    encoder, ripple, segments = stages.sensors(f)
    doc, urdf_file, restore = stages.consistent_inertias(doc, f["repair_inertia"])
    tree = urdf_model.RigidTree.build(doc, names)
    m_home = tree.mass_matrix(home)
    stages.mass_matrix_check(m_home, joints)
    stages.explicit_step_check(terms["viscous"], m_home, terms["armature"], physics_hz, names)
    robot = stages.robot_name(doc, f["name"])
    candidates = stages.derived_models(tree, m_home, terms["armature"], robot)
    candidates += stages.custom_models(f["nominal_models"], n, robot, home)
    models = gain_design.design_gains(
        candidates,
        lambda_d=gain_design.default_lambda(control_hz, f["lambda_d"]),
        robust_gain=None
        if f["robust_gain"] is None
        else tuple(per_joint("robust_gain", f["robust_gain"], n, "positive", joints=names)),
        factor=positive("robust_gain_factor", f["robust_gain_factor"]),
        samples=lambda: gain_design.reference_torques(
            tree, reference(), terms["drive"], bool(f["gravity"]), seconds
        ),
    )
    return {
        "name": robot,
        "urdf": urdf_file,
        "joint_names": names,
        "payload_link": stages.payload_of(doc, joints, f["payload_link"]),
        "restore_inertia": {},
        **drive_fields(terms, n),
        "torque_limit": tuple(torque.tolist()),
        "velocity_limit": tuple(velocity.tolist()),
        "control_hz": control_hz,
        "physics_hz": physics_hz,
        "encoder_counts": encoder,
        "gravity_default": bool(f["gravity"]),
        "reference": reference,
        "nominal_models": NominalModels(tuple(models)),
        "camera": stages.camera_of(doc, f["camera"]),
        "residual_scale": residual_scale(
            f["residual_scale"], names, m_home, velocity, control_hz, torque, terms["armature"]
        ),
        "tachometer_ripple": ripple,
        "tachometer_segments": segments,
        "position_limits": tuple(limits),
        "fixed_joints": fixed,
        "massless_links": doc.massless_links,
        "restore_inertia_links": restore,
        "home": tuple(home.tolist()),
    }


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float, or a ``ValueError`` naming ``name``."""
    x = float(value)
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return x


def residual_scale(
    given: Any,
    names: tuple[str, ...],
    m_home: np.ndarray,
    velocity: np.ndarray,
    control_hz: float,
    torque: np.ndarray,
    armature: Any,
) -> tuple[float, ...]:
    """The residual-RL torque per unit action: ``given``, else what the joints take.

    The default is :func:`~smcspo_gym.envs.residual_scale.default_residual_scale` at the home
    pose (armature included), at most a tenth of the torque limits.
    """
    if given is None:
        return tuple(
            default_residual_scale(m_home, velocity, control_hz, torque, armature).tolist()
        )
    return per_joint("residual_scale", given, len(names), "positive", joints=names)


def drive_fields(terms: dict[str, Any], n: int) -> dict[str, Any]:
    """The spec's drive fields (motor side where the spec keeps them so) from the link side."""
    gear, armature, coulomb = terms["gear"], terms["armature"], terms["coulomb"]
    viscous, drive = terms["viscous"], terms["drive"]
    return {
        "gear_ratio": tuple(gear.tolist()),
        "rotor_inertia": tuple(
            (0.0,) * n
            if armature is None
            else (a / (g * g) for a, g in zip(armature.tolist(), gear.tolist()))
        ),
        "viscous_motor": (0.0,) * n,
        "coulomb_motor": (
            tuple((0.0, 0.0) for _ in range(n))
            if coulomb is None
            else tuple(
                (hi / abs(g), lo / abs(g)) for (hi, lo), g in zip(coulomb.tolist(), gear.tolist())
            )
        ),
        "coulomb_default": coulomb is not None,
        "viscous_link": (0.0,) * n if viscous is None else tuple(viscous.tolist()),
        "sigmoid_friction": (
            None if drive.sigmoid is None else tuple(tuple(r) for r in drive.sigmoid.tolist())
        ),
    }
