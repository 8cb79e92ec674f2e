"""ResidualAction: SMCSPO exactly at scale 0, base reset per episode, observation layout."""

from __future__ import annotations

import doctest

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from agents import SMCSPO
from smcspo_gym.envs import wrappers
from smcspo_gym.envs.wrappers import ESTIMATE_SCALES, ResidualAction

N = 3


def _puma(seconds: float = 0.1) -> gym.Env:
    return gym.make("PUMA560-v0", episode_seconds=seconds)


def _smcspo_torques(seed: int, seconds: float) -> list[np.ndarray]:
    env = _puma(seconds)
    agent = SMCSPO.from_env(env)
    obs, _ = env.reset(seed=seed)
    agent.reset()
    torques, done = [], False
    while not done:
        action, _ = agent.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        torques.append(info["torque"])
        done = terminated or truncated
    env.close()
    return torques


def _residual_torques(env: ResidualAction, seed: int, rng: np.random.Generator) -> list[np.ndarray]:
    env.reset(seed=seed)
    torques, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        torques.extend(i["torque"] for i in info["step_infos"])
        done = terminated or truncated
    return torques


@pytest.mark.parametrize("hold_steps", [1, 4])
def test_scale_zero_reproduces_smcspo_torques_exactly(hold_steps: int) -> None:
    expected = _smcspo_torques(seed=3, seconds=0.1)
    env = ResidualAction(_puma(0.1), scale=0.0, hold_steps=hold_steps)
    env.action_space.seed(0)
    got = _residual_torques(env, seed=3, rng=np.random.default_rng(0))
    env.close()
    assert len(got) == len(expected) == 60
    for a, b in zip(got, expected):
        np.testing.assert_array_equal(a, b)


def test_base_is_reset_between_episodes() -> None:
    env = ResidualAction(_puma(0.1), scale=(30.0, 15.0, 8.0), hold_steps=2)
    env.action_space.seed(1)
    first = _residual_torques(env, seed=5, rng=np.random.default_rng(0))
    env.action_space.seed(1)
    second = _residual_torques(env, seed=5, rng=np.random.default_rng(0))
    env.close()
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)
    # Same check from a fresh wrapper: the second episode carries nothing from the first.
    fresh = ResidualAction(_puma(0.1), scale=(30.0, 15.0, 8.0), hold_steps=2)
    fresh.action_space.seed(1)
    again = _residual_torques(fresh, seed=5, rng=np.random.default_rng(0))
    fresh.close()
    for a, b in zip(again, second):
        np.testing.assert_array_equal(a, b)


def test_base_reset_is_called_on_every_reset() -> None:
    class Spy(SMCSPO):
        resets = 0

        def reset(self, *args: object, **kwargs: object) -> None:
            type(self).resets += 1
            super().reset(*args, **kwargs)

    inner = _puma(0.05)
    base = Spy.from_env(inner)
    env = ResidualAction(inner, base, scale=1.0)
    for seed in range(3):
        env.reset(seed=seed)
        env.step(np.zeros(N))
    assert Spy.resets == 3
    env.close()


def test_observation_layout() -> None:
    env = ResidualAction(_puma(0.1), scale=5.0, hold_steps=3)
    assert env.observation_space.shape == (7 * N,)
    assert env.action_space.shape == (N,)
    assert env.action_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    for _ in range(4):
        obs, _, _, _, info = env.step(np.array([0.3, -0.2, 0.1]))
    raw = env.unwrapped._obs  # the env's own last observation
    np.testing.assert_array_equal(obs[: 4 * N], raw)
    est = env.base.estimate
    qd_scale, psi_scale, s_scale = ESTIMATE_SCALES
    np.testing.assert_allclose(obs[4 * N : 5 * N], est.qd_hat / qd_scale, rtol=1e-15)
    np.testing.assert_allclose(obs[5 * N : 6 * N], est.perturbation_hat / psi_scale, rtol=1e-15)
    np.testing.assert_allclose(obs[6 * N : 7 * N], est.s_hat / s_scale, rtol=1e-15)
    # q_ref, qd_ref, qdd_ref of the observation are the ones of the last control step.
    np.testing.assert_array_equal(obs[N : 2 * N], info["q_ref"])
    np.testing.assert_array_equal(obs[2 * N : 3 * N], info["qd_ref"])
    assert env.observation_space.contains(obs)
    env.close()


def test_estimates_are_of_order_one_along_the_paper_reference() -> None:
    env = ResidualAction(_puma(2.0), scale=0.0, hold_steps=10)
    obs, _ = env.reset(seed=0)
    peak = np.zeros(3 * N)
    done = False
    while not done:
        obs, _, terminated, truncated, _ = env.step(np.zeros(N))
        peak = np.maximum(peak, np.abs(obs[4 * N :]))
        done = terminated or truncated
    env.close()
    assert np.all(peak < 3.0)
    assert np.all(peak.reshape(3, N).max(axis=1) > 0.1)


def test_residual_is_added_and_held_while_the_base_runs() -> None:
    scale = np.array([30.0, 15.0, 8.0])
    env = ResidualAction(_puma(0.2), scale=scale, hold_steps=5)
    env.reset(seed=0)
    action = np.array([0.5, -1.0, 2.0])  # the last entry is clipped to 1
    _, reward, _, _, info = env.step(action)
    assert len(info["step_infos"]) == 5
    expected = scale * np.clip(action, -1, 1)
    np.testing.assert_array_equal(info["residual"], expected)
    total = 0.0
    base_torques = []
    for step in info["step_infos"]:
        np.testing.assert_array_equal(step["residual"], expected)
        np.testing.assert_allclose(step["torque"], step["base_torque"] + expected, rtol=1e-15)
        base_torques.append(step["base_torque"])
        total += step["reward_tracking"] + step["reward_torque"]
    assert reward == pytest.approx(total, rel=1e-12)
    # The base runs at every control step: its torque changes within the hold.
    assert not np.array_equal(base_torques[0], base_torques[-1])
    np.testing.assert_array_equal(info["base_torque"], base_torques[-1])
    env.close()


def test_hold_stops_at_the_end_of_the_episode() -> None:
    env = ResidualAction(_puma(0.05), scale=1.0, hold_steps=7)  # 30 control steps
    env.reset(seed=0)
    lengths, done = [], False
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(N))
        lengths.append(len(info["step_infos"]))
        done = terminated or truncated
    assert truncated and lengths == [7, 7, 7, 7, 2]
    env.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"scale": -1.0},
        {"scale": (1.0, 2.0)},
        {"hold_steps": 0},
        {"hold_steps": 1.5},
        {"estimate_scales": (1.0, 0.0, 1.0)},
    ],
)
def test_bad_arguments_raise_value_error(kwargs: dict) -> None:
    env = _puma()
    with pytest.raises(ValueError):
        ResidualAction(env, **kwargs)
    env.close()


def test_bad_action_raises_value_error() -> None:
    env = ResidualAction(_puma(), scale=1.0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0]))
    env.close()


def test_docstring_example_runs() -> None:
    result = doctest.testmod(wrappers, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


@pytest.mark.rl
def test_sb3_check_env_passes() -> None:
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    env = ResidualAction(_puma(0.1), scale=(30.0, 15.0, 8.0), hold_steps=2)
    check_env(env, warn=True)
    env.close()
