"""The PUMA 560 plant against the independent reference, roboticstoolbox-python's ``Puma560``.

The plant has the wrist (joints 4-6) fixed at 0, so every toolbox quantity is taken at
``[q, 0, 0, 0]`` and the 3x3 / first-3 block is compared: the upper-left block of the 6-DOF mass
matrix is exactly the inertia of joints 1-3 with the wrist locked.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from smcspo_gym.envs.robots import PUMA560
from smcspo_gym.sim.simulator import Simulator

rtb = pytest.importorskip("roboticstoolbox")

WRIST = np.zeros(3)
N_CONFIGS = 20
#: Relative tolerance of the static comparisons (the issue's 1e-6), applied to each matrix or
#: vector as a whole: ``atol = 1e-6 * max|reference|``, so entries that are ~0 compare sensibly.
STATIC_RTOL = 1e-6


def _q6(q: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(q, float), WRIST])


def _random_configs(seed: int) -> np.ndarray:
    """``N_CONFIGS`` joint-1..3 configurations drawn uniformly inside the toolbox's qlim."""
    qlim = np.array([link.qlim for link in rtb.models.DH.Puma560().links[:3]])
    rng = np.random.default_rng(seed)
    return rng.uniform(qlim[:, 0], qlim[:, 1], size=(N_CONFIGS, 3))


def _assert_rel(actual: np.ndarray, desired: np.ndarray, rtol: float = STATIC_RTOL) -> None:
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * np.max(np.abs(desired)))


# ----------------------------------------------------------------------------- (a) drive data
def test_drive_data_equals_toolbox() -> None:
    links = rtb.models.DH.Puma560().links[:3]
    np.testing.assert_allclose(PUMA560.gear_ratio, [link.G for link in links], rtol=1e-15, atol=0)
    np.testing.assert_allclose(
        PUMA560.rotor_inertia, [link.Jm for link in links], rtol=1e-15, atol=0
    )
    np.testing.assert_allclose(
        PUMA560.viscous_motor, [link.B for link in links], rtol=1e-15, atol=0
    )
    # Tc is ordered (for qd > 0, for qd < 0) in both.
    np.testing.assert_allclose(
        PUMA560.coulomb_motor, [np.asarray(link.Tc, float) for link in links], rtol=1e-15, atol=0
    )


def test_link_side_friction_equals_toolbox_friction() -> None:
    """The spec's link-side levels reproduce the toolbox's ``friction(qd)`` in both directions.

    This pins down the ordering of Tc (as ``Link.py``'s setter reads it, [qd > 0, qd < 0]: the
    "[-,+]" comment in Puma560.py is wrong) and the G^2 / |G| scaling.
    """
    robot = rtb.models.DH.Puma560()
    for qd in (np.array([0.7, 1.3, 0.2]), np.array([-0.7, -1.3, -0.2])):
        expected = robot.friction(_q6(qd))[:3]
        column = 0 if qd[0] > 0 else 1
        ours = -(PUMA560.viscous * qd + PUMA560.coulomb[:, column])
        np.testing.assert_allclose(ours, expected, rtol=1e-12, atol=0)
    armature = [link.Jm * link.G**2 for link in robot.links[:3]]
    np.testing.assert_allclose(PUMA560.reflected_inertia, armature, rtol=1e-12, atol=0)


def test_urdf_limits_equal_toolbox_qlim(make_sim: Callable[..., Simulator]) -> None:
    sim = make_sim("PUMA560", 6000.0)
    sim.reset(np.zeros(3), np.zeros(3))
    qlim = np.array([link.qlim for link in rtb.models.DH.Puma560().links[:3]])
    # The URDF prints 12 significant digits: a relative rounding of at most 5e-12.
    np.testing.assert_allclose(sim.lower, qlim[:, 0], rtol=1e-11, atol=0)
    np.testing.assert_allclose(sim.upper, qlim[:, 1], rtol=1e-11, atol=0)


# ----------------------------------------------------------------------------- (b) static model
@pytest.fixture(scope="module")
def rigid_toolbox(puma_toolbox: Callable[..., Any]) -> Any:
    """The toolbox PUMA without rotor inertia and friction: PyBullet's rigid-body model."""
    return puma_toolbox(gravity=True, viscous=False, coulomb=False, armature=False)


@pytest.fixture
def rigid_sim(make_sim: Callable[..., Simulator]) -> Simulator:
    sim = make_sim("PUMA560", 6000.0, gravity=True)
    sim.reset(np.zeros(3), np.zeros(3))
    return sim


def test_rigid_toolbox_has_no_motor_inertia(rigid_toolbox: Any) -> None:
    """The copy really drops Jm: the toolbox's diagonal without Jm at q = (0, 0.34, 0.34)."""
    diag = np.diag(rigid_toolbox.inertia(_q6([0.0, 0.34, 0.34])))[:3]
    np.testing.assert_allclose(diag, [2.6489, 1.8730, 0.3618], rtol=0, atol=5e-5)


def test_reference_point(rigid_sim: Simulator) -> None:
    """The toolbox's values at q = (0, 0.34, 0.34), wrist at 0: M with Jm, the gravity torque."""
    q = np.array([0.0, 0.34, 0.34])
    m = rigid_sim.mass_matrix(q) + np.diag(PUMA560.reflected_inertia)
    expected = [[3.4329, -0.3630, -0.1104], [-0.3630, 4.1978, 0.2433], [-0.1104, 0.2433, 0.9387]]
    np.testing.assert_allclose(m, expected, rtol=0, atol=5e-5)  # 4 decimals printed
    g = rigid_sim.bias_torque(q, np.zeros(3))
    np.testing.assert_allclose(g, [0.0, 29.4393, -5.3223], rtol=0, atol=5e-5)


def test_mass_matrix_matches_toolbox(rigid_sim: Simulator, rigid_toolbox: Any) -> None:
    for q in _random_configs(seed=1):
        expected = rigid_toolbox.inertia(_q6(q))[:3, :3]
        _assert_rel(rigid_sim.mass_matrix(q), expected)


def test_gravity_torque_matches_toolbox(rigid_sim: Simulator, rigid_toolbox: Any) -> None:
    for q in _random_configs(seed=2):
        expected = rigid_toolbox.gravload(_q6(q))[:3]
        _assert_rel(rigid_sim.bias_torque(q, np.zeros(3)), expected)


def test_coriolis_torque_matches_toolbox(rigid_sim: Simulator, rigid_toolbox: Any) -> None:
    rng = np.random.default_rng(3)
    for q in _random_configs(seed=3):
        qd = rng.uniform(-2.0, 2.0, size=3)
        ours = rigid_sim.bias_torque(q, qd) - rigid_sim.bias_torque(q, np.zeros(3))
        expected = (rigid_toolbox.coriolis(_q6(q), _q6(qd)) @ _q6(qd))[:3]
        _assert_rel(ours, expected)


# ----------------------------------------------------------------------------- (c) rollouts
#: A non-trivial start, away from the limits; torques chosen (below) so that the reference stays
#: inside the joint limits for the whole run (PyBullet enforces URDF limits).
Q0 = np.array([0.3, 0.5, -1.0])
QD0 = np.array([0.4, -0.3, 0.5])
T_END = 0.5
T_EVAL = np.linspace(0.0, T_END, 51)
RATES = (6000.0, 12000.0)
#: Tolerances of the Richardson-extrapolated rollout, see ``test_open_loop_rollout``.
Q_TOL = 1e-6  # rad
QD_TOL = 1e-5  # rad/s

ROLLOUT_CASES: dict[str, dict[str, Any]] = {
    # effects switched on, and the torque as (gravity-compensation factor, extra torque)
    "gravity": dict(effects=dict(gravity=True), comp=1.0, extra=[3.0, -2.0, -0.5]),
    "viscous": dict(effects=dict(viscous=True), comp=0.0, extra=[3.0, -4.0, 1.5]),
    "armature": dict(effects=dict(armature=True), comp=0.0, extra=[3.0, -4.0, 1.5]),
    # Coulomb: each torque beats the level in the direction of the joint's initial motion, so no
    # joint ever reverses (checked below) and the smooth ODE is valid.
    "coulomb": dict(effects=dict(coulomb=True), comp=0.0, extra=[30.0, -10.0, 8.0]),
    "all": dict(
        effects=dict(gravity=True, viscous=True, coulomb=True, armature=True),
        comp=1.0,
        extra=[35.0, -17.0, 10.0],
    ),
}


@pytest.mark.parametrize("case", list(ROLLOUT_CASES))
def test_open_loop_rollout(
    case: str,
    make_sim: Callable[..., Simulator],
    puma_toolbox: Callable[..., Any],
    puma_reference: Callable[..., tuple[np.ndarray, np.ndarray]],
    rollout: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """Constant-torque rollouts match the toolbox's forward dynamics (DOP853).

    PyBullet's semi-implicit Euler is first-order, so a single rate cannot test the model to
    better than its integration error (~4e-5 rad at 12 kHz over 0.5 s here). The test therefore
    (1) checks that the error halves when the rate doubles (first order, 6 -> 12 kHz: ratio within
    10 % of 2), which is what makes Richardson extrapolation ``2 y(12k) - y(6k)`` valid, and then
    (2) compares the extrapolation, whose residual is second order (measured <= 3e-8 rad and
    <= 3e-7 rad/s on these runs), with the reference to ``Q_TOL = 1e-6`` rad and
    ``QD_TOL = 1e-5`` rad/s. Over 0.5 rad of motion and ~2 rad/s of velocity change, a relative
    error of ~2e-6 in any model term would exceed these: the same resolution as the static 1e-6.
    """
    spec = ROLLOUT_CASES[case]
    effects = {"gravity": False, "viscous": False, "coulomb": False, "armature": False}
    effects.update(spec["effects"])
    rigid = puma_toolbox(gravity=True, viscous=False, coulomb=False, armature=False)
    gravity0 = rigid.gravload(_q6(Q0))[:3]
    tau = spec["comp"] * gravity0 + np.array(spec["extra"])
    q_ref, qd_ref = puma_reference(Q0, QD0, tau, T_EVAL, **effects)

    # Preconditions of a valid comparison.
    qlim = np.array([link.qlim for link in rtb.models.DH.Puma560().links[:3]])
    assert np.all(q_ref > qlim[:, 0] + 0.05) and np.all(q_ref < qlim[:, 1] - 0.05)
    if effects["coulomb"]:
        assert np.all(np.sign(qd_ref) == np.sign(QD0)), "a joint reversed: Coulomb ODE invalid"
        assert np.min(np.abs(qd_ref)) > 0.1

    results = {}
    for hz in RATES:
        sim = make_sim("PUMA560", hz, **effects)
        results[hz] = rollout(sim, Q0, QD0, tau, T_EVAL, hz)
    coarse, fine = (results[hz] for hz in RATES)
    err_coarse = np.max(np.abs(coarse[0] - q_ref))
    err_fine = np.max(np.abs(fine[0] - q_ref))
    assert 1.8 <= err_coarse / err_fine <= 2.2, (err_coarse, err_fine)

    q_rich = 2.0 * fine[0] - coarse[0]
    qd_rich = 2.0 * fine[1] - coarse[1]
    np.testing.assert_allclose(q_rich, q_ref, rtol=0, atol=Q_TOL)
    np.testing.assert_allclose(qd_rich, qd_ref, rtol=0, atol=QD_TOL)


# ----------------------------------------------------------------------------- (d) payload
PAYLOAD_KG = 2.5


@pytest.fixture
def payload_sims(make_sim: Callable[..., Simulator]) -> tuple[Simulator, Simulator]:
    bare = make_sim("PUMA560", 6000.0, gravity=True)
    loaded = make_sim("PUMA560", 6000.0, gravity=True, payload_kg=PAYLOAD_KG)
    bare.reset(np.zeros(3), np.zeros(3))
    loaded.reset(np.zeros(3), np.zeros(3))
    return bare, loaded


def _wrist_centre_jacobian(robot: Any, q: np.ndarray) -> np.ndarray:
    """Translational Jacobian of the wrist centre, the frame-4 origin of the 6-DOF model.

    Frames 4, 5 and 6 share their origin (a4 = a5 = a6 = d5 = d6 = 0, no tool), so the toolbox's
    end-effector Jacobian is the wrist centre's; the frame check makes that explicit.
    """
    q6 = _q6(q)
    np.testing.assert_allclose(robot.fkine_all(q6)[4].t, robot.fkine(q6).t, rtol=0, atol=1e-12)
    return robot.jacob0(q6)[:3, :3]


def test_payload_gravity_torque(payload_sims: tuple[Simulator, Simulator]) -> None:
    """Payload ``m`` adds ``J_v(q)^T m g`` to the gravity torque (wrist-centre Jacobian)."""
    bare, loaded = payload_sims
    robot = rtb.models.DH.Puma560()
    g = float(np.linalg.norm(robot.gravity))
    for q in _random_configs(seed=4):
        jv = _wrist_centre_jacobian(robot, q)
        d_gravity = loaded.bias_torque(q, np.zeros(3)) - bare.bias_torque(q, np.zeros(3))
        _assert_rel(d_gravity, jv.T @ np.array([0.0, 0.0, PAYLOAD_KG * g]))


def test_payload_is_a_point_mass(payload_sims: tuple[Simulator, Simulator]) -> None:
    """A point mass ``m`` at the wrist centre adds exactly ``m J_v^T J_v`` to the mass matrix."""
    bare, loaded = payload_sims
    robot = rtb.models.DH.Puma560()
    for q in _random_configs(seed=5):
        jv = _wrist_centre_jacobian(robot, q)
        _assert_rel(loaded.mass_matrix(q) - bare.mass_matrix(q), PAYLOAD_KG * jv.T @ jv)
