"""Write ``assets/panda.urdf``: the Franka Emika Panda with the dynamics identified by Gaz et al.

Source of the dynamic parameters (facts, used as published; none of the source's code is used):
C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the
Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization",
IEEE Robotics and Automation Letters 4(4), 2019; supplementary material (revised October 15th,
2019) in the repository ``marcocognetti/FrankaEmikaPandaDynModel``
(``pdf/RA-L_2019_PandaDynIdent_SUPPLEMENTARY_MATERIAL.pdf``), which is licensed GPL-3.0:
Table III (the 43 dynamic coefficients, their expressions and the identified values
``pi_R-E``), Tables VIII and IX (the feasible link parameters ``p^``). Limits: Franka Emika's
Panda datasheet.

Which parameters. Gaz et al.'s closed-form model (``matlab/dyn_model_panda/``, whose numbers
are the ``pi_R-E`` column of Table III, e.g. the ``sin q2`` gravity coefficient 3.1026) is the
model whose residual against the real robot the tests compare with. The feasible set ``p^`` of
Tables VIII and IX does not reproduce it: its coefficients ``pi(p^)`` differ (Table III, fourth
column; e.g. ``J7zz`` 0.0049 against 0.0013, ``J5xx - J5yy + J6yy + 0.0077 m7`` -0.0075 against
0.0322), and along the real robot's exciting trajectory 1 it leaves an RMS torque residual of
0.773, 1.345, 0.792, 0.775, 0.180, 0.168, 0.077 N*m on joints 1-7, against the closed form's
0.78, 1.38, 0.80, 0.79, 0.16, 0.16, 0.07 (measured with an independent recursion). ``pi_R-E``
itself is physically inconsistent (as Gaz et al. note: no link parameters with positive-definite
pseudo-inertias give it; the largest smallest eigenvalue reachable on the affine set of
parameters realising it is negative), so no URDF can hold it exactly. What is written here is
therefore :func:`fit`'s result: the physically consistent link parameters (every link's
pseudo-inertia positive definite, so positive masses and inertias that satisfy the triangle
inequality) whose joint torques are nearest the closed form's in the RMS over 200 random states
inside the datasheet's limits (positions, velocities, accelerations of 7.5-20 rad/s^2), started
from ``p^``. It is not fitted to any measurement. Its torques differ from the closed form's by
0.060 N*m RMS over those states (``p^``: 0.197 N*m).

This is a development tool, not a runtime dependency (it needs scipy): the generated URDF is
committed, and ``tests/sim/test_panda_model.py`` checks it against an independent recursion on
the published coefficients, against roboticstoolbox-python's model of the URDF and against the
torques a real Panda measured. Run it again only to regenerate (about a minute)::

    python scripts/generate_panda_urdf.py

Frames. Franka's kinematics are given in modified (Craig) Denavit-Hartenberg parameters, frame
``i`` on link ``i`` with joint ``i`` about its ``z``: ``T(i-1 -> i) = Rx(alpha_{i-1}) Tx(a_{i-1})
Rz(q_i) Tz(d_i)``. URDF link ``panda_link{i}`` is DH frame ``i`` itself, so joint ``i``'s origin
is ``xyz = (a_{i-1}, -sin(alpha_{i-1}) d_i, cos(alpha_{i-1}) d_i)``, ``rpy = (alpha_{i-1}, 0, 0)``,
and it turns about its local ``z``. Gaz et al. give each link's centre of mass and inertia tensor
in that same DH frame, the tensor about the centre of mass (their Table III's coefficients use
``J = I + m (c^T c E - c c^T)`` about the frame origin; ``pi(p^)`` is reproduced by this reading,
e.g. ``J7zz``, ``J7xy``, ``J7xx - J7yy``), with the usual sign of the products (``Ixy`` is the
tensor element ``-sum(m x y)``), which is URDF's convention too. So each ``<inertial>`` is
``xyz = c_i``, ``rpy = 0`` and the full tensor. PyBullet diagonalises a full tensor on load
(``URDF_USE_INERTIA_FROM_FILE``) and turns the inertial frame to its principal axes; the test
checks the resulting mass matrix against an independent model. Every tensor satisfies the
triangle inequality (checked below), so PyBullet zeroes none.

The base ``panda_link0`` (fixed) and the flange ``panda_link8`` (``d = 0.107`` m past frame 7,
fixed, massless: the payload link) carry no identified parameters; link 0 has no effect on the
dynamics of a fixed-base arm.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: Franka's modified DH parameters per joint: (a_{i-1}, d_i, alpha_{i-1}), m and rad.
DH = (
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -math.pi / 2),
    (0.0, 0.316, math.pi / 2),
    (0.0825, 0.0, math.pi / 2),
    (-0.0825, 0.384, -math.pi / 2),
    (0.0, 0.0, math.pi / 2),
    (0.088, 0.0, math.pi / 2),
)
#: The flange frame past frame 7: (a, d, alpha).
FLANGE = (0.0, 0.107, 0.0)

#: Gaz et al. 2019, supplementary Table VIII, column p^: link masses, kg.
MASS = (4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 7.35522e-01)

#: Table VIII, p^: centres of mass in the DH link frames, m. Link 1's c1z is "don't care" (it
#: does not enter the dynamics: link 1 turns about its z); 0 is used.
COM = (
    (3.875e-03, 2.081e-03, 0.0),
    (-3.141e-03, -2.872e-02, 3.495e-03),
    (2.7518e-02, 3.9252e-02, -6.6502e-02),
    (-5.317e-02, 1.04419e-01, 2.7454e-02),
    (-1.1953e-02, 4.1065e-02, -3.8437e-02),
    (6.0149e-02, -1.4117e-02, -1.0517e-02),
    (1.0517e-02, -4.252e-03, 6.1597e-02),
)

#: Table IX, p^: inertia tensors about the centres of mass, DH link-frame axes, kg*m^2, as
#: (Ixx, Ixy, Ixz, Iyy, Iyz, Izz).
INERTIA = (
    (7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03),
    (7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02),
    (3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02),
    (2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02),
    (3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03),
    (1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03),
    (1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03),
)

#: Franka Emika's datasheet: joint position limits, rad.
LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
#: Datasheet: joint velocity limits, rad/s, and torque limits, N*m.
VELOCITY = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)

JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))

#: The standard inertial parameters of one link, in :func:`parameters`' order: mass, first
#: moment ``m c``, and the inertia tensor about the link frame's origin ``J``.
PARAMETER_NAMES = ("m", "hx", "hy", "hz", "Jxx", "Jxy", "Jxz", "Jyy", "Jyz", "Jzz")

_D3, _A4, _D5, _A7 = 0.316, 0.0825, 0.384, 0.088
_M4567 = {(j, "m"): 1.0 for j in (4, 5, 6, 7)}
_M567 = {(j, "m"): 1.0 for j in (5, 6, 7)}


def _times(terms: dict[tuple[int, str], float], k: float) -> dict[tuple[int, str], float]:
    return {key: k * v for key, v in terms.items()}


#: Gaz et al. 2019, supplementary Table III: each dynamic coefficient as its expression in the
#: link parameters (``{(link, name): factor}``, names of :data:`PARAMETER_NAMES`; the table's
#: ``cix mi`` is ``hx`` of link i, its ``Jixy`` is ``Jxy``) and its identified value ``pi_R-E``
#: (the numbers of the closed-form model). The table's rounded factors are written here as the
#: kinematic products they stand for (0.0998 = d3^2, 0.632 = 2 d3, 0.1067 = d3^2 + a4^2, 0.0068 =
#: a4^2, 0.0136 = 2 a4^2, 0.768 = 2 d5, 0.1406 = d5^2 - a4^2, 0.0317 = a4 d5, 0.1543 = d5^2 +
#: a4^2, 0.0077 = a7^2); the table prints row 2's 0.1067 over (m3 + ... + m7), a typo for
#: d3^2 m3 + 0.1067 (m4 + ... + m7) (the value pi(p^) = 0.9896 needs that reading, and only it
#: is a combination of the regressor's columns). Every row is checked to be a base parameter
#: (orthogonal to the regressor's null space) by ``tests/sim/test_panda_model.py``.
COEFFICIENTS: tuple[tuple[dict[tuple[int, str], float], float], ...] = (
    ({(2, "Jyy"): 1, (1, "Jzz"): 1}, 0.0292),
    (
        {(2, "Jxx"): 1, (2, "Jyy"): -1, (3, "Jyy"): 1, (3, "m"): _D3**2, (3, "hz"): 2 * _D3}
        | _times(_M4567, _D3**2 + _A4**2),
        0.9818,
    ),
    ({(2, "Jxy"): 1}, -0.0052),
    ({(2, "Jxz"): 1}, 0.0284),
    ({(2, "Jyz"): 1}, -0.0035),
    (
        {(3, "Jyy"): 1, (2, "Jzz"): 1, (3, "m"): _D3**2, (3, "hz"): 2 * _D3}
        | _times(_M4567, _D3**2 + _A4**2),
        1.0428,
    ),
    ({(3, "Jxx"): 1, (3, "Jyy"): -1, (4, "Jyy"): 1, (4, "m"): -(_A4**2)}, 0.0106),
    ({(3, "Jxy"): 1, (4, "hz"): _A4}, -0.0002),
    ({(3, "Jxz"): 1}, -0.0104),
    ({(3, "Jyz"): 1}, -0.0048),
    ({(4, "Jyy"): 1, (3, "Jzz"): 1, (4, "m"): _A4**2} | _times(_M567, 2 * _A4**2), 0.1169),
    (
        {(4, "Jxx"): 1, (4, "Jyy"): -1, (5, "Jyy"): 1, (5, "hz"): 2 * _D5}
        | _times(_M567, _D5**2 - _A4**2),
        0.5324,
    ),
    ({(4, "Jxy"): 1, (5, "hz"): _A4} | _times(_M567, _A4 * _D5), 0.1501),
    ({(4, "Jxz"): 1}, 0.0048),
    ({(4, "Jyz"): 1}, -0.0027),
    (
        {(5, "Jyy"): 1, (4, "Jzz"): 1, (5, "hz"): 2 * _D5} | _times(_M567, _D5**2 + _A4**2),
        0.6369,
    ),
    ({(5, "Jxx"): 1, (5, "Jyy"): -1, (6, "Jyy"): 1, (7, "m"): _A7**2}, 0.0322),
    ({(5, "Jxy"): 1}, -0.0037),
    ({(5, "Jxz"): 1}, -0.0061),
    ({(5, "Jyz"): 1}, 0.0077),
    ({(6, "Jyy"): 1, (5, "Jzz"): 1, (7, "m"): _A7**2}, 0.0181),
    ({(6, "Jxx"): 1, (6, "Jyy"): -1, (7, "Jyy"): 1, (7, "m"): -(_A7**2)}, -0.0065),
    ({(6, "Jxy"): 1, (7, "hz"): _A7}, 0.0054),
    ({(6, "Jxz"): 1}, -1.2901e-5),
    ({(6, "Jyz"): 1}, 0.0008),
    ({(7, "Jyy"): 1, (6, "Jzz"): 1, (7, "m"): _A7**2}, 0.0250),
    ({(7, "Jxx"): 1, (7, "Jyy"): -1}, -0.0018),
    ({(7, "Jxy"): 1}, 0.0012),
    ({(7, "Jxz"): 1}, 0.0018),
    ({(7, "Jyz"): 1}, -0.0006),
    ({(7, "Jzz"): 1}, 0.0013),
    ({(2, "hx"): 1}, -0.0054),
    ({(2, "hy"): 1, (3, "m"): -_D3, (3, "hz"): -1} | _times(_M4567, -_D3), -3.1026),
    ({(3, "hx"): 1} | _times(_M4567, _A4), 0.6874),
    ({(3, "hy"): 1, (4, "hz"): -1}, 0.0234),
    ({(4, "hx"): 1} | _times(_M567, -_A4), -0.4888),
    ({(4, "hy"): 1, (5, "hz"): 1} | _times(_M567, _D5), 1.7185),
    ({(5, "hx"): 1}, -0.0100),
    ({(5, "hy"): 1, (6, "hz"): -1}, 0.0771),
    ({(6, "hx"): 1, (7, "m"): _A7}, 0.1657),
    ({(6, "hy"): 1, (7, "hz"): -1}, -0.0677),
    ({(7, "hx"): 1}, 0.0062),
    ({(7, "hy"): 1}, -0.0005),
)


def coefficient_matrix() -> tuple[np.ndarray, np.ndarray]:
    """Table III as ``(K, pi_RE)``: ``K @ parameters(...) = pi`` for the 70 link parameters."""
    k = np.zeros((len(COEFFICIENTS), 7 * len(PARAMETER_NAMES)))
    for row, (terms, _) in enumerate(COEFFICIENTS):
        for (link, name), factor in terms.items():
            k[row, (link - 1) * len(PARAMETER_NAMES) + PARAMETER_NAMES.index(name)] = factor
    return k, np.array([value for _, value in COEFFICIENTS])


def parameters(mass, com, inertia) -> np.ndarray:
    """The 70 standard parameters (:data:`PARAMETER_NAMES` per link) of masses, CoMs, tensors."""
    out = []
    for m, c, values in zip(mass, com, inertia):
        c = np.asarray(c, dtype=float)
        j = tensor(values) + m * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axis
        out += [m, *(m * c), j[0, 0], j[0, 1], j[0, 2], j[1, 1], j[1, 2], j[2, 2]]
    return np.array(out)


def link_data(phi: np.ndarray) -> tuple[tuple[float, ...], tuple, tuple]:
    """The inverse of :func:`parameters`: masses, CoMs and tensors about the CoMs."""
    mass, com, inertia = [], [], []
    for i in range(7):
        m, hx, hy, hz, xx, xy, xz, yy, yz, zz = phi[10 * i : 10 * i + 10]
        c = np.array([hx, hy, hz]) / m
        j = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        ic = j - m * (c @ c * np.eye(3) - np.outer(c, c))
        mass.append(float(m))
        com.append(tuple(float(x) for x in c))
        inertia.append(
            tuple(float(ic[a, b]) for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
        )
    return tuple(mass), tuple(com), tuple(inertia)


def _rot(alpha: float, q: float) -> np.ndarray:
    """``Rx(alpha) Rz(q)``."""
    ca, sa, cq, sq = math.cos(alpha), math.sin(alpha), math.cos(q), math.sin(q)
    return np.array([[cq, -sq, 0.0], [ca * sq, ca * cq, -sa], [sa * sq, sa * cq, ca]])


def regressor(q, qd, qdd, g0: float = 9.81) -> np.ndarray:
    """``Y`` (7, 70) with ``tau = Y @ parameters``: Newton-Euler on the modified DH frames."""
    z = np.array([0.0, 0.0, 1.0])
    w, wd, vd = np.zeros(3), np.zeros(3), np.array([0.0, 0.0, g0])
    frames, per_link = [], []
    for i, (a, d, alpha) in enumerate(DH):
        r = _rot(alpha, q[i])
        p = np.array([a, -math.sin(alpha) * d, math.cos(alpha) * d])
        frames.append((r, p))
        vd = r.T @ (np.cross(wd, p) + np.cross(w, np.cross(w, p)) + vd)
        w_new = r.T @ w + qd[i] * z
        wd = r.T @ wd + np.cross(r.T @ w, qd[i] * z) + qdd[i] * z
        w = w_new
        per_link.append((w.copy(), wd.copy(), vd.copy()))
    y = np.zeros((7, 70))
    # Column by column: the wrench of a unit parameter of link i, carried back to every joint.
    for i, (w, wd, vd) in enumerate(per_link):
        for k in range(10):
            e = np.zeros(10)
            e[k] = 1.0
            m, h, jv = e[0], e[1:4], e[4:]
            jt = np.array([[jv[0], jv[1], jv[2]], [jv[1], jv[3], jv[4]], [jv[2], jv[4], jv[5]]])
            f = m * vd + np.cross(wd, h) + np.cross(w, np.cross(w, h))
            n = jt @ wd + np.cross(w, jt @ w) + np.cross(h, vd)
            y[i, 10 * i + k] = n[2]
            for j in range(i, 0, -1):  # to joint j - 1: n_{j-1} = R n_j + p x (R f_j)
                r, p = frames[j]
                f = r @ f
                n = r @ n + np.cross(p, f)
                y[j - 1, 10 * i + k] = n[2]
    return y


def _pseudo_inertia_min(phi: np.ndarray) -> np.ndarray:
    """The smallest eigenvalue of each link's (scaled) pseudo-inertia: > 0 is consistent."""
    out = []
    scale = np.diag([10.0, 10.0, 10.0, 1.0])  # lengths in decimetres: comparable entries
    for i in range(7):
        m, hx, hy, hz, xx, xy, xz, yy, yz, zz = phi[10 * i : 10 * i + 10]
        j = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        p = np.zeros((4, 4))
        p[:3, :3] = 0.5 * np.trace(j) * np.eye(3) - j
        p[:3, 3] = p[3, :3] = (hx, hy, hz)
        p[3, 3] = m
        out.append(np.linalg.eigvalsh(scale @ p @ scale)[0])
    return np.array(out)


def fit(states: int = 200, seed: int = 1) -> np.ndarray:
    """Physically consistent parameters nearest the closed-form model ``pi_R-E`` in torque.

    Minimises the mean square of ``Y (phi - phi_RE)`` over ``states`` random states inside the
    datasheet limits (``phi_RE``: ``p^`` moved onto ``K phi = pi_R-E`` by a least change), with
    every link's pseudo-inertia kept positive definite, from ``p^``. Deterministic (seeded).
    """
    from scipy.optimize import minimize

    k, pi_re = coefficient_matrix()
    phi_hat = parameters(MASS, COM, INERTIA)
    scale = np.tile([1.0, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01], 7)
    phi_re = phi_hat + scale * (np.linalg.pinv(k * scale) @ (pi_re - k @ phi_hat))
    rng = np.random.default_rng(seed)
    accel = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    y = np.vstack(
        [
            regressor(
                rng.uniform(LOWER, UPPER),
                rng.uniform(-np.array(VELOCITY), VELOCITY),
                rng.uniform(-accel, accel),
            )
            for _ in range(states)
        ]
    )
    target = y @ phi_re
    weight = 1e-6 / scale**2

    def objective(phi: np.ndarray) -> float:
        r = y @ phi - target
        d = phi - phi_hat
        return float(r @ r / len(r) + d @ (weight * d))

    def gradient(phi: np.ndarray) -> np.ndarray:
        return 2.0 * y.T @ (y @ phi - target) / len(target) + 2.0 * weight * (phi - phi_hat)

    result = minimize(
        objective,
        phi_hat,
        jac=gradient,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda phi: _pseudo_inertia_min(phi) - 1e-4}],
        options={"maxiter": 2000, "ftol": 1e-14},
    )
    phi = result.x
    if np.any(_pseudo_inertia_min(phi) <= 0.0):
        raise AssertionError("the fit left a link physically inconsistent")
    rms = math.sqrt(float(np.mean((y @ phi - target) ** 2)))
    rms_hat = math.sqrt(float(np.mean((y @ phi_hat - target) ** 2)))
    print(
        f"torque RMS from the closed form over {states} states: {rms:.4f} N*m (p^: {rms_hat:.4f})"
    )
    return phi


HEADER = """<?xml version="1.0"?>
<!-- Generated by scripts/generate_panda_urdf.py. Do not edit by hand.
     The Franka Emika Panda: Franka's modified DH kinematics, Franka's datasheet limits, and
     dynamic parameters from C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca,
     "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of Feasible
     Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019, supplementary material
     (repository marcocognetti/FrankaEmikaPandaDynModel, GPL-3.0; its published values are used,
     none of its code): the physically consistent link parameters nearest, in joint torque, to
     their closed-form model (Table III's identified coefficients), started from their feasible
     set p^ (Tables VIII, IX); see the script's docstring. Centres of mass and inertia tensors
     (about the centre of mass) are in the DH link frames, which are the URDF link frames here.
     Only rigid-body data lives here; the joint friction (Gaz et al.'s model) is drive data, in
     smcspo_gym/envs/robots.py. -->
<robot name="panda">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="dark"><color rgba="0.25 0.25 0.28 1"/></material>
  <link name="panda_link0">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <visual><origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><cylinder radius="0.09" length="0.1"/></geometry><material name="dark"/></visual>
  </link>
"""


def fmt(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def tensor(values: tuple[float, ...]) -> np.ndarray:
    """The symmetric 3x3 tensor of ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)``."""
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def joint_origin(a: float, d: float, alpha: float) -> tuple[tuple[float, float, float], float]:
    """A modified-DH row as a URDF joint origin: ``xyz`` and the roll ``alpha``."""
    return (a, -math.sin(alpha) * d, math.cos(alpha) * d), alpha


def check_inertia(inertia) -> None:
    """Every tensor positive definite with principal moments satisfying the triangle inequality."""
    for i, values in enumerate(inertia, start=1):
        moments = np.linalg.eigvalsh(tensor(values))
        if np.any(moments <= 0.0):
            raise ValueError(f"link {i}: inertia tensor not positive definite: {moments}")
        a, b, c = moments
        if not (a + b >= c and b + c >= a and a + c >= b):
            raise ValueError(f"link {i}: principal moments {moments} violate the triangle rule")


def link_visual(a_next: float, d_next: float, alpha_next: float) -> str:
    """A grey rod from this frame's origin to the next joint's origin (a rough look only)."""
    (x, y, z), _ = joint_origin(a_next, d_next, alpha_next)
    length = math.sqrt(x * x + y * y + z * z)
    if length < 1e-9:
        return (
            '    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/>'
            '</geometry><material name="white"/></visual>'
        )
    # The cylinder's axis (local z) turned onto (x, y, z): pitch then yaw.
    pitch = math.atan2(math.hypot(x, y), z)
    yaw = math.atan2(y, x)
    return (
        f'    <visual><origin xyz="{fmt((x / 2, y / 2, z / 2))}" rpy="0 {pitch:.12g} {yaw:.12g}"/>'
        f'<geometry><cylinder radius="0.05" length="{length:.6g}"/></geometry>'
        '<material name="white"/></visual>'
    )


def build(mass, com, inertia) -> str:
    """The URDF text for link masses, CoMs (DH frames) and tensors about the CoMs."""
    check_inertia(inertia)
    text = [HEADER]
    rows = (*DH, FLANGE)
    for i in range(7):
        name = f"panda_link{i + 1}"
        ixx, ixy, ixz, iyy, iyz, izz = inertia[i]
        text.append(f'  <link name="{name}">')
        text.append(
            f'    <inertial><origin xyz="{fmt(com[i])}" rpy="0 0 0"/>'
            f'<mass value="{mass[i]:.12g}"/>'
            f'<inertia ixx="{ixx:.12g}" ixy="{ixy:.12g}" ixz="{ixz:.12g}" iyy="{iyy:.12g}" '
            f'iyz="{iyz:.12g}" izz="{izz:.12g}"/></inertial>'
        )
        text.append(link_visual(*rows[i + 1]))
        text.append("  </link>")
        xyz, roll = joint_origin(*DH[i])
        text.append(
            f'  <joint name="{JOINT_NAMES[i]}" type="revolute">'
            f'<parent link="panda_link{i}"/><child link="{name}"/>'
            f'<origin xyz="{fmt(xyz)}" rpy="{roll:.15g} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{LOWER[i]:.12g}" upper="{UPPER[i]:.12g}" effort="{EFFORT[i]:.6g}"'
            f' velocity="{VELOCITY[i]:.6g}"/>'
            '<dynamics damping="0" friction="0"/></joint>'
        )
    xyz, roll = joint_origin(*FLANGE)
    text.append(
        '  <link name="panda_link8">\n'
        '    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>\n'
        '    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.045" '
        'length="0.02"/></geometry><material name="dark"/></visual>\n'
        "  </link>"
    )
    text.append(
        '  <joint name="panda_joint8" type="fixed">'
        '<parent link="panda_link7"/><child link="panda_link8"/>'
        f'<origin xyz="{fmt(xyz)}" rpy="{roll:.15g} 0 0"/></joint>'
    )
    text.append("</robot>\n")
    return "\n".join(text)


def main() -> None:
    out = Path(__file__).resolve().parents[1] / "assets" / "panda.urdf"
    out.write_text(build(*link_data(fit())))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
