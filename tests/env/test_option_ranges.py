"""Option values of the right type but outside what the env can honour (issue 19, items 3 and 9).

Each is refused at ``gym.make`` with a ``ValueError`` naming the option and its valid range, and
the range is the one :data:`~smcspo_gym.envs.options.OPTIONS` documents.
"""

from __future__ import annotations

import re
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from smcspo_gym.envs.options import OPTIONS


def _refused(env_id: str, message: str, **options: Any) -> None:
    name = next(iter(options))
    with pytest.raises(ValueError, match=message) as caught:
        gym.make(env_id, **options)
    assert name in str(caught.value)
    assert OPTIONS[name].range, f"OPTIONS[{name!r}] documents no range"


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_a_measurement_delay_of_the_whole_episode_or_more_is_refused(env_id: str) -> None:
    # 0.05 s: 30 control steps on the PUMA (600 Hz), 50 on the SCARA (1000 Hz)
    steps = {"PUMA560-v0": 30, "SCARA-v0": 50}[env_id]
    for delay in (steps, steps + 1, 10**6):
        _refused(
            env_id,
            rf"measurement_delay.*less than the episode's {steps} control steps",
            measurement_delay=delay,
            episode_seconds=0.05,
        )
    env = gym.make(env_id, measurement_delay=steps - 1, episode_seconds=0.05)
    try:  # the longest delay allowed: the first reading, then one fresh one at the last step
        obs0, _ = env.reset(seed=0)
        n = env.unwrapped.spec_robot.n_joints
        torque = 0.5 * env.unwrapped.torque_limit
        seen = [env.step(torque)[0] for _ in range(steps)]
        assert all(np.array_equal(o[:n], obs0[:n]) for o in seen[: steps - 2])
        assert not np.array_equal(seen[-1][:n], obs0[:n])
    finally:
        env.close()


@pytest.mark.parametrize("value", [1e6, 10.0, 1.0 + 1e-9])
def test_an_actuator_lag_beyond_the_documented_maximum_is_refused(value: float) -> None:
    _refused("PUMA560-v0", r"actuator_time_constant.*\[0, 1\] s", actuator_time_constant=value)
    gym.make("PUMA560-v0", actuator_time_constant=1.0).close()  # the maximum itself


@pytest.mark.parametrize(
    "name", ["actuator_time_constant", "measurement_delay", "encoder_noise", "mass_scale"]
)
def test_none_is_refused_where_the_option_has_no_none(name: str) -> None:
    with pytest.raises(ValueError, match=rf"{name}.*None"):
        gym.make("PUMA560-v0", **{name: None})


@pytest.mark.parametrize("value", [2.5, 5000.5, 0.5])
def test_a_fractional_encoder_resolution_is_refused(value: float) -> None:
    _refused("PUMA560-v0", r"encoder_counts.*whole number", encoder_counts=value)
    for whole in (1, 4096, 5000.0):
        env = gym.make("PUMA560-v0", encoder_counts=whole)
        assert env.unwrapped.options.encoder_counts == float(whole)
        env.close()


def test_every_numeric_option_documents_its_range() -> None:
    numeric = [o for o in OPTIONS.values() if re.match(r"(float|int)", o.type)]
    assert numeric and all(o.range for o in numeric), [o.name for o in numeric if not o.range]


# ------------------------------------------------------------------------- item 3: mass_scale
def _zero_torque_episode_runs(env_id: str, **options: Any) -> bool:
    """A 0.1 s zero-torque episode that neither raises nor terminates, with finite readings."""
    env = gym.make(env_id, episode_seconds=0.1, **options)
    try:
        obs, _ = env.reset(seed=0)
        zero = np.zeros(env.action_space.shape)
        while True:
            obs, _, terminated, truncated, _ = env.step(zero)
            if terminated or not np.all(np.isfinite(obs)):
                return False
            if truncated:
                return True
    finally:
        env.close()


def test_bullets_inverse_dynamics_refuses_a_puma_scaled_past_the_range() -> None:
    """Why the PUMA's upper bound: at 27.29 (the lowest failure of a scan of 1..40 in 1300
    steps) Bullet's inverse dynamics finds a link inertia asymmetric by one rounding error and
    raises; the env refuses the value at make time instead."""
    from smcspo_gym.envs.robots import PUMA560
    from smcspo_gym.sim.simulator import Simulator

    sim = Simulator(
        PUMA560, physics_hz=6000, gravity=True, viscous=PUMA560.viscous,
        coulomb=PUMA560.coulomb, armature=PUMA560.reflected_inertia, payload_kg=0.0,
        mass_scale=27.287267525035762,
    )  # fmt: skip
    try:
        sim.reset(np.zeros(3), np.zeros(3))
        with pytest.raises(SystemError):
            sim.step([0.0, 0.0, 0.0], 1)
    finally:
        sim.close()
    low, high = PUMA560.mass_scale_range
    assert high < 27.287267525035762
    _refused("PUMA560-v0", rf"mass_scale.*\[{low:g}, {high:g}\]", mass_scale=27.287267525035762)
    _refused("PUMA560-v0", r"mass_scale", mass_scale=150.0)  # the value


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_mass_scale_works_across_the_arms_range_and_is_refused_outside(env_id: str) -> None:
    from smcspo_gym.envs.robots import ROBOTS

    spec = ROBOTS[gym.spec(env_id).kwargs["robot"]]
    low, high = spec.mass_scale_range
    assert 0 < low <= 1.0 <= high
    for scale in np.geomspace(low, high, 7):
        assert _zero_torque_episode_runs(env_id, mass_scale=float(scale)), scale
    for outside in (low / 1.01, high * 1.01):
        _refused(env_id, rf"mass_scale must be in \[{low:g}, {high:g}\]", mass_scale=outside)


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0"])
def test_any_finite_payload_gives_a_working_env(env_id: str) -> None:
    """A point mass at the payload link has a zero inertia, which Bullet's check never refuses
    (measured: no failure from 0.01 kg to 1e9 kg on either arm); a heavy one is a plant the
    torque limits cannot hold, which the env reports as a failure, not a crash."""
    for payload in (0.0, 2.0, 50.0):
        assert _zero_torque_episode_runs(env_id, payload_kg=payload, gravity=False), payload
    env = gym.make(env_id, payload_kg=1e9, episode_seconds=0.1)
    try:
        env.reset(seed=0)
        for _ in range(10):
            obs, _, terminated, _, info = env.step(np.zeros(env.action_space.shape))
            if terminated:
                break
        assert np.all(np.isfinite(obs))
    finally:
        env.close()
