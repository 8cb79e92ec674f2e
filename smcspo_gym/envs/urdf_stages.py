"""The stages of ``RobotSpec.from_urdf``, in the order it runs them, each a check of its own.

Select the joints; their limits; the home pose; the reference; the drive and the rates; the
rigid-body checks (inertias, the mass matrix, the explicit friction step); the nominal models;
the camera, the payload and the sensors. Each raises a ``ValueError`` that names the field, the
joint or the link at fault. None calls PyBullet. :func:`~smcspo_gym.envs.urdf_arm.spec_fields`
puts them together.
"""

from __future__ import annotations

import math
import numbers
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from agents.validation import per_joint_array
from smcspo_gym.envs import nominal, trajectories
from smcspo_gym.envs.spec_factories import Camera, CopyOf, DefaultReference
from smcspo_gym.sim import drive as drive_model
from smcspo_gym.sim import urdf as urdf_model

Limits = list[tuple[float, float]]


# ------------------------------------------------------------------------------- the joints
def select_joints(
    doc: urdf_model.Urdf, given: Any
) -> tuple[tuple[str, ...], list[urdf_model.Joint], tuple[str, ...]]:
    """``(names, joints, fixed)``: the actuated joints and the movable ones fixed at zero.

    ``given`` ``None`` actuates every revolute joint; otherwise its names, each rotary, once
    and in the URDF's tree order.
    """
    if given is None:
        names = tuple(j.name for j in doc.joints if j.type == "revolute")
        if not names:
            raise ValueError(f"{doc.path} has no revolute joint to actuate; pass joints=")
    else:
        if isinstance(given, str):
            raise ValueError(f"joints must be a sequence of joint names, got {given!r}")
        names = tuple(given)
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
    by_name = {j.name: j for j in doc.joints}
    fixed = tuple(j.name for j in doc.joints if j.type != "fixed" and j.name not in set(names))
    return names, [by_name[name] for name in names], fixed


# ------------------------------------------------------------------------------- the limits
def urdf_limit(joints: Sequence[urdf_model.Joint], key: str, field: str, given: Any) -> np.ndarray:
    """The torque (``key="effort"``) or speed (``"velocity"``) limits: ``given``, else the URDF's.

    A ``<limit>`` without the attribute is "missing"; one of 0 is "zero": either is refused
    (naming the joints) unless ``field`` gives the limits.
    """
    names = [j.name for j in joints]
    if given is not None:
        return per_joint_array(field, given, len(joints), "positive", joints=names)
    values = [getattr(j, key) for j in joints]
    missing = [j.name for j, v in zip(joints, values) if v is None]
    if missing:
        raise ValueError(f"joints {missing} have no <limit {key}>: pass {field}=")
    zero = [j.name for j, v in zip(joints, values) if v <= 0.0]
    if zero:
        raise ValueError(
            f'joints {zero} have <limit {key}="0"> (zero, or below): a limit of zero leaves no '
            f"room; pass {field}="
        )
    return np.array([float(v) for v in values])


def position_limits(joints: Sequence[urdf_model.Joint], given: Any) -> Limits:
    """``(lower, upper)`` per joint, rad: ``given`` (within the URDF's), else the URDF's."""
    n = len(joints)
    urdf_limits = [
        (-math.inf, math.inf) if j.type == "continuous" else (float(j.lower), float(j.upper))  # type: ignore[arg-type]
        for j in joints
    ]
    for j, (lo, hi) in zip(joints, urdf_limits):
        if not lo < hi:
            raise ValueError(
                f"joint {j.name!r} has <limit lower={lo:g} upper={hi:g}>: no room to move"
            )
    if given is None:
        return urdf_limits
    try:
        array = np.asarray(given, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"position_limits must be {n} (lower, upper) pairs, got {given!r}"
        ) from None
    if array.shape != (n, 2) or np.any(np.isnan(array)):
        raise ValueError(
            f"position_limits must be {n} (lower, upper) pairs, got shape {array.shape}"
        )
    limits = []
    for j, (lo, hi), (ulo, uhi) in zip(joints, array.tolist(), urdf_limits):
        if not lo < hi:
            raise ValueError(f"position_limits of {j.name!r}: lower {lo:g} >= upper {hi:g}")
        if lo < ulo or hi > uhi:
            raise ValueError(
                f"position_limits of {j.name!r} [{lo:g}, {hi:g}] reach beyond the URDF's "
                f"[{ulo:g}, {uhi:g}] (the engine stops the joint there)"
            )
        limits.append((lo, hi))
    return limits


# -------------------------------------------------------------------- home pose, reference
def home_pose(joints: Sequence[urdf_model.Joint], limits: Limits, given: Any) -> np.ndarray:
    """The home pose, rad: ``given``, else 0 moved a tenth of the range inside the limits."""
    if given is None:
        home = []
        for lo, hi in limits:
            margin = 0.1 * (hi - lo) if math.isfinite(hi - lo) else 0.0
            home.append(min(max(0.0, lo + margin), hi - margin))
        out = np.array(home)
    else:
        out = per_joint_array("home", given, len(joints), joints=[j.name for j in joints])
    for j, h, (lo, hi) in zip(joints, out.tolist(), limits):
        if not lo < h < hi:
            raise ValueError(
                f"home of {j.name!r} is {h:g} rad, not inside its limits [{lo:g}, {hi:g}]"
            )
    return out


def reference_factory(
    given: Any,
    home: np.ndarray,
    limits: Limits,
    velocity: np.ndarray,
    amplitude: Any,
    omega: Any,
) -> tuple[Callable[[], Any], float]:
    """``(factory, seconds)``: the reference's picklable factory and the span the gains see.

    The default reference (:class:`DefaultReference`) is seen over one period; a given one
    (checked at ``t = 0``, copied per env by :class:`CopyOf`) over its first 8 s.
    """
    a, w = float(amplitude), float(omega)
    if not (math.isfinite(a) and a > 0.0 and math.isfinite(w) and w > 0.0):
        raise ValueError(
            f"reference_amplitude and reference_omega must be positive, got {a!r}, {w!r}"
        )
    if given is None:
        factory = DefaultReference(
            tuple(home.tolist()), tuple(limits), tuple(velocity.tolist()), a, w
        )
        return factory, 2.0 * math.pi / w
    if not callable(given):
        raise ValueError(f"reference must be a callable t -> (q, qd, qdd), got {given!r}")
    trajectories.evaluate(given, 0.0, len(home))  # ValueError naming a fault
    return CopyOf(given), 8.0


# ------------------------------------------------------------------------ drive and rates
def coulomb_pairs(value: Any, n: int) -> np.ndarray:
    """Coulomb levels as (n, 2) ``(Tc+ >= 0, Tc- <= 0)``: from one level, n levels or n pairs."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"coulomb must be numbers, got {value!r}") from None
    if array.ndim <= 1:
        levels = per_joint_array("coulomb", value, n, "non-negative")
        return np.stack([levels, -levels], axis=1)
    if array.shape != (n, 2) or not np.all(np.isfinite(array)):
        raise ValueError(
            f"coulomb must be a level, {n} levels or {n} (Tc+, Tc-) pairs, got shape {array.shape}"
        )
    if np.any(array[:, 0] < 0.0) or np.any(array[:, 1] > 0.0):
        raise ValueError(f"coulomb pairs must be (Tc+ >= 0, Tc- <= 0), got {array.tolist()}")
    return array


def drive_terms(f: Mapping[str, Any], names: Sequence[str]) -> dict[str, Any]:
    """The link-side drive: ``gear``, ``viscous``, ``armature``, ``coulomb`` and ``drive``.

    ``viscous``, ``armature`` and ``coulomb`` are ``None`` when not given; ``drive`` is the
    checked :class:`~smcspo_gym.sim.drive.Drive` of them and ``sigmoid_friction``.
    """
    n = len(names)

    def given(key: str, constraint: str) -> np.ndarray | None:
        value = f[key]
        return None if value is None else per_joint_array(key, value, n, constraint, joints=names)

    gear = given("gear_ratio", "non-zero")
    viscous = given("viscous", "non-negative")
    armature = given("armature", "non-negative")
    coulomb = None if f["coulomb"] is None else coulomb_pairs(f["coulomb"], n)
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
    return {
        "gear": np.ones(n) if gear is None else gear,
        "viscous": viscous,
        "armature": armature,
        "coulomb": coulomb,
        "drive": drive,
    }


def rates(control: Any, physics: Any) -> tuple[float, float]:
    """``(control_hz, physics_hz)``: positive, the physics rate a whole multiple of the control's.

    ``physics`` ``None`` is ten times the control rate.
    """
    control_hz = float(control)
    physics_hz = 10.0 * control_hz if physics is None else float(physics)
    for key, value in (("control_hz", control_hz), ("physics_hz", physics_hz)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{key} must be a positive rate in Hz, got {value!r}")
    ratio = physics_hz / control_hz
    substeps = round(ratio)
    if substeps < 1 or abs(ratio - substeps) > 1e-9 * ratio:
        raise ValueError(
            f"physics_hz ({physics_hz:g}) must be a whole multiple of control_hz "
            f"({control_hz:g}): one control step is a whole number of physics steps; their "
            f"ratio is {ratio:g}"
        )
    return control_hz, physics_hz


# ---------------------------------------------------------------------- rigid-body checks
def consistent_inertias(
    doc: urdf_model.Urdf, repair: Any
) -> tuple[urdf_model.Urdf, str, dict[str, tuple[float, float, float]]]:
    """The links' inertias against the triangle inequality: ``(urdf, file for PyBullet, restore)``.

    A link whose inertia breaks the triangle inequality is zeroed by PyBullet on load. Without
    ``repair``, a diagonal one is restored by the simulator (``restore``) and any other is
    refused; with it, every such tensor is replaced by the nearest consistent one
    (:func:`~smcspo_gym.sim.urdf.consistent_inertia`), in the returned :class:`Urdf` (so the
    ``"rigid"`` model uses it) and in a copy of the file that PyBullet loads, with a warning
    naming each link and the relative change.
    """
    if not isinstance(repair, (bool, np.bool_)):
        raise ValueError(f"repair_inertia must be True or False, got {repair!r}")
    violations = doc.triangle_violations()
    if not repair:
        for link in violations:
            if any(doc.links[link].inertia[k] for k in (1, 2, 4)):
                raise ValueError(
                    f"link {link!r} has an inertia that breaks the triangle inequality "
                    f"(principal moments {principal_moments(doc.links[link])}) and is not "
                    "diagonal: PyBullet would zero it; pass repair_inertia=True for the "
                    "nearest consistent tensor, or fix the URDF"
                )
        return doc, doc.path, dict(violations)
    if not violations:
        return doc, doc.path, {}
    repaired = {}
    for link in violations:
        repaired[link], change = urdf_model.consistent_inertia(doc.links[link].inertia)
        warnings.warn(
            f"repair_inertia: link {link!r}'s inertia broke the triangle inequality "
            f"(principal moments {principal_moments(doc.links[link])}); its two smaller "
            f"moments were raised to the nearest consistent tensor, axes kept: a relative "
            f"change of {change:.3g}",
            UserWarning,
            stacklevel=4,
        )
    return doc.with_inertias(repaired), urdf_model.pybullet_copy(doc.path, inertias=repaired), {}


def principal_moments(link: urdf_model.Link) -> list[float]:
    """The link's principal moments of inertia, kg*m^2, to 6 digits, smallest first."""
    return [float(f"{x:.6g}") for x in np.linalg.eigvalsh(link.inertia_matrix())]


def mass_matrix_check(m_home: np.ndarray, joints: Sequence[urdf_model.Joint]) -> None:
    """Refuse a singular mass matrix at home, naming the joint and the link that move no mass."""
    moments, vectors = np.linalg.eigh(m_home)
    if moments[0] > 0.0:
        return
    j = int(np.argmax(np.abs(vectors[:, 0])))
    raise ValueError(
        f"the URDF's mass matrix at home is singular: joint {joints[j].name!r} moves no mass or "
        f"inertia: link {joints[j].child!r} and what it carries have none about the joint's "
        f"axis (M[{j}, {j}] = {m_home[j, j]:g} kg*m^2); give it an <inertial>, or leave the "
        "joint out of joints= (it is then fixed)"
    )


def explicit_step_check(
    viscous: np.ndarray | None,
    m_home: np.ndarray,
    armature: np.ndarray | None,
    physics_hz: float,
    names: Sequence[str],
) -> None:
    """Refuse viscous friction that the explicit physics step cannot take.

    The drive applies ``-B qd`` explicitly at each physics step ``dt``
    (:mod:`smcspo_gym.sim.drive`), so a joint alone follows ``qd+ = (1 - B dt / I) qd``,
    with ``I = 1 / [(M + A)^-1]_jj`` the inertia the joint sees at the home pose (the others
    free): the step is stable only for ``B dt / I < 2``, that is ``B < 2 I / dt``. Measured on
    pybullet_data's iiwa (joint 7, 10 kHz): 0.9 times that bound tracks, 1.1 times leaves the
    velocity limit within 5 control steps.

    Raises:
        ValueError: Naming the joint, its ``viscous``, ``viscous * dt / inertia`` and the bound.
    """
    if viscous is None:
        return
    total = m_home + (0.0 if armature is None else np.diag(armature))
    seen = 1.0 / np.diag(np.linalg.inv(total))
    dt = 1.0 / physics_hz
    for name, b, inertia in zip(names, viscous.tolist(), seen.tolist()):
        if b * dt / inertia >= 2.0:
            raise ValueError(
                f"viscous of {name!r} is {b:g} N*m*s/rad: the explicit friction step is unstable "
                f"at physics_hz={physics_hz:g} (viscous * dt_physics / inertia = {b:g} * "
                f"{dt:g} / {inertia:.4g} = {b * dt / inertia:.3g}, must be < 2); the stable "
                f"bound is viscous < 2 * inertia / dt_physics = {2.0 * inertia / dt:.4g} "
                "N*m*s/rad: lower viscous, or raise physics_hz"
            )


# ------------------------------------------------------------------------- nominal models
def derived_models(
    tree: urdf_model.RigidTree, m_home: np.ndarray, armature: np.ndarray | None, robot: str
) -> list[tuple[str, Any]]:
    """The nominal models a spec derives from its URDF: ``"rigid"`` and ``"diagonal"``.

    Both include the drive inertia the spec declares (``armature``, ``Jm G^2``), as the PUMA's
    ``"paper+motor"`` does: ``M(q) + A`` and the diagonal of ``M(home) + A``.
    """
    rigid: Any = nominal.RigidBodyInertia(tree, robot=robot)
    if armature is None or not np.any(armature):
        return [
            ("rigid", rigid),
            ("diagonal", nominal.ConstantInertia.diagonal_of(m_home, robot=robot)),
        ]
    added = tuple(armature.tolist())
    return [
        ("rigid", nominal.AddedInertia(rigid, added, name="rigid")),
        ("diagonal", nominal.ConstantInertia.diagonal_of(m_home + np.diag(added), robot=robot)),
    ]


def check_nominal_model(name: str, model: Any, home: np.ndarray) -> None:
    """Refuse a nominal model whose inertia at ``home`` is not symmetric positive definite.

    The controllers command ``u = I(q) v`` and their observers solve with ``I(q)``: an inertia
    that is singular, indefinite or asymmetric is no inertia.
    """
    n = len(home)
    m = np.asarray(model.inertia(np.array(home, dtype=float)), dtype=float)
    if m.shape != (n, n) or not np.all(np.isfinite(m)):
        raise ValueError(
            f"nominal model {name!r} must give a finite ({n}, {n}) inertia at the home pose, "
            f"got {m.tolist() if m.size < 100 else m.shape}"
        )
    scale = float(np.max(np.abs(m))) or 1.0
    asymmetry = float(np.max(np.abs(m - m.T)))
    if asymmetry > 1e-9 * scale:
        raise ValueError(
            f"nominal model {name!r} is not symmetric at the home pose: max |I - I^T| = "
            f"{asymmetry:.3g} kg*m^2 (an inertia matrix is symmetric)"
        )
    least = float(np.linalg.eigvalsh(m)[0])
    if abs(least) <= 1e-12 * scale:
        raise ValueError(
            f"nominal model {name!r} is singular at the home pose (least eigenvalue "
            f"{least:.3g} kg*m^2): a joint without inertia cannot be commanded"
        )
    if least < 0.0:
        raise ValueError(
            f"nominal model {name!r} is not positive definite at the home pose (least "
            f"eigenvalue {least:.3g} kg*m^2): the controllers' u = I(q) v would push the "
            "wrong way"
        )


def check_user_models(models: Mapping[str, Any], home: Sequence[float]) -> None:
    """:func:`check_nominal_model` on each of ``models`` that the package did not build.

    ``ArmTrackingEnv`` calls this on its spec's models, so that a model on a hand-built
    :class:`~smcspo_gym.envs.spec.RobotSpec` is checked as ``from_urdf``'s ``nominal_models``
    are. The package's own models (the classes of :mod:`smcspo_gym.envs.nominal`, but a user's
    function in :class:`~smcspo_gym.envs.nominal.FunctionInertia`) are not: the built-in arms'
    are SPD by construction, and their envs compute nothing more.
    """
    at = np.array(home, dtype=float)
    for name, model in models.items():
        own = type(model).__module__ == nominal.__name__
        if not own or isinstance(model, nominal.FunctionInertia):
            check_nominal_model(str(name), model, at)


def custom_models(given: Any, n: int, robot: str, home: np.ndarray) -> list[tuple[str, Any]]:
    """The user's extra nominal models by name, each checked at ``home``."""
    out: list[tuple[str, Any]] = []
    for key, model in dict(given or {}).items():
        if key in ("rigid", "diagonal"):
            raise ValueError(f"nominal_models may not replace {key!r}")
        if not hasattr(model, "inertia"):
            if not callable(model):
                raise ValueError(f"nominal model {key!r} must have inertia(q) or be callable")
            model = nominal.FunctionInertia(model, n, robot=robot, name=str(key))
        elif getattr(model, "n_joints", n) != n:
            raise ValueError(f"nominal model {key!r} has {model.n_joints} joints, the arm {n}")
        check_nominal_model(str(key), model, home)
        out.append((str(key), model))
    return out


# -------------------------------------------------------------- camera, payload, sensors
def camera_of(doc: urdf_model.Urdf, given: Any) -> Camera:
    """``given`` (a :class:`Camera`), else one framed on the arm's reach."""
    if given is None:
        reach = sum(math.sqrt(sum(x * x for x in j.xyz)) for j in doc.joints) or 1.0
        return Camera(target=(0.0, 0.0, 0.4 * reach), distance=2.2 * reach, yaw=50.0, pitch=-20.0)
    if isinstance(given, Camera):
        return given
    raise ValueError(f"camera must be a Camera, got {given!r}")


def payload_of(doc: urdf_model.Urdf, joints: Sequence[urdf_model.Joint], given: Any) -> str:
    """The link that carries ``payload_kg``: ``given``, else the last actuated joint's child."""
    payload = joints[-1].child if given is None else str(given)
    if payload not in doc.links:
        raise ValueError(f"payload_link {payload!r} is not a link of {doc.path}")
    return payload


def sensors(f: Mapping[str, Any]) -> tuple[float | None, float, int]:
    """``(encoder_counts, tachometer_ripple, tachometer_segments)``, checked."""
    encoder = f["encoder_counts"]
    if encoder is not None:
        encoder = float(encoder)
        if not (math.isfinite(encoder) and encoder >= 1.0):
            raise ValueError(f"encoder_counts must be >= 1 (or None), got {f['encoder_counts']!r}")
    ripple = f["tachometer_ripple"]
    if (
        isinstance(ripple, bool)
        or not isinstance(ripple, numbers.Real)
        or not (math.isfinite(ripple) and ripple >= 0.0)
    ):
        raise ValueError(f"tachometer_ripple must be a finite number >= 0, got {ripple!r}")
    segments = f["tachometer_segments"]
    if isinstance(segments, bool) or not isinstance(segments, numbers.Integral) or segments < 1:
        raise ValueError(
            "tachometer_segments must be a whole number >= 1 (ripple periods per motor "
            f"revolution), got {segments!r}"
        )
    return encoder, float(ripple), int(segments)


def robot_name(doc: urdf_model.Urdf, given: Any) -> str:
    """``given``, else the URDF's ``<robot name>``, else its file name."""
    return str(given or doc.name or os.path.splitext(os.path.basename(doc.path))[0])
