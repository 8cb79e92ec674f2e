"""Parallel use: the env pickles, and vector envs in worker processes equal the serial run.

The runs use short episodes so that every vector env resets its workers on its own during the
run, and a tachometer (``velocity_sensor=True``), whose ripple phases are drawn from the env's
``np_random`` at every reset: a seed that reached the wrong worker, or a reset that drew from the
wrong generator, changes the observations.
"""

from __future__ import annotations

import dataclasses
import functools
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym
from smcspo_gym.envs import robots
from smcspo_gym.envs.tracking import ArmTrackingEnv

ENV_IDS = smcspo_gym.ENV_IDS
STEPS = 30
NUM_ENVS = 2
SEED = 7
#: Episodes of 12 control steps, so 30 steps cross two episode ends per worker.
OPTIONS = {
    "PUMA560-v0": {"episode_seconds": 12 / 600, "velocity_sensor": True},
    "SCARA-v0": {"episode_seconds": 12 / 1000, "velocity_sensor": True},
}
LIMITS = {"PUMA560-v0": robots.PUMA560.torque_limit, "SCARA-v0": robots.SCARA.torque_limit}


def fixed_actions(env_id: str, steps: int = STEPS, num_envs: int = NUM_ENVS) -> np.ndarray:
    """Torques of shape (steps, num_envs, n): a different smooth sweep for every worker."""
    limit = np.array(LIMITS[env_id])
    t = np.arange(steps)[:, None, None] / steps
    worker = np.arange(num_envs)[None, :, None]
    joint = np.arange(len(limit))[None, None, :]
    return 0.3 * limit * np.sin(2 * np.pi * (2 * t + worker / 5 + joint / 3))


def _close_all(envs: list[gym.Env]) -> None:
    for env in envs:
        env.close()


# ---------------------------------------------------------------------------- pickling
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_default_env_pickles_and_still_steps(env_id: str) -> None:
    env = gym.make(env_id)
    try:
        clone = pickle.loads(pickle.dumps(env.unwrapped))
        try:
            obs, _ = clone.reset(seed=0)
            obs, *_ = clone.step(np.zeros(clone.action_space.shape))
            assert np.all(np.isfinite(obs))
        finally:
            clone.close()
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickled_env_is_a_new_world_that_steps_the_same(env_id: str) -> None:
    options = {"encoder_counts": 4096, "payload_kg": 0.5, "velocity_sensor": True}
    env = gym.make(env_id, **options)
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    try:
        assert isinstance(clone, ArmTrackingEnv)
        assert clone.sim.client_id != env.unwrapped.sim.client_id
        assert clone.sim.connected and env.unwrapped.sim.connected
        a, _ = env.reset(seed=3)
        b, _ = clone.reset(seed=3)
        np.testing.assert_array_equal(a, b)
        for action in fixed_actions(env_id, 20, 1)[:, 0]:
            a, ra, *_ = env.step(action)
            b, rb, *_ = clone.step(action)
            np.testing.assert_array_equal(a, b)
            assert ra == rb
    finally:
        clone.close()
        env.close()


def test_wrapped_env_pickles() -> None:
    env = gym.make("SCARA-v0", encoder_counts=None)
    clone = pickle.loads(pickle.dumps(env))
    try:
        assert clone.spec.id == "SCARA-v0"
        np.testing.assert_array_equal(clone.reset(seed=0)[0], env.reset(seed=0)[0])
        obs, *_ = clone.step(np.ones(2))
        assert np.all(np.isfinite(obs))
    finally:
        clone.close()
        env.close()


def test_pickle_keeps_a_modified_robot_spec() -> None:
    spec = dataclasses.replace(robots.PUMA560, torque_limit=(1e3, 1e3, 1e3))
    env = ArmTrackingEnv(spec, encoder_counts=5000)
    clone = pickle.loads(pickle.dumps(env))
    try:
        np.testing.assert_array_equal(clone.torque_limit, env.torque_limit)
    finally:
        clone.close()
        env.close()


# ---------------------------------------------------------------------------- gymnasium async
def serial_next_step(env_id: str, actions: np.ndarray) -> dict[str, np.ndarray]:
    """What a vector env with next-step autoreset must return, from plain envs in this process.

    ``reset(seed=SEED)`` seeds worker i with ``SEED + i``; the step after an episode end resets
    that worker (without a seed) and returns reward 0, not terminated, not truncated.
    """
    envs = [gym.make(env_id, **OPTIONS[env_id]) for _ in range(NUM_ENVS)]
    try:
        obs = [env.reset(seed=SEED + i)[0] for i, env in enumerate(envs)]
        done = [False] * NUM_ENVS
        out: dict[str, list[Any]] = {
            "obs": [np.stack(obs)],
            "reward": [],
            "terminated": [],
            "truncated": [],
        }
        for step_actions in actions:
            row: list[tuple[np.ndarray, float, bool, bool]] = []
            for i, env in enumerate(envs):
                if done[i]:
                    o, _ = env.reset()
                    row.append((o, 0.0, False, False))
                else:
                    o, r, te, tr, _ = env.step(step_actions[i])
                    row.append((o, r, te, tr))
                done[i] = row[-1][2] or row[-1][3]
            out["obs"].append(np.stack([r[0] for r in row]))
            out["reward"].append([r[1] for r in row])
            out["terminated"].append([r[2] for r in row])
            out["truncated"].append([r[3] for r in row])
        return {key: np.array(value) for key, value in out.items()}
    finally:
        _close_all(envs)


def vector_run(venv: gym.vector.VectorEnv, actions: np.ndarray) -> dict[str, np.ndarray]:
    """The same record from a vector env."""
    try:
        obs, _ = venv.reset(seed=SEED)
        out: dict[str, list[Any]] = {
            "obs": [obs.copy()],
            "reward": [],
            "terminated": [],
            "truncated": [],
        }
        for step_actions in actions:
            obs, reward, terminated, truncated, _ = venv.step(step_actions)
            out["obs"].append(obs.copy())
            out["reward"].append(reward.copy())
            out["terminated"].append(terminated.copy())
            out["truncated"].append(truncated.copy())
        return {key: np.array(value) for key, value in out.items()}
    finally:
        venv.close()


def _assert_records_equal(got: dict[str, np.ndarray], expected: dict[str, np.ndarray]) -> None:
    assert got.keys() == expected.keys()
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key], err_msg=key)
    # Not vacuous: the workers differ, and their episodes ended during the run.
    assert not np.array_equal(expected["obs"][:, 0], expected["obs"][:, 1])
    assert expected["truncated"].sum() >= 2 * NUM_ENVS


@pytest.mark.parametrize("context", [None, "spawn"], ids=["default-context", "spawn"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_async_equals_the_serial_run(env_id: str, context: str | None) -> None:
    actions = fixed_actions(env_id)
    venv = gym.make_vec(
        env_id,
        num_envs=NUM_ENVS,
        vectorization_mode="async",
        vector_kwargs={"context": context},
        **OPTIONS[env_id],
    )
    assert isinstance(venv, gym.vector.AsyncVectorEnv)
    _assert_records_equal(vector_run(venv, actions), serial_next_step(env_id, actions))


# ---------------------------------------------------------------------------- SB3 SubprocVecEnv
def serial_same_step(env_id: str, actions: np.ndarray) -> dict[str, np.ndarray]:
    """What SB3's VecEnv API returns: reset in the same step, final obs in the info."""
    envs = [gym.make(env_id, **OPTIONS[env_id]) for _ in range(NUM_ENVS)]
    try:
        obs = [env.reset(seed=SEED + i)[0] for i, env in enumerate(envs)]
        out: dict[str, list[Any]] = {
            "obs": [np.stack(obs)],
            "reward": [],
            "done": [],
            "terminal_obs": [],
        }
        for step_actions in actions:
            row_obs, row_reward, row_done, row_terminal = [], [], [], []
            for i, env in enumerate(envs):
                o, r, te, tr, _ = env.step(step_actions[i])
                terminal = np.full_like(o, np.nan)
                if te or tr:
                    terminal = o
                    o, _ = env.reset()
                row_obs.append(o)
                row_reward.append(r)
                row_done.append(te or tr)
                row_terminal.append(terminal)
            out["obs"].append(np.stack(row_obs))
            out["reward"].append(row_reward)
            out["done"].append(row_done)
            out["terminal_obs"].append(np.stack(row_terminal))
        return {key: np.array(value) for key, value in out.items()}
    finally:
        _close_all(envs)


def subproc_run(env_id: str, actions: np.ndarray, start_method: str | None) -> dict[str, Any]:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "smcspo_gym:<id>" imports the package in the worker, which a fresh (spawned) process needs.
    make = functools.partial(gym.make, f"smcspo_gym:{env_id}", **OPTIONS[env_id])
    venv = SubprocVecEnv([make] * NUM_ENVS, start_method=start_method)
    try:
        venv.seed(SEED)
        out: dict[str, list[Any]] = {
            "obs": [venv.reset()],
            "reward": [],
            "done": [],
            "terminal_obs": [],
        }
        for step_actions in actions:
            obs, reward, done, infos = venv.step(step_actions)
            out["obs"].append(obs)
            out["reward"].append(reward)
            out["done"].append(done)
            out["terminal_obs"].append(
                np.stack(
                    [
                        info.get("terminal_observation", np.full(obs.shape[1], np.nan))
                        for info in infos
                    ]
                )
            )
        return {key: np.array(value) for key, value in out.items()}
    finally:
        venv.close()


def _assert_sb3_equal(got: dict[str, np.ndarray], expected: dict[str, np.ndarray]) -> None:
    assert got.keys() == expected.keys()
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key], err_msg=key)
    assert got["obs"].dtype == np.float64 and got["reward"].dtype == np.float64
    assert expected["done"].sum() >= 2 * NUM_ENVS
    assert not np.array_equal(expected["obs"][:, 0], expected["obs"][:, 1])


@pytest.mark.rl
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_subproc_vec_env_equals_the_serial_run(env_id: str) -> None:
    pytest.importorskip("stable_baselines3")
    actions = fixed_actions(env_id)
    _assert_sb3_equal(subproc_run(env_id, actions, "fork"), serial_same_step(env_id, actions))


@pytest.mark.rl
@pytest.mark.slow
def test_sb3_subproc_vec_env_default_start_method_equals_the_serial_run() -> None:
    """SB3's default start method (forkserver on Linux): each worker imports torch, ~5 s."""
    pytest.importorskip("stable_baselines3")
    env_id = "PUMA560-v0"
    actions = fixed_actions(env_id)
    _assert_sb3_equal(subproc_run(env_id, actions, None), serial_same_step(env_id, actions))
