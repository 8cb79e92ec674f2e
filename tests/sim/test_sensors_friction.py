"""Encoder quantisation, tachometer ripple and Coulomb stick/slip."""

from __future__ import annotations

import math
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from smcspo_gym.envs.robots import PUMA560
from smcspo_gym.envs.sensors import Encoder, Tachometer

MakeEnv = Callable[..., gym.Env]
PUMA_G = np.abs(np.array(PUMA560.gear_ratio))


# ----------------------------------------------------------------------------- encoder
@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    counts=st.sampled_from([500, 1000, 4096, 5000]),
    q=arrays(np.float64, 3, elements=st.floats(-4.0, 4.0, allow_nan=False)),
)
def test_encoder_reading_is_the_nearest_count(counts: int, q: np.ndarray) -> None:
    encoder = Encoder(counts, np.array(PUMA560.gear_ratio))
    step = 2.0 * math.pi / (counts * PUMA_G)
    np.testing.assert_allclose(encoder.resolution, step, rtol=1e-15, atol=0)
    reading = encoder.read(q)
    n_counts = reading / step
    np.testing.assert_allclose(n_counts, np.round(n_counts), rtol=0, atol=1e-9)
    # Within half a count (plus the rounding of q / step itself).
    assert np.all(np.abs(reading - q) <= 0.5 * step * (1.0 + 1e-9))


def test_encoder_none_is_ideal() -> None:
    q = np.array([0.123456789, -2.5, 1e-9])
    reading = Encoder(None, np.array(PUMA560.gear_ratio)).read(q)
    assert np.array_equal(reading, q) and reading is not q


def test_puma_env_observes_quantised_positions(make_env: MakeEnv) -> None:
    """The default PUMA encoder: 5000 counts/rev on the motor, gears 62.6, 107.8, 53.7."""
    env = make_env("PUMA560-v0", gravity=False, coulomb_friction=False, episode_seconds=1.0)
    step = 2.0 * math.pi / (5000 * PUMA_G)
    np.testing.assert_allclose(PUMA_G, [62.6, 107.8, 53.7], rtol=0, atol=0.02)
    obs, info = env.reset(seed=0)
    readings, truths = [obs[:3]], [info["q"]]
    for _ in range(60):
        obs, _, _, _, info = env.step(np.array([2.0, -3.0, 0.5]))
        readings.append(obs[:3])
        truths.append(info["q"])
    readings, truths = np.array(readings), np.array(truths)
    assert np.max(np.abs(truths[-1] - truths[0])) > 50 * step.max()  # many counts crossed
    n_counts = readings / step
    np.testing.assert_allclose(n_counts, np.round(n_counts), rtol=0, atol=1e-9)
    assert np.all(np.abs(readings - truths) <= 0.5 * step * (1.0 + 1e-9))
    assert not np.array_equal(readings, truths)


@pytest.mark.parametrize("env_id", ["SCARA-v0", "PUMA560-v0"])
def test_ideal_encoder_is_exact(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id, encoder_counts=None, episode_seconds=0.1)
    obs, info = env.reset(seed=0)
    n = len(info["q"])
    assert np.array_equal(obs[:n], info["q"])
    for _ in range(20):
        obs, _, _, _, info = env.step(np.full(n, 1.0))
        assert np.array_equal(obs[:n], info["q"])


# ----------------------------------------------------------------------------- tachometer
@pytest.mark.parametrize("ripple", [0.05, 0.2])
def test_tachometer_ripple_bound_is_respected_and_nearly_reached(
    make_env: MakeEnv, ripple: float
) -> None:
    """``|qd_meas - qd| <= ripple |qd|``, and over an episode the bound is reached to 1 %."""
    env = make_env(
        "PUMA560-v0",
        velocity_sensor=True,
        tachometer_ripple=ripple,
        gravity=False,
        coulomb_friction=False,
        episode_seconds=0.5,
    )
    obs, info = env.reset(seed=3)
    ratios = []
    truncated = False
    while not truncated:
        obs, _, terminated, truncated, info = env.step(np.array([3.0, -4.0, 1.0]))
        assert not terminated
        qd, measured = info["qd"], obs[12:15]
        assert np.all(np.abs(measured - qd) <= ripple * np.abs(qd) * (1.0 + 1e-12))
        ratios.append(np.abs(measured - qd) / (ripple * np.abs(qd)))
    assert np.all(np.max(ratios, axis=0) >= 0.99)


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_the_default_tachometer_has_the_papers_5_percent_ripple(
    make_env: MakeEnv, env_id: str
) -> None:
    """The default env (no ripple option) under SMC: the tachometer error reaches 5 % of |qd|.

    The error is ``|qd| |0.05 sin(...)|``, so over 2 s of motion its ratio to ``|qd|`` comes
    within 1 % of 0.05 on every joint and never exceeds it (a 4 % default fails the first, a 6 %
    one the second).
    """
    from agents import SMC

    env = make_env(env_id, velocity_sensor=True)
    n = env.unwrapped.spec_robot.n_joints
    agent = SMC.from_env(env)
    obs, info = env.reset(seed=0)
    ratios = []
    for _ in range(round(2.0 / env.unwrapped.dt)):
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated)
        qd, measured = info["qd"], obs[4 * n :]
        moving = np.abs(qd) > 1e-6
        ratios.append(np.where(moving, np.abs(measured - qd) / np.where(moving, np.abs(qd), 1), 0))
    worst = np.max(ratios, axis=0)
    assert np.all(worst <= 0.05 * (1 + 1e-9)), worst
    assert np.all(worst >= 0.99 * 0.05), worst


def test_tachometer_phases_follow_the_seed() -> None:
    tach = Tachometer(0.05, np.array(PUMA560.gear_ratio), PUMA560.tachometer_segments)
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 0.5])
    readings = []
    for seed in (7, 7, 8):
        tach.reset(np.random.default_rng(seed))
        readings.append(tach.read(q, qd))
    assert np.array_equal(readings[0], readings[1])
    assert not np.array_equal(readings[0], readings[2])


# ----------------------------------------------------------------------------- Coulomb friction
def _at_rest(_t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A constant reference at q = 0: reset puts the arm there, exactly at rest.

    (The default eq. (57) reference has qd(0) = A w cos(-pi/2) = 3.3e-17 rad/s, not 0; see
    test_envs.py.)
    """
    return np.zeros(3), np.zeros(3), np.zeros(3)


def _puma_coulomb_env(make_env: MakeEnv, **kwargs: object) -> gym.Env:
    """PUMA at rest at q = 0 with gravity off, to isolate friction."""
    return make_env("PUMA560-v0", gravity=False, episode_seconds=1.0, trajectory=_at_rest, **kwargs)


def _hold(env: gym.Env, torque: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Reset, apply ``torque`` for ``steps`` control steps; return (q - q0, qd) at the end."""
    _, info = env.reset(seed=0)
    q0 = info["q"].copy()
    assert np.array_equal(info["qd"], np.zeros(3))
    for _ in range(steps):
        _, _, terminated, _, info = env.step(torque)
        assert not terminated
    return info["q"] - q0, info["qd"]


@pytest.mark.parametrize("direction", [0, 1], ids=["positive", "negative"])
def test_torque_below_breakaway_leaves_the_arm_exactly_at_rest(
    make_env: MakeEnv, direction: int
) -> None:
    env = _puma_coulomb_env(make_env)
    levels = env.unwrapped.coulomb[:, direction]
    dq, qd = _hold(env, 0.99 * levels, 60)
    assert np.array_equal(qd, np.zeros(3)) and np.array_equal(dq, np.zeros(3))


@pytest.mark.parametrize("direction", [0, 1], ids=["positive", "negative"])
def test_torque_below_breakaway_does_not_move_the_arm(make_env: MakeEnv, direction: int) -> None:
    """0.99 of the breakaway level on every joint for 0.1 s: no motion beyond rounding.

    1e-15 rad is ten orders of magnitude below an encoder count (1e-5 rad) and far below what a
    slipping joint does (about 1e-3 rad in the same time, next test); the exact-rest property is
    the test above.
    """
    env = _puma_coulomb_env(make_env)
    levels = env.unwrapped.coulomb[:, direction]
    dq, qd = _hold(env, 0.99 * levels, 60)
    np.testing.assert_allclose(qd, 0.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dq, 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("joint", [0, 1, 2])
@pytest.mark.parametrize("direction", [0, 1], ids=["positive", "negative"])
def test_torque_above_breakaway_moves_the_joint(
    make_env: MakeEnv, joint: int, direction: int
) -> None:
    env = _puma_coulomb_env(make_env)
    torque = np.zeros(3)
    torque[joint] = 1.05 * env.unwrapped.coulomb[joint, direction]
    dq, qd = _hold(env, torque, 60)
    sign = 1.0 if direction == 0 else -1.0
    assert sign * qd[joint] > 1e-3 and sign * dq[joint] > 1e-5


def test_catalogued_levels_are_corke_link_side() -> None:
    """|G| Tc, joints 1-3 (the toolbox's motor-side Tc, Corke's data, times the gear ratio |G|).

    +24.73/-27.24, +13.58/-7.65, +7.09/-5.64 N*m.
    """
    expected = [[24.73, -27.24], [13.58, -7.65], [7.09, -5.64]]
    np.testing.assert_allclose(PUMA560.coulomb, expected, rtol=0, atol=0.006)


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_breakaway_levels_are_asymmetric(make_env: MakeEnv, joint: int) -> None:
    """A torque between |Tc-| and Tc+ moves the joint in one direction only."""
    env = _puma_coulomb_env(make_env)
    hi, lo = env.unwrapped.coulomb[joint]
    magnitude = 0.5 * (hi + abs(lo))
    weak = 1 if hi > abs(lo) else -1  # the direction with the larger level holds
    motions = {}
    for sign in (1, -1):
        torque = np.zeros(3)
        torque[joint] = sign * magnitude
        dq, qd = _hold(env, torque, 60)
        motions[sign] = (dq[joint], qd[joint])
    moving = -weak
    assert moving * motions[moving][1] > 1e-3 and moving * motions[moving][0] > 1e-5
    np.testing.assert_allclose(motions[weak], 0.0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("levels", [3.0, [2.0, 4.0, 1.5]], ids=["number", "per-joint"])
def test_numeric_coulomb_levels_are_symmetric(make_env: MakeEnv, levels: object) -> None:
    env = _puma_coulomb_env(make_env, coulomb_friction=levels)
    level = np.broadcast_to(np.asarray(levels, float), (3,))
    np.testing.assert_array_equal(env.unwrapped.coulomb, np.stack([level, -level], axis=1))
    for sign in (1.0, -1.0):
        dq, qd = _hold(env, sign * 0.98 * level, 60)
        np.testing.assert_allclose(qd, 0.0, rtol=0, atol=1e-15)
        np.testing.assert_allclose(dq, 0.0, rtol=0, atol=1e-15)
        for joint in range(3):
            torque = np.zeros(3)
            torque[joint] = sign * 1.05 * level[joint]
            dq, qd = _hold(env, torque, 60)
            assert sign * qd[joint] > 1e-3 and sign * dq[joint] > 1e-5
