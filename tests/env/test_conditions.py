"""The plant and sensor conditions: actuator lag, measurement delay, encoder noise, mass scale.

Each option is checked against physics or statistics, not only for running:

- ``actuator_time_constant``: the lag state's step response is the analytic exponential
  ``tau (1 - exp(-t/T))``, and the arm's velocity from rest follows the integral of it,
  ``qd(t) / qd_no_lag(t) = (t - T (1 - exp(-t/T))) / t``, in both substep loops.
- ``measurement_delay``: the observation at step k is the undelayed one of step k - d, to the bit.
- ``encoder_noise``: the reading error in counts has the standard deviation
  ``sqrt(sigma^2 + 1/12)`` (Gaussian noise plus the rounding's uniform error), zero mean and no
  correlation from step to step, within bounds set by the sample size; and it is seeded.
- ``mass_scale``: PyBullet's mass matrix scales by the factor, and the perturbation ``Psi`` of
  eq. (2) changes by ``(1 - 1/s)`` times the nominal acceleration.

Every default reproduces the unconditioned env to the bit, and every bad value is refused.
"""

from __future__ import annotations

import math
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym.sim.simulator as sim_module
from smcspo_gym.cli.set_options import parse_set_options
from smcspo_gym.envs.options import OPTIONS, EnvOptions
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.sim.simulator import Simulator

NEW = ("actuator_time_constant", "measurement_delay", "encoder_noise", "mass_scale")
LOOPS = [pytest.param(True, marks=pytest.mark.skipif(sim_module._substeps is None, reason="no C"))]
LOOPS.append(False)


def _rollout(env_id: str, steps: int, seed: int = 3, **options: Any) -> list[Any]:
    """Observations and infos of a fixed sinusoidal torque run (no controller)."""
    env = gym.make(env_id, **options)
    try:
        obs, info = env.reset(seed=seed)
        out = [(obs.tolist(), info["q"].tolist())]
        n = env.action_space.shape[0]
        for k in range(steps):
            action = 2.0 * np.sin(0.05 * k + np.arange(n))
            obs, _, terminated, _, info = env.step(action)
            assert not terminated
            out.append((obs.tolist(), info["q"].tolist(), info["perturbation"].tolist()))
        return out
    finally:
        env.close()


# ------------------------------------------------------------------------- options and defaults
def test_the_new_options_are_in_the_table_fixed_at_reset_and_settable_from_the_cli() -> None:
    for name in NEW:
        assert name in OPTIONS and OPTIONS[name].cli and not OPTIONS[name].reset
    parsed = parse_set_options(
        ["actuator_time_constant=1e-3", "measurement_delay=2", "encoder_noise=0.5", "mass_scale=2"]
    )
    assert parsed == {
        "actuator_time_constant": 1e-3,
        "measurement_delay": 2,
        "encoder_noise": 0.5,
        "mass_scale": 2,
    }
    opts = EnvOptions.create(ROBOTS["PUMA560"], **parsed)
    assert EnvOptions.create(ROBOTS["PUMA560"], **opts.as_kwargs()) == opts


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_the_defaults_given_explicitly_reproduce_the_env_to_the_bit(env_id: str) -> None:
    explicit = {"actuator_time_constant": 0.0, "measurement_delay": 0, "mass_scale": 1.0}
    explicit["encoder_noise"] = 0.0
    assert _rollout(env_id, 60) == _rollout(env_id, 60, **explicit)


@pytest.mark.parametrize(
    ("options", "error", "match"),
    [
        ({"actuator_time_constant": -1e-3}, ValueError, "actuator_time_constant must be a finite"),
        ({"actuator_time_constant": math.inf}, ValueError, "actuator_time_constant"),
        ({"actuator_time_constant": "1e-3"}, TypeError, "actuator_time_constant must be a num"),
        ({"measurement_delay": -1}, ValueError, "measurement_delay must be an int >= 0"),
        ({"measurement_delay": 1.5}, TypeError, "measurement_delay must be a whole number"),
        ({"measurement_delay": 1.0}, TypeError, "measurement_delay must be a whole number"),
        ({"measurement_delay": True}, TypeError, "measurement_delay must be a whole number"),
        ({"encoder_noise": -0.1}, ValueError, "encoder_noise must be a finite number >= 0"),
        ({"encoder_noise": math.nan}, ValueError, "encoder_noise"),
        ({"mass_scale": 0.0}, ValueError, "mass_scale must be a positive finite"),
        ({"mass_scale": -2.0}, ValueError, "mass_scale must be a positive finite"),
        ({"mass_scale": math.inf}, ValueError, "mass_scale"),
        ({"mass_scale": "2"}, TypeError, "mass_scale must be a number"),
    ],
)
def test_an_out_of_range_condition_is_refused_naming_it(
    options: dict[str, Any], error: type, match: str
) -> None:
    with pytest.raises(error, match=match):
        gym.make("PUMA560-v0", **options)


def test_encoder_noise_on_an_ideal_encoder_is_refused_saying_why() -> None:
    with pytest.raises(ValueError, match="encoder_noise .* needs an encoder: set encoder_counts"):
        gym.make("SCARA-v0", encoder_noise=0.5)  # SCARA's default: ideal positions
    gym.make("SCARA-v0", encoder_noise=0.5, encoder_counts=4096).close()


@pytest.mark.parametrize("name", NEW)
def test_no_new_condition_may_change_at_reset(name: str) -> None:
    env = gym.make("SCARA-v0")
    try:
        with pytest.raises(ValueError, match="unknown reset option"):
            env.reset(options={name: 1})
    finally:
        env.close()


def test_a_pickled_env_keeps_its_conditions() -> None:
    options = {"actuator_time_constant": 2e-3, "measurement_delay": 3, "mass_scale": 1.5}
    env = gym.make("PUMA560-v0", encoder_noise=0.7, **options)
    try:
        copy = pickle.loads(pickle.dumps(env.unwrapped))
        try:
            for name, value in {**options, "encoder_noise": 0.7}.items():
                assert getattr(copy.options, name) == value
            assert copy.sim.actuator_time_constant == 2e-3 and copy.sim.mass_scale == 1.5
        finally:
            copy.close()
    finally:
        env.close()


# ------------------------------------------------------------------------------ actuator lag
@pytest.mark.parametrize("native", LOOPS)
def test_the_lagged_torque_step_response_is_the_analytic_exponential(native: bool) -> None:
    spec, hz, tc = ROBOTS["PUMA560"], 6000, 1e-3  # the paper's PUMA: about 1 ms
    sim = Simulator(
        spec, physics_hz=hz, gravity=False, viscous=None, coulomb=None, armature=None,
        payload_kg=0.0, actuator_time_constant=tc, native=native,
    )  # fmt: skip
    try:
        sim.reset(np.array([0.1, 0.3, -0.2]), np.zeros(3))
        assert sim.actuator_torque == [0.0, 0.0, 0.0]  # the lag starts at 0 at reset
        tau = np.array([1.0, -2.0, 0.5])
        for k in range(1, 61):  # 10 ms, ten time constants, one physics step at a time
            sim.step(tau.tolist(), 1)
            expected = tau * (1.0 - math.exp(-k / hz / tc))
            np.testing.assert_allclose(sim.actuator_torque, expected, rtol=1e-12, atol=1e-15)
        sim.step(tau.tolist(), 10)  # a control step of ten substeps continues the same curve
        np.testing.assert_allclose(sim.actuator_torque, tau * -math.expm1(-70 / hz / tc), 1e-12)
        sim.reset(np.array([0.1, 0.3, -0.2]), np.zeros(3))
        assert sim.actuator_torque == [0.0, 0.0, 0.0]  # and again after the next reset
    finally:
        sim.close()


@pytest.mark.parametrize("native", LOOPS)
def test_the_arm_accelerates_by_the_integral_of_the_lagged_torque(native: bool) -> None:
    """From rest, without gravity or friction: ``qd = M^-1 integral(tau_a)`` to first order.

    The lag's torque over each physics step is the exact mean of the exponential, so the ratio
    to the unlagged velocity is ``(t - T (1 - exp(-t/T))) / t`` up to the change of ``M(q)`` and
    the velocity terms over 5 ms (measured 5.5e-6).
    """
    spec, hz, tc = ROBOTS["PUMA560"], 6000, 1e-3
    velocity = {}
    for lag in (0.0, tc):
        sim = Simulator(
            spec, physics_hz=hz, gravity=False, viscous=None, coulomb=None, armature=None,
            payload_kg=0.0, actuator_time_constant=lag, native=native,
        )  # fmt: skip
        try:
            sim.reset(np.array([0.1, 0.3, -0.2]), np.zeros(3))
            velocity[lag] = np.array([sim.step([1.0, 2.0, 0.5], 1)[1] for _ in range(30)])
        finally:
            sim.close()
    t = np.arange(1, 31) / hz
    predicted = (t - tc * (1.0 - np.exp(-t / tc))) / t
    np.testing.assert_allclose(velocity[tc] / velocity[0.0], predicted[:, None] * [1, 1, 1], 1e-4)
    assert predicted[0] < 0.1  # the first step is strongly lagged: the test has something to see


def test_info_torque_is_the_command_and_the_lag_changes_the_perturbation() -> None:
    base, lagged = _rollout("SCARA-v0", 40), _rollout("SCARA-v0", 40, actuator_time_constant=5e-3)
    assert base[0] == lagged[0]  # the same reset
    psi_base = np.array([row[2] for row in base[1:]])
    psi_lag = np.array([row[2] for row in lagged[1:]])
    # The nominal model sees the command, the arm the lagged torque: the difference shows in Psi.
    assert np.max(np.abs(psi_lag - psi_base)) > 1.0  # rad/s^2
    env = gym.make("SCARA-v0", actuator_time_constant=5e-3)
    try:
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([10.0, -10.0]))
        assert info["torque"].tolist() == [10.0, -10.0]
        lag = env.unwrapped.sim.actuator_torque
        np.testing.assert_allclose(lag, [10.0 * -math.expm1(-0.2), -10.0 * -math.expm1(-0.2)])
    finally:
        env.close()


# ------------------------------------------------------------------------ measurement delay
@pytest.mark.parametrize("delay", [1, 3])
@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_the_delayed_reading_is_exactly_the_reading_of_d_steps_before(
    env_id: str, delay: int
) -> None:
    """Observation k equals the undelayed one of step max(k - d, 0); the reference is not delayed.

    With the tachometer on, its reading is delayed with the encoder's.
    """
    steps = 40
    for tachometer in (False, True):
        now = _rollout(env_id, steps, velocity_sensor=tachometer)
        late = _rollout(env_id, steps, velocity_sensor=tachometer, measurement_delay=delay)
        n = len(now[0][1])
        measured = [*range(n), *range(4 * n, 5 * n if tachometer else 4 * n)]
        for k in range(steps + 1):
            obs_late, obs_then, obs_now = late[k][0], now[max(k - delay, 0)][0], now[k][0]
            assert [obs_late[i] for i in measured] == [obs_then[i] for i in measured]
            assert obs_late[n : 4 * n] == obs_now[n : 4 * n]  # the reference: not delayed
            assert late[k][1] == now[k][1]  # the plant is untouched
        assert now[delay + 5][0][:n] != now[5][0][:n]  # the readings do change over d steps


# ---------------------------------------------------------------------------- encoder noise
def test_encoder_noise_has_the_stated_statistics_in_counts() -> None:
    """Reading minus truth, in counts: std ``sqrt(sigma^2 + 1/12)`` (Sheppard), mean 0, white.

    For Gaussian noise of sigma >= 1 count the rounding adds a uniform error of variance 1/12,
    independent of it, whatever the position (the deviation is below exp(-2 pi^2 sigma^2)). With
    N samples per joint, the sample std has a standard error of std / sqrt(2 N): the bound is 5
    of those; the mean and the lag-1 correlation are within 5 standard errors of 0.
    """
    sigma, counts, steps = 1.5, 5000, 2000
    env = gym.make("SCARA-v0", encoder_noise=sigma, encoder_counts=counts)
    try:
        resolution = 2 * math.pi / (counts * np.abs(np.array(ROBOTS["SCARA"].gear_ratio)))
        obs, info = env.reset(seed=0)
        errors = [(obs[:2] - info["q"]) / resolution]
        for _ in range(steps - 1):  # no torque: viscous friction brings the arm to rest
            obs, _, terminated, _, info = env.step(np.zeros(2))
            assert not terminated
            errors.append((obs[:2] - info["q"]) / resolution)
    finally:
        env.close()
    e = np.array(errors)
    expected = math.sqrt(sigma**2 + 1 / 12)
    n = len(e)
    np.testing.assert_allclose(e.std(axis=0), expected, atol=5 * expected / math.sqrt(2 * n))
    assert np.all(np.abs(e.mean(axis=0)) < 5 * expected / math.sqrt(n))
    for j in range(2):
        corr = np.corrcoef(e[1:, j], e[:-1, j])[0, 1]
        assert abs(corr) < 5 / math.sqrt(n)


def test_encoder_noise_is_seeded_by_reset() -> None:
    options = {"encoder_noise": 2.0, "encoder_counts": 2000}
    a = _rollout("SCARA-v0", 30, seed=5, **options)
    b = _rollout("SCARA-v0", 30, seed=5, **options)
    c = _rollout("SCARA-v0", 30, seed=6, **options)
    clean = _rollout("SCARA-v0", 30, seed=5, encoder_counts=2000)
    assert a == b
    assert [row[0][:2] for row in a] != [row[0][:2] for row in c]
    assert [row[0][:2] for row in a] != [row[0][:2] for row in clean]
    assert [row[1] for row in a] == [row[1] for row in clean]  # noise reaches no physics


# ------------------------------------------------------------------------------- mass scale
@pytest.mark.parametrize("payload", [0.0, 1.5])
@pytest.mark.parametrize("robot", ["PUMA560", "SCARA"])
def test_mass_scale_scales_the_rigid_body_mass_matrix(robot: str, payload: float) -> None:
    """``M_s(q) = s M_1(q) + (1 - s) M_payload(q)``: every link scaled, the payload not.

    The PUMA's restored inertias (``restore_inertia``) are scaled with the rest; the rotor
    inertia is drive data, outside PyBullet's mass matrix, and unscaled.
    """
    spec, scale = ROBOTS[robot], 1.7
    q = np.array([0.3, -0.5, 0.4][: spec.n_joints])

    def matrix(s: float, kg: float) -> np.ndarray:
        sim = Simulator(
            spec, physics_hz=1000, gravity=False, viscous=None, coulomb=None,
            armature=spec.reflected_inertia, payload_kg=kg, mass_scale=s,
        )  # fmt: skip
        try:
            sim.reset(q, np.zeros_like(q))
            assert sim.armature is None or np.all(sim.armature == spec.reflected_inertia)
            return sim.mass_matrix(q)
        finally:
            sim.close()

    base, scaled = matrix(1.0, payload), matrix(scale, payload)
    payload_part = base - matrix(1.0, 0.0)  # the point mass's share of M
    np.testing.assert_allclose(scaled, scale * (base - payload_part) + payload_part, rtol=1e-12)
    if payload:
        assert np.max(np.abs(payload_part)) > 1e-3


def test_mass_scale_changes_the_perturbation_by_the_nominal_acceleration() -> None:
    """SCARA, no friction, one control step from the start: ``Psi_1 - Psi_s = (1 - 1/s) I^-1 u``.

    The true acceleration is ``(s M)^-1 u`` minus the same velocity terms; the nominal model's is
    ``I^-1 u`` with ``I`` eq. (51), which the plant matches at ``s = 1``.
    """
    scale, u = 2.0, np.array([4.0, -1.5])
    psi = {}
    for s in (1.0, scale):
        env = gym.make("SCARA-v0", viscous_friction=False, mass_scale=s)
        try:
            env.reset(seed=0)
            _, _, _, _, info = env.step(u)
            psi[s] = info["perturbation"]
            base = env.unwrapped
            nominal = np.linalg.solve(base.nominal_model.inertia(info["q"]), u)
        finally:
            env.close()
    np.testing.assert_allclose(psi[1.0] - psi[scale], (1 - 1 / scale) * nominal, rtol=2e-3)
    assert np.all(np.abs(psi[1.0]) < 0.01 * np.abs(nominal))  # the model matches at s = 1


def test_a_measurement_delay_helps_smc_only_through_the_lead_of_the_stale_reading() -> None:
    """SMC on measured velocity tracks better with a delay (docs/conditions.md), and why.

    Its error is mostly a lag proportional to the reference velocity; a delay of ``d`` samples
    against the undelayed reference shifts that lag by ``d dt`` (the fit ``e1 = c qd_ref1``
    moves by ``d dt``), and delaying the reference as much as the reading removes the gain.
    """
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parents[2] / "scripts"))
    try:
        from measurement_delay_lead import episode, lag_fit, summarise
    finally:
        sys.path.pop(0)

    seconds, d, dt = 2.0, 4, 1.0 / 600.0
    rms = {}
    fits = {}
    for key, delay, matched in (("none", 0, False), ("delay", d, False), ("matched", d, True)):
        trace = episode("smc", delay, seconds, matched)
        rms[key] = float(summarise([trace], 1.0).rms_error[0])
        fits[key] = lag_fit(trace)
    c0, share0 = fits["none"]
    assert c0 < 0 and share0 > 0.5  # a lag: the arm behind the reference, most of the error
    assert rms["delay"] < 0.8 * rms["none"]  # the delay "helps" ...
    assert fits["delay"][0] - c0 == pytest.approx(d * dt, rel=0.05)  # ... by d dt of lead
    assert rms["matched"] == pytest.approx(rms["none"], rel=0.01)  # no lead: no help
