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
