"""``env.unwrapped.inverse_dynamics`` against the forward dynamics that the physics runs.

One physics step of PyBullet is semi-implicit Euler, ``qd+ = qd + h qdd(q, qd, tau)``, with
every drive term evaluated at the state the step starts from; so the acceleration a step gives
with the torque ``inverse_dynamics(q, qd, qdd)`` is ``qdd`` up to floating-point rounding only.
The tolerance, 1e-8 rad/s^2 on accelerations of order 1 to 10, allows for the rounding of the
mass-matrix inverse (condition numbers up to about 1e4 here) times ``(qd+ - qd) / h`` with
``h = 1e-4`` s (one ulp of qd ~ 1e-16 becomes 1e-12 rad/s^2): it is about 1e4 times what is
measured (~1e-12) and a million times smaller than any one drive term left out (a viscous
torque of 0.01 N*m on the lightest link gives about 10 rad/s^2).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet_data
import pytest

import smcspo_gym  # noqa: F401 - registers the ids
from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.envs.tracking import ArmTrackingEnv

KUKA = str(Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")
TOLERANCE = 1e-8  # rad/s^2, see the module docstring


def _kuka(**fields: object) -> RobotSpec:
    return RobotSpec.from_urdf(KUKA, **fields)


def _one_step_acceleration(env: ArmTrackingEnv, q: np.ndarray, qd: np.ndarray, tau: np.ndarray):
    sim = env.sim
    sim.reset(q, qd)
    _, qd1 = sim.step(tau.tolist(), 1)
    return (np.array(qd1) - qd) / sim.physics_dt


ENVS = {
    "SCARA": lambda: gym.make("SCARA-v0").unwrapped,
    "PUMA560": lambda: gym.make("PUMA560-v0").unwrapped,  # viscous, Coulomb, armature, gravity
    "PUMA560-payload-mass": lambda: (
        gym.make("PUMA560-v0", payload_kg=2.0, mass_scale=1.3).unwrapped
    ),
    "kuka": lambda: ArmTrackingEnv(_kuka()),
    "kuka-drive": lambda: ArmTrackingEnv(
        _kuka(
            viscous=0.4, coulomb=[(1.0, -0.8)] * 7, armature=[0.2, 0.2, 0.1, 0.1, 0.05, 0.05, 0.02]
        )
    ),
}


@pytest.mark.parametrize("name", sorted(ENVS))
def test_a_physics_step_with_the_inverse_dynamics_torque_gives_the_acceleration(name: str) -> None:
    env = ENVS[name]()
    try:
        env.reset(seed=0)
        n = env.action_space.shape[0]
        lower, upper = env.sim.lower, env.sim.upper
        rng = np.random.default_rng(11)
        for _ in range(20):
            q = rng.uniform(lower + 0.1 * (upper - lower), upper - 0.1 * (upper - lower))
            # Joints moving, at least 0.1 rad/s: one step (h |qdd| <= 1e-3 rad/s) keeps their sign.
            qd = rng.choice([-1.0, 1.0], n) * rng.uniform(0.1, 1.0, n)
            qdd = rng.uniform(-10.0, 10.0, n)
            tau = env.inverse_dynamics(q, qd, qdd)
            acc = _one_step_acceleration(env, q, qd, tau)
            np.testing.assert_allclose(acc, qdd, rtol=0, atol=TOLERANCE)
    finally:
        env.close()


def test_from_rest_the_coulomb_level_opposes_the_acceleration_and_holds_at_zero() -> None:
    env = gym.make("PUMA560-v0").unwrapped  # Coulomb levels 24.7/-27.2, 13.6/-7.7, 7.1/-5.6 N*m
    try:
        env.reset(seed=0)
        q, rest = np.array([0.1, 0.2, -0.3]), np.zeros(3)
        for qdd in (np.array([2.0, -3.0, 1.0]), np.array([-1.0, 0.5, -2.0])):
            tau = env.inverse_dynamics(q, rest, qdd)
            np.testing.assert_allclose(
                _one_step_acceleration(env, q, rest, tau), qdd, rtol=0, atol=TOLERANCE
            )
        # qd = qdd = 0: the torque that holds the arm is gravity's, friction adds nothing.
        hold = env.inverse_dynamics(q, rest, rest)
        np.testing.assert_allclose(hold, env.sim.bias_torque(q, rest), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            _one_step_acceleration(env, q, rest, hold), rest, rtol=0, atol=TOLERANCE
        )
    finally:
        env.close()


def test_inverse_dynamics_refuses_bad_arguments() -> None:
    env = gym.make("SCARA-v0").unwrapped
    try:
        with pytest.raises(ValueError, match="q must be 2 finite numbers"):
            env.inverse_dynamics([0.0], [0.0, 0.0], [0.0, 0.0])
        with pytest.raises(ValueError, match="qdd must be 2 finite numbers"):
            env.inverse_dynamics([0.0, 0.0], [0.0, 0.0], [np.nan, 0.0])
        # Not numbers at all: the argument is named, not numpy's "could not convert".
        with pytest.raises(ValueError, match="q must be 2 finite numbers, got 'abc'"):
            env.inverse_dynamics("abc", [0.0, 0.0], [0.0, 0.0])
        with pytest.raises(ValueError, match="qd must be 2 finite numbers, got None"):
            env.inverse_dynamics([0.0, 0.0], None, [0.0, 0.0])
    finally:
        env.close()
