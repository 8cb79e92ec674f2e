"""A URDF read with the standard library: its links and joints, checked, and copies for PyBullet.

Nothing here calls PyBullet: :func:`parse` reads the file with :mod:`xml.etree.ElementTree` and
checks it, so that a bad file is refused with a ``ValueError`` naming the fault before any
engine is started. :func:`resolve_mesh` finds a mesh as PyBullet does; :func:`pybullet_copy`
(and :func:`fixed_copy`) write the copy PyBullet loads, with joints fixed, meshes by absolute
path and inertias repaired (:func:`consistent_inertia`). The rigid-body model of the actuated
chain, :class:`RigidTree` (re-exported here), is :mod:`smcspo_gym.sim.rigid_tree`:

- :meth:`RigidTree.mass_matrix`: ``M(q)`` by the composite-rigid-body algorithm (Walker and Orin
  1982; Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 6), in the compiled extension
  ``smcspo_gym.sim._rigid`` when it is built, else in numpy (:meth:`RigidTree.mass_matrix_numpy`,
  the reference implementation; ``tests/sim/test_urdf.py`` checks that both agree and that
  they equal PyBullet's ``calculateMassMatrix``);
- :meth:`RigidTree.inverse_dynamics`: ``M(q) qdd + C(q, qd) qd + g(q)`` by the recursive
  Newton-Euler algorithm (Luh, Walker and Paul 1980), in numpy.

The URDF conventions followed (ROS ``urdf`` specification): a joint's frame is its child link's
frame, placed by ``<origin xyz rpy>`` (fixed axes roll-pitch-yaw, ``R = Rz(y) Ry(p) Rx(r)``) in the
parent link's frame; a link's ``<inertial>`` gives its mass, its centre of mass and the inertia
tensor about it in the ``<inertial><origin>`` frame. A link without ``<inertial>`` is massless, as
the specification says (PyBullet would give it 1 kg: :class:`~smcspo_gym.sim.simulator.Simulator`
sets such links to zero mass, see :attr:`Urdf.massless_links`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smcspo_gym.sim.rigid_tree import RigidTree, axis_rotation, rpy_matrix

#: Joint types of the URDF specification.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: Joint types that can be actuated here (torque-driven rotations).
ROTARY = ("revolute", "continuous")


@dataclass(frozen=True)
class Joint:
    """One ``<joint>`` of a URDF.

    Attributes:
        name: The joint's name.
        type: One of :data:`JOINT_TYPES`.
        parent: Parent link name.
        child: Child link name.
        xyz: ``<origin xyz>``, m.
        rpy: ``<origin rpy>``, rad.
        axis: Unit ``<axis xyz>`` in the joint frame (default ``(1, 0, 0)``).
        lower: ``<limit lower>``, rad, or ``None``.
        upper: ``<limit upper>``, rad, or ``None``.
        effort: ``<limit effort>``, N*m, or ``None``.
        velocity: ``<limit velocity>``, rad/s, or ``None``.
        damping: ``<dynamics damping>``, N*m*s/rad (0 if absent; not used by the plant).
        friction: ``<dynamics friction>``, N*m (0 if absent; not used by the plant).
    """

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float = 0.0
    friction: float = 0.0


@dataclass(frozen=True)
class Link:
    """One ``<link>``'s inertial data (all zero for a link without ``<inertial>``).

    Attributes:
        name: The link's name.
        mass: kg.
        com: Centre of mass in the link frame, m.
        com_rpy: Orientation of the inertia frame in the link frame, rad.
        inertia: ``(ixx, ixy, ixz, iyy, iyz, izz)`` about the centre of mass, kg*m^2.
        has_inertial: Whether the URDF gives an ``<inertial>``.
    """

    name: str
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float, float, float, float] = (0.0,) * 6
    has_inertial: bool = False

    def inertia_matrix(self) -> np.ndarray:
        """The inertia tensor about the centre of mass in the link frame, kg*m^2, (3, 3)."""
        ixx, ixy, ixz, iyy, iyz, izz = self.inertia
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        r = rpy_matrix(self.com_rpy)
        return r @ tensor @ r.T


@dataclass(frozen=True)
class Urdf:
    """A parsed, checked URDF: its links and joints, and the tree they form.

    Attributes:
        path: Absolute path of the file.
        name: ``<robot name>``.
        links: Link name -> :class:`Link`.
        joints: The joints, in depth-first tree order from the root (children in file order).
        root: The root link's name.
    """

    path: str
    name: str
    links: dict[str, Link]
    joints: tuple[Joint, ...]
    root: str

    def joint(self, name: str) -> Joint:
        """The joint called ``name``, or a ``ValueError`` listing the joints there are."""
        for j in self.joints:
            if j.name == name:
                return j
        raise ValueError(
            f"joint {name!r} is not in {self.path}; its joints are {[j.name for j in self.joints]}"
        )

    @property
    def joint_names(self) -> tuple[str, ...]:
        """All joint names, in tree order."""
        return tuple(j.name for j in self.joints)

    @property
    def massless_links(self) -> tuple[str, ...]:
        """Links without ``<inertial>`` below the root (massless; PyBullet would give them 1 kg)."""
        return tuple(
            name for name, link in self.links.items() if not link.has_inertial and name != self.root
        )

    def with_inertias(
        self, inertias: Mapping[str, tuple[float, float, float, float, float, float]]
    ) -> Urdf:
        """This URDF with the ``<inertia>`` values of some links replaced (link name -> six)."""
        links = dict(self.links)
        for name, values in inertias.items():
            links[name] = dataclasses.replace(links[name], inertia=tuple(values))
        return dataclasses.replace(self, links=links)

    def triangle_violations(self) -> dict[str, tuple[float, float, float]]:
        """Links whose principal inertias break the triangle inequality, and those inertias.

        PyBullet zeroes such an inertia on load ("Bad inertia tensor"); the simulator restores
        a diagonal one with ``changeDynamics``. ``RobotSpec.from_urdf`` refuses the others, or
        with ``repair_inertia=True`` replaces every one by :func:`consistent_inertia`.
        """
        out = {}
        for name, link in self.links.items():
            ixx, ixy, ixz, iyy, iyz, izz = link.inertia
            if not link.has_inertial or not any(link.inertia):
                continue
            eig = np.linalg.eigvalsh(link.inertia_matrix())
            tol = 1e-12 * max(1e-300, float(np.max(np.abs(eig))))
            if eig[0] + eig[1] < eig[2] - tol:
                out[name] = (ixx, iyy, izz)
        return out


def _floats(
    text: str | None, count: int, what: str, default: tuple[float, ...]
) -> tuple[float, ...]:
    if text is None:
        return default
    parts = text.split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise ValueError(f"{what} must be {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be {count} finite numbers, got {text!r}")
    return values


def _number(element: ET.Element | None, key: str, what: str) -> float | None:
    if element is None or element.get(key) is None:
        return None
    text = element.get(key)
    try:
        value = float(text)  # type: ignore[arg-type]
    except ValueError:
        raise ValueError(f"{what} {key}={text!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{what} {key}={text!r} is not finite")
    return value


def _origin(element: ET.Element, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    origin = element.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    xyz = _floats(origin.get("xyz"), 3, f"{what} <origin xyz>", (0.0, 0.0, 0.0))
    rpy = _floats(origin.get("rpy"), 3, f"{what} <origin rpy>", (0.0, 0.0, 0.0))
    return xyz, rpy


def _parse_link(element: ET.Element) -> Link:
    name = element.get("name")
    if not name:
        raise ValueError("a <link> has no name")
    inertial = element.find("inertial")
    if inertial is None:
        return Link(name=name)
    what = f"link {name!r}"
    mass = _number(inertial.find("mass"), "value", f"{what} <mass>") or 0.0
    if mass < 0.0:
        raise ValueError(f"{what} has a negative mass {mass}")
    com, com_rpy = _origin(inertial, f"{what} <inertial>")
    tensor = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    values = tuple(_number(tensor, k, f"{what} <inertia>") or 0.0 for k in keys)
    link = Link(name, mass, com, com_rpy, values, True)  # type: ignore[arg-type]
    eig = np.linalg.eigvalsh(link.inertia_matrix())
    if eig[0] < -1e-12 * max(1.0, float(np.max(np.abs(eig)))):
        raise ValueError(
            f"{what} has an inertia tensor that is not positive semi-definite: {values}"
        )
    return link


def _parse_joint(element: ET.Element) -> Joint:
    name = element.get("name")
    if not name:
        raise ValueError("a <joint> has no name")
    what = f"joint {name!r}"
    kind = element.get("type")
    if kind not in JOINT_TYPES:
        raise ValueError(f"{what} has type {kind!r}; URDF joint types are {list(JOINT_TYPES)}")
    parent, child = element.find("parent"), element.find("child")
    if parent is None or not parent.get("link") or child is None or not child.get("link"):
        raise ValueError(f"{what} needs <parent link=...> and <child link=...>")
    xyz, rpy = _origin(element, what)
    axis = _floats(
        None if element.find("axis") is None else element.find("axis").get("xyz"),  # type: ignore[union-attr]
        3,
        f"{what} <axis xyz>",
        (1.0, 0.0, 0.0),
    )
    norm = math.sqrt(sum(a * a for a in axis))
    if kind in ROTARY + ("prismatic",) and norm == 0.0:
        raise ValueError(f"{what} has a zero <axis>")
    if norm:
        axis = tuple(a / norm for a in axis)
    limit = element.find("limit")
    lower = _number(limit, "lower", f"{what} <limit>")
    upper = _number(limit, "upper", f"{what} <limit>")
    effort = _number(limit, "effort", f"{what} <limit>")
    velocity = _number(limit, "velocity", f"{what} <limit>")
    if kind == "revolute":
        if limit is None:
            raise ValueError(f"{what} is revolute but has no <limit> (the URDF needs one)")
        lower = 0.0 if lower is None else lower
        upper = 0.0 if upper is None else upper
    if lower is not None and upper is not None and kind != "continuous" and lower > upper:
        raise ValueError(f"{what} has <limit lower={lower}> above upper={upper}")
    dynamics = element.find("dynamics")
    damping = _number(dynamics, "damping", f"{what} <dynamics>") or 0.0
    friction = _number(dynamics, "friction", f"{what} <dynamics>") or 0.0
    return Joint(
        name=name,
        type=kind,
        parent=parent.get("link"),  # type: ignore[arg-type]
        child=child.get("link"),  # type: ignore[arg-type]
        xyz=xyz,  # type: ignore[arg-type]
        rpy=rpy,  # type: ignore[arg-type]
        axis=axis,  # type: ignore[arg-type]
        lower=lower,
        upper=upper,
        effort=effort,
        velocity=velocity,
        damping=damping,
        friction=friction,
    )


def parse(path: str | os.PathLike[str]) -> Urdf:
    """Read and check a URDF file.

    Raises:
        ValueError: If the file does not exist or does not parse, or is not a tree of links
            and joints with valid numbers, naming the fault.
    """
    file = Path(path).expanduser()
    if not file.is_file():
        raise ValueError(f"URDF file {str(path)!r} does not exist")
    try:
        root = ET.parse(file).getroot()
    except ET.ParseError as err:
        raise ValueError(f"URDF file {str(path)!r} does not parse as XML: {err}") from None
    if root.tag != "robot":
        raise ValueError(f"URDF file {str(path)!r} has <{root.tag}> at its root, not <robot>")
    links: dict[str, Link] = {}
    for element in root.findall("link"):
        link = _parse_link(element)
        if link.name in links:
            raise ValueError(f"URDF file {str(path)!r} has two links called {link.name!r}")
        links[link.name] = link
    if not links:
        raise ValueError(f"URDF file {str(path)!r} has no <link>")
    joints: list[Joint] = []
    seen: set[str] = set()
    parent_of: dict[str, str] = {}
    for element in root.findall("joint"):
        joint = _parse_joint(element)
        if joint.name in seen:
            raise ValueError(f"URDF file {str(path)!r} has two joints called {joint.name!r}")
        seen.add(joint.name)
        for end in (joint.parent, joint.child):
            if end not in links:
                raise ValueError(f"joint {joint.name!r} names the link {end!r}, which is not there")
        if joint.child in parent_of:
            raise ValueError(f"link {joint.child!r} is the child of two joints: not a tree")
        parent_of[joint.child] = joint.name
        joints.append(joint)
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        raise ValueError(f"URDF file {str(path)!r} must have one root link, has {roots}")
    children: dict[str, list[Joint]] = {}
    for joint in joints:
        children.setdefault(joint.parent, []).append(joint)
    ordered: list[Joint] = []

    def visit(link: str) -> None:
        for joint in children.get(link, []):
            ordered.append(joint)
            visit(joint.child)

    visit(roots[0])
    if len(ordered) != len(joints):
        raise ValueError(f"URDF file {str(path)!r} has joints in a loop: not a tree")
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and resolve_mesh(file, name) is None:
            raise ValueError(
                f"URDF file {str(path)!r} names the mesh {name!r}, which is not there: looked "
                f"for {_mesh_name(name)!r} in the URDF's folder and its parents, as PyBullet "
                "does (PyBullet would refuse to load it)"
            )
    return Urdf(
        path=str(file.resolve()),
        name=root.get("name", ""),
        links=links,
        joints=tuple(ordered),
        root=roots[0],
    )


#: The prefixes PyBullet drops from a mesh name before it looks for the file.
MESH_PREFIXES = ("package://", "model://", "file://")


def _mesh_name(filename: str) -> str:
    """``filename`` without the prefix PyBullet drops (``package://``, ``model://``)."""
    for prefix in MESH_PREFIXES:
        if filename.startswith(prefix):
            return filename[len(prefix) :]
    return filename


def resolve_mesh(
    urdf_path: str | os.PathLike[str],
    filename: str,
    search_paths: Sequence[str | os.PathLike[str]] = (),
) -> str | None:
    """The absolute path of the mesh ``filename`` named in the URDF at ``urdf_path``, or None.

    As PyBullet's URDF importer finds it (bullet3 ``UrdfFindMeshFile``): a ``package://`` or
    ``model://`` prefix is dropped, and the rest is looked for in the URDF's folder, then in each
    of its parents up to the root, then in each of ``search_paths`` (PyBullet's
    ``setAdditionalSearchPath``). PyBullet also tries the working directory and two of its
    parents; those are left out here, so that the answer does not depend on where the program
    runs.
    """
    name = _mesh_name(filename)
    if os.path.isabs(name):
        return str(Path(name)) if os.path.isfile(name) else None
    folder = Path(os.path.abspath(urdf_path)).parent
    for base in (folder, *folder.parents, *(Path(p) for p in search_paths)):
        candidate = base / name
        if candidate.is_file():
            return str(Path(os.path.abspath(candidate)))
    return None


#: Relative margin by which a repaired inertia clears the triangle inequality
#: (:func:`consistent_inertia`): far above the rounding of the written tensor and of PyBullet's
#: own diagonalisation, far below any physical meaning.
TRIANGLE_MARGIN = 1e-9


def consistent_inertia(
    inertia: Sequence[float],
) -> tuple[tuple[float, float, float, float, float, float], float]:
    """The nearest physically consistent tensor to ``inertia``, and the relative change.

    ``inertia`` is ``(ixx, ixy, ixz, iyy, iyz, izz)`` as a URDF's ``<inertia>`` gives it. Its
    principal moments ``e0 <= e1 <= e2`` must satisfy the triangle inequality
    ``e0 + e1 >= e2`` (a rigid body's do); where they break it by ``d``, ``e0`` and ``e1`` are
    raised by ``d / 2`` each (the least change of the moments, in the 2-norm, that restores it,
    with :data:`TRIANGLE_MARGIN`), the principal axes and ``e2`` kept. The change is the
    Frobenius norm of the difference over that of the tensor (0 for a consistent tensor, which
    is returned as it is).
    """
    ixx, ixy, ixz, iyy, iyz, izz = (float(x) for x in inertia)
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    moments, axes = np.linalg.eigh(tensor)
    deficit = moments[2] * (1.0 + TRIANGLE_MARGIN) - moments[0] - moments[1]
    if deficit <= 0.0:
        return (ixx, ixy, ixz, iyy, iyz, izz), 0.0
    raised = moments + np.array([0.5 * deficit, 0.5 * deficit, 0.0])
    out = axes @ np.diag(raised) @ axes.T
    out = 0.5 * (out + out.T)
    change = float(np.linalg.norm(out - tensor) / np.linalg.norm(tensor))
    values = (out[0, 0], out[0, 1], out[0, 2], out[1, 1], out[1, 2], out[2, 2])
    return tuple(float(x) for x in values), change  # type: ignore[return-value]


def fixed_copy(path: str, joints: tuple[str, ...]) -> str:
    """A copy of the URDF at ``path`` with ``joints`` made ``fixed`` (at their zero), for PyBullet.

    Every mesh file name (relative, or ``package://``) is written as the absolute path that
    :func:`resolve_mesh` finds, so that the copy, in another folder, finds them too. The
    copy is written once per content into a folder of the temporary directory (atomically, so
    that vector-env workers may race) and its path returned.
    """
    return pybullet_copy(path, joints=joints)


def pybullet_copy(
    path: str,
    joints: Sequence[str] = (),
    inertias: Mapping[str, Sequence[float]] | None = None,
) -> str:
    """A copy of the URDF at ``path`` for PyBullet: ``joints`` fixed, ``inertias`` replaced.

    As :func:`fixed_copy`, and each link of ``inertias`` (link name -> ``(ixx, ixy, ixz, iyy,
    iyz, izz)``, in its ``<inertial>`` frame) gets those values in its ``<inertia>`` (written
    as ``repr`` of the floats: read back, they are the same floats).
    """
    from smcspo_gym import io  # the one atomic writer

    tree = ET.parse(path)
    names = set(joints)
    for element in tree.getroot().iter("joint"):
        if element.get("name") in names:
            element.set("type", "fixed")
    for element in tree.getroot().iter("link"):
        values = (inertias or {}).get(element.get("name", ""))
        tensor = None if values is None else element.find("inertial/inertia")
        if tensor is not None:
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            for key, value in zip(keys, values):  # type: ignore[arg-type]
                tensor.set(key, repr(float(value)))
    for mesh in tree.getroot().iter("mesh"):
        filename = mesh.get("filename", "")
        found = resolve_mesh(path, filename) if filename else None
        if found is not None:
            mesh.set("filename", found)
    text = ET.tostring(tree.getroot(), encoding="unicode")
    digest = hashlib.sha256((os.path.abspath(path) + "\n" + text).encode()).hexdigest()[:16]
    folder = (
        Path(tempfile.gettempdir())
        / f"smcspo-gym-urdf-{os.getuid() if hasattr(os, 'getuid') else 0}"
    )
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / f"{Path(path).stem}-{digest}.urdf"
    if not target.is_file():
        io.write_text(target, '<?xml version="1.0"?>\n' + text)
    return str(target)


__all__ = [
    "JOINT_TYPES",
    "MESH_PREFIXES",
    "ROTARY",
    "TRIANGLE_MARGIN",
    "Joint",
    "Link",
    "RigidTree",
    "Urdf",
    "axis_rotation",
    "consistent_inertia",
    "fixed_copy",
    "parse",
    "pybullet_copy",
    "resolve_mesh",
    "rpy_matrix",
]
