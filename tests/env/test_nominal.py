"""The nominal models the controllers know: pinned against references written out here.

- ``PumaSlenderRod`` (Section 9, after eq. (52)) against two references of its own: the
  slender-rod formulas of Section 9 written out term by term from the paper, with the errata's
  reading (docs/paper.md: where the scan garbles a term, the slender-rod model of the same
  geometry),
  and, independently of any formula, the mass matrix of the geometry itself, summed from the
  rods' Jacobians, ``M = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i diag(Ix, Iy, Iz) R_i^T Jw_i``.
  The sign of its ``ld`` terms, which the paper cannot fix (it is the side of the joint-1 axis
  the arm lies on), is checked against the toolbox's PUMA 560.
- ``ScaraInertia`` against eq. (51) (``scara_eq51`` in conftest.py) and ``AddedInertia``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from smcspo_gym.envs.nominal import AddedInertia, PumaSlenderRod, ScaraInertia

#: Section 9's numbers, kg and m; every rod's moment of inertia is m l^2 / 12 about each axis.
M1, M2, M3 = 12.95, 22.36, 5.0
L1, L2, L3 = 0.673, 0.432, 0.434
LD = 0.08
#: Toolbox joint angles q at which the models are compared (the paper's theta = q - q_zero,
#: q_zero = (0, 0, -pi/2): the toolbox's q3 = -pi/2 is the stretched-out arm).
POSES = [
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.3, -1.2),
    (0.5, -0.4, -2.0),
    (-1.0, 0.8, -0.6),
    (2.0, -0.7, -1.9),
    (0.3, 1.4, 0.4),
]


def _theta(q: tuple[float, float, float]) -> tuple[float, float, float]:
    return q[0], q[1], q[2] + math.pi / 2


def section9_formulas(q: tuple[float, float, float]) -> np.ndarray:
    """Section 9's I(theta), written out term by term with docs/paper.md's reading.

    Iz1 + m2 (ld^2 + l2^2 c2^2 / 4) + Ix2 s2^2 + Iy2 c2^2 + m3 (ld^2 + r3^2) + Ix3 s23^2
    + Iy3 c23^2 with r3 = l2 c2 + l3 c23 / 2; I22 = m2 l2^2 / 4 + Iz2 + m3 (l2^2 + l2 l3 c3
    + l3^2 / 4) + Iz3; I33 = Iz3 + m3 l3^2 / 4; I12 = -ld [m2 l2 s2 / 2 + m3 (l2 s2 + l3 s23 / 2)];
    I13 = -ld m3 l3 s23 / 2; I23 = m3 (l3^2 / 4 + l2 l3 c3 / 2) + Iz3.
    """
    _, t2, t3 = _theta(q)
    i1, i2, i3 = M1 * L1**2 / 12, M2 * L2**2 / 12, M3 * L3**2 / 12
    s2, c2 = math.sin(t2), math.cos(t2)
    s23, c23 = math.sin(t2 + t3), math.cos(t2 + t3)
    c3 = math.cos(t3)
    r3 = L2 * c2 + L3 * c23 / 2
    i11 = (
        i1
        + M2 * (LD**2 + 0.25 * L2**2 * c2**2)
        + i2 * s2**2
        + i2 * c2**2
        + M3 * (LD**2 + r3**2)
        + i3 * s23**2
        + i3 * c23**2
    )
    i22 = M2 * L2**2 / 4 + i2 + M3 * (L2**2 + L2 * L3 * c3 + L3**2 / 4) + i3
    i33 = i3 + M3 * L3**2 / 4
    i12 = -LD * (M2 * L2 * s2 / 2 + M3 * (L2 * s2 + L3 * s23 / 2))
    i13 = -LD * M3 * L3 * s23 / 2
    i23 = M3 * (L3**2 / 4 + L2 * L3 * c3 / 2) + i3
    return np.array([[i11, i12, i13], [i12, i22, i23], [i13, i23, i33]])


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def slender_rod_geometry(q: tuple[float, float, float], side: float = -1.0) -> np.ndarray:
    """The mass matrix of Fig. 9's geometry, from the rods' Jacobians (no formula of the paper).

    Joint 1 turns about the vertical z0 through the origin; link 1 is a rod on that axis (only
    its Iz counts). Joints 2 and 3 are horizontal, along ``-y1`` (so a positive theta2 raises
    the arm), and the arm plane lies at ``side * ld`` along ``y1`` from the joint-1 axis. Links
    2 and 3 are rods of length l2, l3 with their centres of mass at their mid points; each rod's
    own axes are x (along it), z (parallel to joints 2 and 3) and y = z cross x.
    """
    t1, t2, t3 = _theta(q)
    r1 = _rz(t1)
    z0 = np.array([0.0, 0.0, 1.0])
    axis = r1 @ np.array([0.0, -1.0, 0.0])  # joints 2 and 3
    x2 = r1 @ np.array([math.cos(t2), 0.0, math.sin(t2)])
    x3 = r1 @ np.array([math.cos(t2 + t3), 0.0, math.sin(t2 + t3)])
    o2 = r1 @ np.array([0.0, side * LD, 0.5])  # the shoulder height (0.5) changes nothing
    o3 = o2 + L2 * x2
    p2, p3 = o2 + L2 / 2 * x2, o3 + L3 / 2 * x3

    def rod(x: np.ndarray, mass: float, length: float) -> np.ndarray:
        frame = np.column_stack([x, np.cross(axis, x), axis])
        return frame @ np.diag([mass * length**2 / 12] * 3) @ frame.T

    zero = np.zeros(3)
    jv2 = np.column_stack([np.cross(z0, p2), np.cross(axis, p2 - o2), zero])
    jv3 = np.column_stack([np.cross(z0, p3), np.cross(axis, p3 - o2), np.cross(axis, p3 - o3)])
    jw1 = np.column_stack([z0, zero, zero])
    jw2 = np.column_stack([z0, axis, zero])
    jw3 = np.column_stack([z0, axis, axis])
    link1 = np.diag([M1 * L1**2 / 12] * 3)  # about its centre; only the z0 row is used
    return (
        jw1.T @ link1 @ jw1
        + M2 * jv2.T @ jv2
        + jw2.T @ rod(x2, M2, L2) @ jw2
        + M3 * jv3.T @ jv3
        + jw3.T @ rod(x3, M3, L3) @ jw3
    )


@pytest.mark.parametrize("q", POSES)
def test_puma_slender_rod_is_the_section9_formulas(q: tuple[float, float, float]) -> None:
    model = PumaSlenderRod()
    np.testing.assert_allclose(model.inertia(np.array(q)), section9_formulas(q), rtol=1e-13)
    assert model.inertia_rows(q) == model.inertia(np.array(q)).tolist()


@pytest.mark.parametrize("q", POSES)
def test_puma_slender_rod_is_the_mass_matrix_of_its_geometry(q: tuple[float, float, float]) -> None:
    reference = slender_rod_geometry(q)
    np.testing.assert_allclose(PumaSlenderRod().inertia(np.array(q)), reference, rtol=1e-12)
    # the two written-out references agree with each other too
    np.testing.assert_allclose(section9_formulas(q), reference, rtol=1e-12)


def test_the_geometry_reference_tells_the_side_of_the_arm_plane() -> None:
    """The other side gives the opposite ld terms: the reference can see that sign."""
    q = POSES[1]
    near, far = slender_rod_geometry(q, -1.0), slender_rod_geometry(q, +1.0)
    assert near[0, 1] == pytest.approx(-far[0, 1]) and abs(near[0, 1]) > 0.1
    assert near[0, 2] == pytest.approx(-far[0, 2]) and abs(near[0, 2]) > 0.01


@pytest.mark.parametrize("m2", [20.1, 24.6])
def test_a_ten_percent_change_of_a_mass_is_seen(m2: float) -> None:
    """The references are sharp: m2 off by 10 % moves I(q) far outside their tolerance."""
    changed = PumaSlenderRod(m=(M1, m2, M3))
    for q in POSES:
        diff = np.abs(changed.inertia(np.array(q)) - section9_formulas(q)).max()
        assert diff > 0.1


def test_puma_slender_rod_has_the_toolbox_puma_signs_and_rough_size() -> None:
    """The ld terms' sign (not fixed by the paper) is the toolbox PUMA 560's, wrist locked at 0.

    The masses differ (the paper's 22.36 and 5.0 kg against Corke's 17.4 and 4.8), so only the
    signs and the size, within a factor of 3.5, are compared.
    """
    rtb = pytest.importorskip("roboticstoolbox")
    toolbox = rtb.models.DH.Puma560()
    model = PumaSlenderRod()
    for q in POSES:
        full = toolbox.inertia(np.concatenate([q, np.zeros(3)]))[:3, :3]
        nominal = model.inertia(np.array(q))
        for i, j in ((0, 1), (0, 2)):
            if abs(full[i, j]) > 0.02:
                assert np.sign(nominal[i, j]) == np.sign(full[i, j]), (q, i, j)
        ratio = np.diag(nominal) / np.diag(full)
        assert np.all((ratio > 1 / 3.5) & (ratio < 3.5)), (q, ratio)


@pytest.mark.parametrize("q2", [0.0, 0.7, -2.1, math.pi])
def test_scara_inertia_is_eq51(
    scara_model: tuple[Callable[..., np.ndarray], ...], q2: float
) -> None:
    eq51, _ = scara_model
    q = np.array([0.4, q2])
    np.testing.assert_allclose(ScaraInertia().inertia(q), eq51(q), rtol=1e-14)


def test_added_inertia_adds_its_diagonal_and_nothing_else() -> None:
    base = PumaSlenderRod()
    diagonal = (0.78, 2.32, 0.58)
    model = AddedInertia(base, diagonal)
    assert model.n_joints == 3 and model.robot == "PUMA560" and model.name == "paper+motor"
    for q in POSES:
        np.testing.assert_array_equal(
            model.inertia(np.array(q)), base.inertia(np.array(q)) + np.diag(diagonal)
        )
