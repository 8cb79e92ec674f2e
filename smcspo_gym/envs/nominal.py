"""The nominal models: the inertia matrix that the paper's controllers are allowed to know.

A nominal model is anything with ``n_joints`` and ``inertia(q) -> (n, n) array`` (the
``agents`` package relies on nothing else). It is the ``I(theta)`` of eqs. (11)-(13), (52)-(54):
the controllers command ``u = I(q) @ acceleration``; everything the model leaves out (friction,
gravity, Coriolis terms, the true mass distribution) is perturbation, eq. (2).

- :class:`ScaraInertia` is eq. (51) exactly (Section 8 gives the controllers the true inertia).
- :class:`PumaSlenderRod` is the model printed after eq. (52): three slender rods with their
  centres of mass at their mid points. The scan garbles several of its terms; the terms are
  re-derived here from the same geometry (see the class docstring).
- :class:`AddedInertia` adds a constant diagonal, e.g. the catalogued reflected rotor inertia
  ``Jm G^2`` that the paper's PUMA model leaves out.

For an arm built from any URDF (:meth:`~smcspo_gym.envs.robots.RobotSpec.from_urdf`):

- :class:`RigidBodyInertia` (``"rigid"``): the URDF's rigid-body mass matrix ``M(q)``, no drive
  terms, computed by :class:`~smcspo_gym.sim.urdf.RigidTree` (compiled composite-rigid-body
  algorithm; no PyBullet);
- :class:`ConstantInertia` (``"diagonal"``): a constant matrix, e.g. the diagonal of ``M`` at
  the home pose, the crude decoupled model in the spirit of the paper's;
- :class:`FunctionInertia`: a user's own ``q -> I(q)`` callable.

Every model here has ``solve(q, b) = I(q)^-1 b`` and ``solver()``, its
:class:`~agents.inertia.InertiaSolver`: ``I(q)`` and its Cholesky factor computed once per ``q``
and shared by the env (``info["perturbation"]``), the laws and the observers.

Each of these may carry ``default_gains`` (``{"lambda_d": ..., "robust_gain": ...}``), the
controllers' defaults designed for it (see ``RobotSpec.from_urdf``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.inertia import InertiaSolver
from smcspo_gym.sim.urdf import RigidTree


class _Solving:
    """``solve(q, b)`` and ``solver()`` through one :class:`~agents.inertia.InertiaSolver`.

    The solver (a cache) is not part of the model's value: it is left out of pickles and
    copies, and a copy builds its own.
    """

    def solver(self) -> InertiaSolver:
        """This model's :class:`~agents.inertia.InertiaSolver` (made on first use)."""
        solver = self.__dict__.get("_solver")
        if solver is None:
            solver = InertiaSolver(self)
            object.__setattr__(self, "_solver", solver)
        return solver

    def solve(self, q: Sequence[float] | np.ndarray, b: Sequence[float]) -> list[float]:
        """``I(q)^-1 b`` as plain floats, by the cached Cholesky factor of ``I(q)``.

        Raises:
            ValueError: If ``I(q)`` is not symmetric positive definite, naming the model.
        """
        return self.solver().solve(q, b)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_solver", None)
        return state


@dataclass(frozen=True)
class ScaraInertia(_Solving):
    """Inertia matrix of the two-link SCARA arm, eq. (51) with the errata's reading.

    ``I11 = I1 + I2 + m1 lg1^2 + m2 (l1^2 + lg2^2 + 2 l1 lg2 cos q2)``,
    ``I12 = I21 = I2 + m2 lg2^2 + m2 l1 lg2 cos q2``, ``I22 = I2 + m2 lg2^2``, with
    ``Ii = mi li^2 / 12`` (slender rods).
    """

    l1: float = 0.3
    l2: float = 0.3
    lg1: float = 0.15
    lg2: float = 0.15
    m1: float = 5.0
    m2: float = 5.0
    robot: str = "SCARA"
    name: str = "paper"
    n_joints: int = field(default=2, init=False)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix at joint angles ``q`` (rad), kg*m^2, shape (2, 2)."""
        return np.array(self.inertia_rows(q))

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats (the env's per-step hot path)."""
        i1 = self.m1 * self.l1**2 / 12.0
        i2 = self.m2 * self.l2**2 / 12.0
        c2 = math.cos(float(q[1]))
        i22 = i2 + self.m2 * self.lg2**2
        i12 = i22 + self.m2 * self.l1 * self.lg2 * c2
        i11 = (
            i1
            + i2
            + self.m1 * self.lg1**2
            + self.m2 * (self.l1**2 + self.lg2**2 + 2.0 * self.l1 * self.lg2 * c2)
        )
        return [[i11, i12], [i12, i22]]


@dataclass(frozen=True)
class PumaSlenderRod(_Solving):
    """The paper's simplified PUMA 560 inertia model, Section 9 after eq. (52).

    Three slender rods with mass ``mi``, length ``li``, centre of mass at ``li/2``; the arm plane
    (links 2 and 3) is offset by ``ld`` from the joint-1 axis. ``Ix`` is a rod's moment of inertia
    about its own axis, ``Iy`` and ``Iz`` about its perpendiculars (``z`` parallel to joints 2
    and 3); the paper takes all three as ``m l^2 / 12``. In the paper's angles ``theta``
    (``theta2`` from the horizontal, ``theta3`` relative to link 2, both zero when the arm is
    stretched out), with ``c2 = cos theta2``, ``c23 = cos(theta2 + theta3)`` and
    ``r3 = l2 c2 + l3 c23 / 2``:

    - ``I11 = Iz1 + m2 (ld^2 + l2^2 c2^2 / 4) + Ix2 s2^2 + Iy2 c2^2 + m3 (ld^2 + r3^2)
      + Ix3 s23^2 + Iy3 c23^2``
    - ``I22 = m2 l2^2 / 4 + Iz2 + m3 (l2^2 + l2 l3 c3 + l3^2 / 4) + Iz3``
    - ``I33 = Iz3 + m3 l3^2 / 4``
    - ``I12 = -ld [m2 l2 s2 / 2 + m3 (l2 s2 + l3 s23 / 2)]``
    - ``I13 = -ld m3 l3 s23 / 2``
    - ``I23 = m3 (l3^2 / 4 + l2 l3 c3 / 2) + Iz3``

    These are what the kinetic energy of that geometry gives. The scan prints ``I22``'s ``m3``
    term halved, drops ``m3 ld^2`` from ``I11`` and gives the two ``ld`` terms of ``I12`` opposite
    signs; each of those is inconsistent with the other printed terms, so the derivation is
    followed (where a term cannot be read, the slender-rod model of the same geometry: the
    reading of ``docs/paper.md``, "Reading the paper's equations"). The sign of the ``ld``
    terms is set by which side of the joint-1 axis the arm plane lies; it is chosen to match the
    toolbox's PUMA. ``tests/env/test_nominal.py`` checks that sign against the toolbox, and the
    whole matrix against these formulas written out anew and against the mass matrix of the
    rods' geometry summed from their Jacobians.

    The paper's angles relate to the toolbox's ``q`` by ``theta = q - q_zero`` with
    ``q_zero = (0, 0, -pi/2)``: the toolbox's ``q3 = -pi/2`` is the stretched-out arm.
    """

    m: tuple[float, float, float] = (12.95, 22.36, 5.0)
    lengths: tuple[float, float, float] = (0.673, 0.432, 0.434)
    ld: float = 0.08
    q_zero: tuple[float, float, float] = (0.0, 0.0, -math.pi / 2)
    rod_inertia: tuple[tuple[float, float, float], ...] | None = None
    robot: str = "PUMA560"
    name: str = "paper"
    n_joints: int = field(default=3, init=False)

    def __post_init__(self) -> None:
        # Cache the per-call constants (the controllers evaluate I(q) at every step).
        object.__setattr__(self, "_rods", self.link_inertias())
        object.__setattr__(self, "_constants", self._factors())

    def _factors(self) -> tuple[float, ...]:
        """The q-independent factors of :meth:`inertia_rows`.

        Each is computed left to right, as the written-out expression would compute it.
        """
        _, m2, m3 = self.m
        _, l2, l3 = self.lengths
        ld = self.ld
        (_, _, iz1), (ix2, iy2, iz2), (ix3, iy3, iz3) = self._rods
        return (
            self.q_zero[1],
            self.q_zero[2],
            m2,
            m3,
            l2,
            ld,
            iz1,
            ix2,
            iy2,
            ix3,
            iy3,
            iz3,
            ld * ld,
            0.25 * l2 * l2,
            0.5 * l3,
            0.25 * m2 * l2 * l2 + iz2,
            l2 * l2,
            l2 * l3,
            0.25 * l3 * l3,
            iz3 + 0.25 * m3 * l3 * l3,
            -ld,
            0.5 * m2 * l2,
            -0.5 * ld * m3 * l3,
            0.5 * l2 * l3,
        )

    def link_inertias(self) -> tuple[tuple[float, float, float], ...]:
        """(Ix, Iy, Iz) of each rod about its centre of mass, kg*m^2 (paper: all m l^2 / 12)."""
        if self.rod_inertia is not None:
            return self.rod_inertia
        return tuple((mi * li**2 / 12.0,) * 3 for mi, li in zip(self.m, self.lengths))

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix at toolbox joint angles ``q`` (rad), kg*m^2, shape (3, 3)."""
        return np.array(self.inertia_rows(q))

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats (the per-step hot path).

        The matrix of the class docstring. The factors that do not depend on ``q`` come from
        :meth:`_constants`, computed in the same order as written out there, so the result is
        the same float for float.
        """
        (
            q2_zero,
            q3_zero,
            m2,
            m3,
            l2,
            ld,
            iz1,
            ix2,
            iy2,
            ix3,
            iy3,
            iz3,
            ld2,
            quarter_l2_sq,
            half_l3,
            i22_head,
            l2_sq,
            l2_l3,
            quarter_l3_sq,
            i33,
            neg_ld,
            half_m2_l2,
            i13_factor,
            half_l2_l3,
        ) = self._constants
        t2 = float(q[1]) - q2_zero
        t3 = float(q[2]) - q3_zero
        s2, c2 = math.sin(t2), math.cos(t2)
        s23, c23 = math.sin(t2 + t3), math.cos(t2 + t3)
        c3 = math.cos(t3)
        r3 = l2 * c2 + half_l3 * c23
        i11 = (
            iz1
            + m2 * (ld2 + quarter_l2_sq * c2 * c2)
            + ix2 * s2 * s2
            + iy2 * c2 * c2
            + m3 * (ld2 + r3 * r3)
            + ix3 * s23 * s23
            + iy3 * c23 * c23
        )
        i22 = i22_head + m3 * (l2_sq + l2_l3 * c3 + quarter_l3_sq) + iz3
        i12 = neg_ld * (half_m2_l2 * s2 + m3 * (l2 * s2 + half_l3 * s23))
        i13 = i13_factor * s23
        i23 = m3 * (quarter_l3_sq + half_l2_l3 * c3) + iz3
        return [[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]]


@dataclass(frozen=True)
class AddedInertia(_Solving):
    """A nominal model plus a constant diagonal inertia, e.g. reflected rotor inertia ``Jm G^2``.

    Args:
        base: The model to extend.
        diagonal: Added inertia per joint, kg*m^2.
        name: Label used in reports.
    """

    base: ScaraInertia | PumaSlenderRod | RigidBodyInertia
    diagonal: tuple[float, ...]
    name: str = "paper+motor"

    @property
    def default_gains(self) -> Mapping[str, Any] | None:
        """The base model's ``default_gains`` (``None`` if it has none)."""
        return getattr(self.base, "default_gains", None)

    @property
    def n_joints(self) -> int:
        """Number of joints of the base model."""
        return self.base.n_joints

    @property
    def robot(self) -> str:
        """Robot name of the base model."""
        return self.base.robot

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Base inertia at ``q`` plus the diagonal, kg*m^2."""
        return np.array(self.inertia_rows(q))

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats."""
        diagonal = self.diagonal
        return [
            [x + (diagonal[i] if i == j else 0.0) for j, x in enumerate(row)]
            for i, row in enumerate(self.base.inertia_rows(q))
        ]


@dataclass(frozen=True)
class RigidBodyInertia(_Solving):
    """The rigid-body mass matrix ``M(q)`` of a URDF's actuated chain, no drive terms.

    What a user with a CAD model has: the links' masses and inertias, no rotor inertia, no
    friction. It is exactly the mass matrix PyBullet computes for the same URDF at
    ``mass_scale = 1`` without payload (``tests/sim/test_urdf.py``).

    Attributes:
        tree: The arm's :class:`~smcspo_gym.sim.urdf.RigidTree`.
        robot: Robot name, for reports.
        name: Label used in reports (``"rigid"``).
        default_gains: The controllers' defaults for this model, or ``None``.
    """

    tree: RigidTree
    robot: str = "urdf"
    name: str = "rigid"
    default_gains: Mapping[str, Any] | None = None

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.tree.n

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` at joint angles ``q`` (rad), kg*m^2, shape (n, n)."""
        return self.tree.mass_matrix(q)

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats."""
        return self.tree.mass_matrix_rows(q)


@dataclass(frozen=True)
class ConstantInertia(_Solving):
    """A constant inertia matrix, e.g. the diagonal of ``M`` at the home pose (``"diagonal"``).

    Attributes:
        matrix: The matrix, rows of plain floats, kg*m^2.
        robot: Robot name, for reports.
        name: Label used in reports.
        default_gains: The controllers' defaults for this model, or ``None``.
    """

    matrix: tuple[tuple[float, ...], ...]
    robot: str = "urdf"
    name: str = "diagonal"
    default_gains: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "_array", np.array(self.matrix, dtype=float))

    @classmethod
    def diagonal_of(cls, matrix: np.ndarray, **kwargs: Any) -> ConstantInertia:
        """The diagonal of ``matrix`` as a constant diagonal model."""
        m = np.diag(np.diag(np.asarray(matrix, dtype=float)))
        return cls(tuple(tuple(row) for row in m.tolist()), **kwargs)

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return len(self.matrix)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """The matrix (a copy), whatever ``q``, kg*m^2."""
        return self._array.copy()

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats."""
        return [list(row) for row in self.matrix]


@dataclass(frozen=True)
class FunctionInertia(_Solving):
    """A user's own nominal model: any callable ``q -> I(q)``.

    The callable gets ``q`` as a float array of shape (n,) and returns an (n, n) array-like; a
    result of another shape, or a non-finite one, raises ``ValueError``. For use in a vector
    env's workers it must pickle (a module-level function, not a lambda).

    Attributes:
        function: ``q -> I(q)``, kg*m^2.
        n_joints: Number of joints.
        robot: Robot name, for reports.
        name: Label used in reports.
        default_gains: The controllers' defaults for this model, or ``None``.
    """

    function: Callable[[np.ndarray], Any]
    n_joints: int
    robot: str = "urdf"
    name: str = "custom"
    default_gains: Mapping[str, Any] | None = None

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """``function(q)`` as a checked float array, kg*m^2, shape (n, n)."""
        n = self.n_joints
        m = np.asarray(self.function(np.asarray(q, dtype=float)), dtype=float)
        if m.shape != (n, n) or not np.all(np.isfinite(m)):
            raise ValueError(
                f"nominal model {self.name!r} must return a finite ({n}, {n}) inertia matrix, "
                f"got {m.tolist() if m.size < 100 else m.shape}"
            )
        return m

    def inertia_rows(self, q: Sequence[float]) -> list[list[float]]:
        """:meth:`inertia` as nested lists of plain floats."""
        return self.inertia(np.asarray(q, dtype=float)).tolist()
