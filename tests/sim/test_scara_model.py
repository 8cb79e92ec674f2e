"""The SCARA plant against the paper's eq. (51), read as docs/paper.md says.

The analytic reference (``scara_eq51``, ``scara_bias`` in conftest.py) is written out from that
reading ("Reading the paper's equations"), independently of ``smcspo_gym.envs.nominal``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from smcspo_gym.envs.nominal import ScaraInertia
from smcspo_gym.envs.robots import SCARA
from smcspo_gym.sim.simulator import Simulator

ScaraModel = tuple[Callable[[np.ndarray], np.ndarray], Callable[..., np.ndarray]]

#: PyBullet and the analytic formulas are both double precision and the URDF holds the exact
#: values (0.3, 0.15, 5, 0.0375), so they agree to rounding; 1e-9 relative leaves a wide margin
#: over ~1e-15 and still catches any parameter or formula error.
RTOL = 1e-9
LIMITS = np.array([[-3.0, 3.0], [-2.6, 2.6]])  # assets/scara.urdf


def _configs(seed: int, n: int = 20) -> np.ndarray:
    return np.random.default_rng(seed).uniform(LIMITS[:, 0], LIMITS[:, 1], size=(n, 2))


def _assert_rel(actual: np.ndarray, desired: np.ndarray, rtol: float = RTOL) -> None:
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * np.max(np.abs(desired)))


@pytest.fixture
def sim(make_sim: Callable[..., Simulator]) -> Simulator:
    s = make_sim("SCARA", 10000.0, gravity=True)
    s.reset(np.zeros(2), np.zeros(2))
    return s


# ----------------------------------------------------------------------------- mass matrix
def test_check_point_of_eq51(sim: Simulator) -> None:
    """Eq. (51) at q = (0.3, 1.1) gives M = [[0.95412, 0.25206], [0.25206, 0.15]]."""
    q = np.array([0.3, 1.1])
    expected = np.array([[0.95412, 0.25206], [0.25206, 0.15]])
    # Printed to 5 decimals: half a unit of the last digit.
    np.testing.assert_allclose(ScaraInertia().inertia(q), expected, rtol=0, atol=5e-6)
    np.testing.assert_allclose(sim.mass_matrix(q), expected, rtol=0, atol=5e-6)


def test_nominal_model_is_eq51(scara_model: ScaraModel) -> None:
    eq51, _ = scara_model
    model = ScaraInertia()
    assert model.n_joints == 2
    for q in _configs(seed=10):
        np.testing.assert_allclose(model.inertia(q), eq51(q), rtol=1e-13, atol=0)


def test_simulator_mass_matrix_is_eq51(sim: Simulator, scara_model: ScaraModel) -> None:
    eq51, _ = scara_model
    for q in _configs(seed=11):
        _assert_rel(sim.mass_matrix(q), eq51(q))


# ----------------------------------------------------------------------------- bias torque
def test_bias_torque_is_the_consistent_coriolis_form(
    sim: Simulator, scara_model: ScaraModel
) -> None:
    """Eq. (51)'s consistent bias ``(-h (2 qd1 qd2 + qd2^2), h qd1^2)``, h = m2 l1 lg2 sin q2."""
    _, bias = scara_model
    rng = np.random.default_rng(12)
    for q in _configs(seed=12):
        qd = rng.uniform(-3.0, 3.0, size=2)
        _assert_rel(sim.bias_torque(q, qd), bias(q, qd))


def test_bias_torque_is_not_the_scan_form(sim: Simulator) -> None:
    """The scan's ``(qd2^2 + qd1 qd2)`` on joint 1 is not what a rigid body produces."""
    q, qd = np.array([0.2, 0.9]), np.array([1.0, 0.5])
    h = 0.225 * np.sin(q[1])
    scan_joint1 = -h * (qd[1] ** 2 + qd[0] * qd[1])
    assert abs(sim.bias_torque(q, qd)[0] - scan_joint1) > 0.1 * abs(scan_joint1)


# ----------------------------------------------------------------------------- gravity
def test_gravity_exerts_no_joint_torque(sim: Simulator) -> None:
    for q in _configs(seed=13):
        assert np.array_equal(sim.bias_torque(q, np.zeros(2)), np.zeros(2))


def test_gravity_has_no_effect_on_a_rollout(
    make_sim: Callable[..., Simulator], rollout: Callable[..., tuple[np.ndarray, np.ndarray]]
) -> None:
    t_eval = np.linspace(0.0, 0.2, 21)
    q0, qd0, tau = np.array([0.3, 1.1]), np.array([0.5, -0.7]), np.array([1.0, -0.5])
    runs = []
    for gravity in (True, False):
        s = make_sim("SCARA", 10000.0, gravity=gravity, viscous=True)
        runs.append(rollout(s, q0, qd0, tau, t_eval, 10000.0))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert np.max(np.abs(runs[0][0][-1] - q0)) > 0.05  # the arm did move


# ----------------------------------------------------------------------------- rollouts
ROLLOUT_CASES = {
    # (q0, qd0, tau): a quiet start, and a fast one where the Coriolis terms matter.
    "moderate": ([0.3, 1.1], [0.5, -0.7], [2.0, -0.8]),
    "fast": ([-0.5, 0.4], [3.0, 2.0], [8.0, 3.0]),
}


#: Tolerances of the extrapolated rollout, see ``test_open_loop_rollout_matches_eq51``.
Q_TOL = 1e-8  # rad
QD_TOL = 1e-7  # rad/s


@pytest.mark.parametrize("case", list(ROLLOUT_CASES))
def test_open_loop_rollout_matches_eq51(
    case: str,
    make_sim: Callable[..., Simulator],
    scara_reference: Callable[..., tuple[np.ndarray, np.ndarray]],
    rollout: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """Constant-torque rollouts, viscous 5.5 N*m*s, match eq. (51) integrated by DOP853.

    PyBullet's semi-implicit Euler is first order (the error ratio 10 -> 20 -> 40 kHz is checked
    to be within 10 % of 2), and its error has an expansion in powers of the step, so two levels
    of Richardson extrapolation over 10, 20 and 40 kHz leave a third-order residual (measured
    <= 1e-10 rad and <= 7.2e-9 rad/s on these runs; one level leaves up to 6e-6 rad/s in the
    first 27 ms viscous transient, M22 / b). That is compared with the reference to
    ``Q_TOL = 1e-8`` rad and ``QD_TOL = 1e-7`` rad/s, which resolves a relative model error of
    ~1e-8 over the 0.2-1.1 rad and 0.7-3 rad/s of these runs.
    """
    q0, qd0, tau = (np.array(v, dtype=float) for v in ROLLOUT_CASES[case])
    t_eval = np.linspace(0.0, 0.5, 51)
    q_ref, qd_ref = scara_reference(q0, qd0, tau, t_eval, viscous=5.5)
    assert np.all(q_ref > LIMITS[:, 0] + 0.05) and np.all(q_ref < LIMITS[:, 1] - 0.05)
    assert np.max(np.abs(q_ref[-1] - q0)) > 0.1  # a real motion

    rates = (10000.0, 20000.0, 40000.0)
    runs = [
        rollout(make_sim("SCARA", hz, gravity=True, viscous=True), q0, qd0, tau, t_eval, hz)
        for hz in rates
    ]
    errors = [np.max(np.abs(q - q_ref)) for q, _ in runs]
    for coarse, fine in zip(errors, errors[1:]):
        assert 1.8 <= coarse / fine <= 2.2, errors
    (q1, qd1), (q2, qd2), (q3, qd3) = runs
    # One level: 2 y(h/2) - y(h); two levels: (4 R(h/2) - R(h)) / 3.
    q_rich = (4.0 * (2.0 * q3 - q2) - (2.0 * q2 - q1)) / 3.0
    qd_rich = (4.0 * (2.0 * qd3 - qd2) - (2.0 * qd2 - qd1)) / 3.0
    np.testing.assert_allclose(q_rich, q_ref, rtol=0, atol=Q_TOL)
    np.testing.assert_allclose(qd_rich, qd_ref, rtol=0, atol=QD_TOL)


def test_viscous_coefficient_is_the_papers() -> None:
    np.testing.assert_array_equal(SCARA.viscous, [5.5, 5.5])
    np.testing.assert_array_equal(SCARA.reflected_inertia, [0.0, 0.0])


# ----------------------------------------------------------------------------- payload
def test_payload_is_a_point_mass_at_the_tip(
    make_sim: Callable[..., Simulator], scara_model: ScaraModel
) -> None:
    """``payload_kg = m`` at the tip (l1 + l2 from joint 1) adds ``m J^T J`` to eq. (51)."""
    eq51, _ = scara_model
    m, l1, l2 = 1.5, 0.3, 0.3
    s = make_sim("SCARA", 10000.0, payload_kg=m)
    s.reset(np.zeros(2), np.zeros(2))
    for q in _configs(seed=14):
        c2 = np.cos(q[1])
        added = m * np.array(
            [
                [l1**2 + l2**2 + 2 * l1 * l2 * c2, l2**2 + l1 * l2 * c2],
                [l2**2 + l1 * l2 * c2, l2**2],
            ]
        )
        _assert_rel(s.mass_matrix(q), eq51(q) + added)
