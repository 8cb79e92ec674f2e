"""The Panda's physics (``Panda-v0``) against independent models and against a real Panda.

Sources (facts, used as published; none of the source's code is used): C. Gaz, M. Cognetti,
A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of the Franka Emika Panda
Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4),
2019, and its repository ``marcocognetti/FrankaEmikaPandaDynModel`` (GPL-3.0): the dynamic
coefficients of its supplementary Table III (held by ``scripts/generate_panda_urdf.py``) and the
real robot's log of exciting trajectory 1 (``tests/data/panda/``, see its README).

1. The simulated rigid body (PyBullet, from ``assets/panda.urdf``) against a model written here
   from the URDF's numbers by a different method (link Jacobians: ``M = sum m Jv^T Jv +
   Jw^T R I R^T Jw``, gravity ``sum m Jv^T g``, Coriolis from the derivative of ``M``) on
   Franka's modified DH frames, at 20 random poses within the limits: this checks the frames,
   the full (non-diagonal) inertia tensors, which PyBullet diagonalises on load, and the CoMs.
2. The URDF against Gaz et al.'s closed-form model, i.e. their Table III's identified
   coefficients: the torques along random motions (the Table's coefficients realised by link
   parameters through a recursion written here), and the check that each Table III row is a
   base parameter of the recursion's regressor.
3. ``Panda-v0``'s ``inverse_dynamics`` (rigid body plus Gaz et al.'s friction, the model the
   physics runs) against the torques the real Panda measured: the RMS residual on every joint
   at most 1.02 times what the model reaches today (:data:`RESIDUAL_TODAY`), which is below
   Gaz et al.'s own closed-form model's on the same log (0.78, 1.38, 0.80, 0.79, 0.16, 0.16,
   0.07 N*m, docs/panda.md's residual table), so that a transcription error in the friction table or
   the link data fails it.
"""

from __future__ import annotations

import importlib.util
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from types import ModuleType

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers Panda-v0
from smcspo_gym.envs.robots import PANDA, PANDA_FRICTION
from smcspo_gym.sim.simulator import GRAVITY, asset_path

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "panda" / "exciting_traj_1.npz"

#: Gaz et al.'s model's RMS residual on the real robot's exciting trajectory 1, N*m per joint.
GAZ_RESIDUAL = np.array([0.78, 1.38, 0.80, 0.79, 0.16, 0.16, 0.07])
#: What ``Panda-v0``'s ``inverse_dynamics`` reaches on that log today, N*m per joint (measured
#: 0.755901, 1.325620, 0.775787, 0.763922, 0.159245, 0.157369, 0.067496).
RESIDUAL_TODAY = np.array([0.7559, 1.3256, 0.7758, 0.7639, 0.1592, 0.1574, 0.0675])
#: The bound is this factor times :data:`RESIDUAL_TODAY` on every joint. 1.1 times Gaz et al.'s
#: residual let a sign error through (``p3`` of joint 6 flipped: 0.175 N*m, under 0.176); at
#: 1.02 that flip fails (0.1752 > 0.1605), as does a flipped sign of every ``p1`` and ``p2``
#: and of ``p3`` on joints 2, 5, 6, 7. The offsets ``p3`` of joints 1, 3 and 4 are too small
#: to show in this log's torques: their flipped signs raise those joints' residuals by 1.1 %,
#: 1.2 % and 0.4 % only.
RESIDUAL_FACTOR = 1.02
#: The per-joint bound on the residual, N*m.
RESIDUAL_BOUND = RESIDUAL_FACTOR * RESIDUAL_TODAY


def _generator() -> ModuleType:
    """``scripts/generate_panda_urdf.py`` (the published tables), as a module."""
    spec = importlib.util.spec_from_file_location(
        "generate_panda_urdf", ROOT / "scripts" / "generate_panda_urdf.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


GEN = _generator()


def _urdf_links() -> list[tuple[float, np.ndarray, np.ndarray]]:
    """``(mass, CoM, inertia tensor about the CoM)`` of panda_link1..7, read from the URDF."""
    root = ET.parse(asset_path("panda.urdf")).getroot()
    out = []
    for i in range(1, 8):
        inertial = root.find(f"link[@name='panda_link{i}']/inertial")
        assert inertial is not None
        origin = inertial.find("origin")
        assert origin is not None and origin.get("rpy") == "0 0 0"
        mass = float(inertial.find("mass").get("value"))  # type: ignore[union-attr]
        com = np.array([float(x) for x in origin.get("xyz").split()])  # type: ignore[union-attr]
        el = inertial.find("inertia")
        assert el is not None
        xx, xy, xz, yy, yz, zz = (
            float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        )  # type: ignore[arg-type]
        out.append((mass, com, np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])))
    return out


def _frames(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """World rotation and origin of DH frames 1..7 (modified DH, Franka's table)."""
    r, p = np.eye(3), np.zeros(3)
    out = []
    for (a, d, alpha), qi in zip(GEN.DH, q):
        ca, sa, cq, sq = math.cos(alpha), math.sin(alpha), math.cos(qi), math.sin(qi)
        # Rx(alpha) Tx(a) Rz(q) Tz(d)
        rot = np.array([[cq, -sq, 0.0], [ca * sq, ca * cq, -sa], [sa * sq, sa * cq, ca]])
        p = p + r @ np.array([a, -sa * d, ca * d])
        r = r @ rot
        out.append((r, p))
    return out


def _jacobian_model(q: np.ndarray, links) -> tuple[np.ndarray, np.ndarray]:
    """``M(q)`` and the gravity torque ``g(q)`` by link Jacobians (no recursion)."""
    frames = _frames(q)
    m = np.zeros((7, 7))
    g = np.zeros(7)
    up = np.array([0.0, 0.0, GRAVITY])
    for i, (mass, com, inertia) in enumerate(links):
        r_i, p_i = frames[i]
        c = p_i + r_i @ com
        jv = np.zeros((3, 7))
        jw = np.zeros((3, 7))
        for j in range(i + 1):
            r_j, p_j = frames[j]
            z = r_j[:, 2]
            jv[:, j] = np.cross(z, c - p_j)
            jw[:, j] = z
        world_inertia = r_i @ inertia @ r_i.T
        m += mass * jv.T @ jv + jw.T @ world_inertia @ jw
        g += mass * jv.T @ up
    return m, g


def _coriolis(q: np.ndarray, qd: np.ndarray, links, h: float = 1e-6) -> np.ndarray:
    """``C(q, qd) qd = dM/dt qd - 1/2 d(qd^T M qd)/dq``, by central differences of ``M``."""
    dm = []
    for k in range(7):
        e = np.zeros(7)
        e[k] = h
        dm.append((_jacobian_model(q + e, links)[0] - _jacobian_model(q - e, links)[0]) / (2 * h))
    m_dot = sum(dm_k * v for dm_k, v in zip(dm, qd))
    return m_dot @ qd - 0.5 * np.array([qd @ dm_k @ qd for dm_k in dm])


#: PyBullet turns each full inertia tensor to its principal axes by an iterative (Jacobi)
#: diagonalisation with a convergence threshold: the mass matrix agrees to about 1e-8 of its
#: largest entry (measured 5e-9), not to rounding. A frame or sign error is of order 1e-2.
DIAG_TOL = 1e-7


@pytest.fixture
def panda():
    env = gym.make("Panda-v0")
    env.reset(seed=0)
    yield env.unwrapped
    env.close()


def _random_states(rng: np.random.Generator, count: int):
    lo, hi = np.array(GEN.LOWER), np.array(GEN.UPPER)
    vmax = np.array(GEN.VELOCITY)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.uniform(-vmax, vmax)


# ----------------------------------------------------------------- 1. PyBullet vs the Jacobians
def test_pybullets_mass_matrix_gravity_and_coriolis_equal_an_independent_model(panda) -> None:
    links = _urdf_links()
    sim = panda.sim
    for q, qd in _random_states(np.random.default_rng(20), 20):
        m_ref, g_ref = _jacobian_model(q, links)
        m_pb = sim.mass_matrix(q)
        g_pb = sim.bias_torque(q, np.zeros(7))
        c_pb = sim.bias_torque(q, qd) - g_pb
        c_ref = _coriolis(q, qd, links)
        np.testing.assert_allclose(m_pb, m_ref, rtol=0, atol=DIAG_TOL * np.abs(m_ref).max())
        np.testing.assert_allclose(g_pb, g_ref, rtol=0, atol=1e-9 * np.abs(g_ref).max())
        np.testing.assert_allclose(c_pb, c_ref, rtol=0, atol=1e-6 * np.abs(c_ref).max())
        # The off-diagonal tensors matter: with them dropped the mass matrix is visibly off.
        diag_links = [(mm, c, np.diag(np.diag(i))) for mm, c, i in links]
        assert np.abs(_jacobian_model(q, diag_links)[0] - m_ref).max() > 1e-4


def test_every_link_is_physically_consistent_and_pybullet_keeps_every_inertia(panda) -> None:
    """Positive masses; principal moments positive and within the triangle inequality."""
    import pybullet

    sim = panda.sim
    for (mass, _, inertia), joint in zip(_urdf_links(), sim.joint_ids):
        moments = np.linalg.eigvalsh(inertia)
        assert mass > 0.0 and np.all(moments > 0.0)
        a, b, c = moments
        assert a + b >= c
        info = pybullet.getDynamicsInfo(sim.body_id, joint, physicsClientId=sim.client_id)
        np.testing.assert_allclose(info[0], mass, rtol=1e-12)
        np.testing.assert_allclose(sorted(info[2]), moments, rtol=1e-9)  # diagonalised, not zeroed


# ----------------------------------------------------------------- 2. vs Gaz et al.'s closed form
def test_each_table_iii_coefficient_is_a_base_parameter() -> None:
    """Each published coefficient lies in the row space of the regressor (none mistyped)."""
    k, _ = GEN.coefficient_matrix()
    rng = np.random.default_rng(2)
    y = np.vstack(
        [GEN.regressor(q, qd, rng.uniform(-5, 5, 7)) for q, qd in _random_states(rng, 30)]
    )
    _, s, vt = np.linalg.svd(y)
    rank = int(np.sum(s > 1e-9 * s[0]))
    assert rank == len(GEN.COEFFICIENTS) == np.linalg.matrix_rank(k) == 43
    null = vt[rank:].T
    assert np.abs(k @ null).max() < 1e-9


def test_the_urdf_is_near_gaz_closed_form_and_nearer_than_the_feasible_set() -> None:
    """Torques of the URDF vs Gaz et al.'s closed form (Table III's pi_R-E) along random motions.

    The closed form is realised here by the least change of the published ``p^`` that gives
    Table III's coefficients exactly (not physically consistent, but any such parameters give
    the closed form's torques). The URDF, physically consistent, stays within 0.1 N*m RMS of it
    (measured 0.060 N*m at generation); the published ``p^`` is 0.2 N*m away.
    """
    k, pi_re = GEN.coefficient_matrix()
    phi_hat = GEN.parameters(GEN.MASS, GEN.COM, GEN.INERTIA)
    scale = np.tile([1.0, 0.1, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01], 7)
    phi_re = phi_hat + scale * (np.linalg.pinv(k * scale) @ (pi_re - k @ phi_hat))
    np.testing.assert_allclose(k @ phi_re, pi_re, atol=1e-12)
    links = _urdf_links()
    phi_urdf = GEN.parameters(
        [m for m, _, _ in links],
        [c for _, c, _ in links],
        [(i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2]) for _, _, i in links],
    )
    rng = np.random.default_rng(9)
    accel = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
    diff_urdf, diff_hat = [], []
    for q, qd in _random_states(rng, 100):
        y = GEN.regressor(q, qd, rng.uniform(-accel, accel), GRAVITY)
        diff_urdf.append(y @ (phi_urdf - phi_re))
        diff_hat.append(y @ (phi_hat - phi_re))
    rms_urdf = math.sqrt(np.mean(np.square(diff_urdf)))
    rms_hat = math.sqrt(np.mean(np.square(diff_hat)))
    assert rms_urdf < 0.1
    assert rms_hat > 2 * rms_urdf


def test_the_recursion_used_for_the_fit_equals_pybullet(panda) -> None:
    """The generator's regressor (Newton-Euler on the DH frames) gives PyBullet's torques."""
    links = _urdf_links()
    phi = GEN.parameters(
        [m for m, _, _ in links],
        [c for _, c, _ in links],
        [(i[0, 0], i[0, 1], i[0, 2], i[1, 1], i[1, 2], i[2, 2]) for _, _, i in links],
    )
    rng = np.random.default_rng(4)
    for q, qd in _random_states(rng, 5):
        qdd = rng.uniform(-5, 5, 7)
        tau = panda.sim.bias_torque(q, qd) + panda.sim.mass_matrix(q) @ qdd
        np.testing.assert_allclose(
            GEN.regressor(q, qd, qdd, GRAVITY) @ phi, tau, rtol=0, atol=1e-8 * np.abs(tau).max()
        )


# ----------------------------------------------------------------- 3. vs the real robot
def _residuals(env, friction: bool = True) -> np.ndarray:
    data = np.load(DATA)
    predicted = np.array(
        [env.inverse_dynamics(q, qd, qdd) for q, qd, qdd in zip(data["q"], data["qd"], data["qdd"])]
    )
    return np.sqrt(np.mean((data["tau"] - predicted) ** 2, axis=0))


def test_the_kept_samples_are_the_ones_the_residual_is_defined_on() -> None:
    data = np.load(DATA)
    n = int(data["n_samples"])
    assert n == 20544
    np.testing.assert_array_equal(data["k"], np.arange(200, n - 200, 10))
    assert data["q"].shape == data["qd"].shape == data["qdd"].shape == data["tau"].shape
    assert data["q"].shape == (len(data["k"]), 7)
    dt = np.diff(data["t"]) / 10  # about 1 kHz
    assert 0.0008 < np.median(dt) < 0.0012


def test_panda_inverse_dynamics_explains_the_real_robots_torques_as_well_as_gaz_model(
    panda,
) -> None:
    """RMS residual per joint at most 1.02x today's (:data:`RESIDUAL_TODAY`), under Gaz et al.'s."""
    assert np.all(RESIDUAL_TODAY < GAZ_RESIDUAL)
    residual = _residuals(panda)
    bound = RESIDUAL_BOUND
    assert np.all(residual <= bound), f"residual {residual.round(4)} N*m, bound {bound.round(4)}"


def test_the_friction_model_is_needed_and_has_the_right_sign() -> None:
    """Without Gaz et al.'s friction, or with its sign flipped, every joint misses the bound."""
    env = gym.make("Panda-v0", sigmoid_friction=False)
    try:
        env.reset(seed=0)
        without = _residuals(env.unwrapped)
    finally:
        env.close()
    bound = RESIDUAL_BOUND
    assert np.all(without > bound), without.round(4)
    assert without[6] > 3 * bound[6]  # the wrist's torques are mostly friction
    data = np.load(DATA)
    drive = np.array(
        [
            [
                p1 / (1 + math.exp(-p2 * (v + p3))) - p1 / (1 + math.exp(-p2 * p3))
                for v, (p1, p2, p3) in zip(qd, PANDA_FRICTION)
            ]
            for qd in data["qd"]
        ]
    )
    env = gym.make("Panda-v0")
    try:
        env.reset(seed=0)
        with_friction = np.array(
            [
                env.unwrapped.inverse_dynamics(q, qd, qdd)
                for q, qd, qdd in zip(data["q"], data["qd"], data["qdd"])
            ]
        )
    finally:
        env.close()
    flipped = with_friction - 2 * drive
    rms_flipped = np.sqrt(np.mean((data["tau"] - flipped) ** 2, axis=0))
    assert np.all(rms_flipped > bound), rms_flipped.round(4)


def test_panda_spec_is_the_datasheet() -> None:
    assert PANDA.torque_limit == (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
    assert PANDA.velocity_limits == (2.175,) * 4 + (2.61,) * 3
    np.testing.assert_array_equal([lo for lo, _ in PANDA.position_limits], GEN.LOWER)
    np.testing.assert_array_equal([hi for _, hi in PANDA.position_limits], GEN.UPPER)
    assert PANDA.control_hz == 1000.0 and PANDA.gravity_default
    assert PANDA.encoder_counts is None
    assert PANDA.sigmoid_friction == PANDA_FRICTION
