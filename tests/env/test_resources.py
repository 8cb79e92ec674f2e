"""Resources: no leaked PyBullet connections or memory; one connection per env; isolation.

PyBullet keeps its clients in a fixed table of ``MAX_PHYSICS_CLIENTS = 1024`` slots
(``pybullet.c``); ``getConnectionInfo(i)`` reports whether slot ``i`` is connected, so counting
the connected slots counts this process's connections exactly.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import psutil
import pybullet
import pytest

import smcspo_gym
from agents import SMCSPO
from smcspo_gym.envs import robots

MAX_PHYSICS_CLIENTS = 1024
MB = 1024 * 1024


def connected_clients() -> set[int]:
    """Ids of every PyBullet client connected in this process."""
    return {i for i in range(MAX_PHYSICS_CLIENTS) if pybullet.getConnectionInfo(i)["isConnected"]}


def rss() -> int:
    """Resident set size of this process, bytes."""
    return psutil.Process().memory_info().rss


def _cycle(env_id: str, seed: int) -> None:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    agent = SMCSPO.from_env(env)
    for _ in range(3):
        action, _ = agent.predict(obs)
        obs, *_ = env.step(action)
    env.close()


def test_connection_probe_sees_a_connection() -> None:
    before = connected_clients()
    env = gym.make("SCARA-v0")
    try:
        assert connected_clients() == before | {env.unwrapped.sim.client_id}
    finally:
        env.close()
    assert connected_clients() == before


def test_make_reset_step_close_cycles_leave_the_connections_as_they_were() -> None:
    """Quick version: any per-cycle connection leak shows after a few cycles."""
    before = connected_clients()
    for k in range(30):
        _cycle(smcspo_gym.ENV_IDS[k % 2], k)
        assert connected_clients() == before


@pytest.mark.slow
def test_300_make_reset_step_close_cycles_leak_nothing() -> None:
    """The issue's figure: 300 cycles (about 10 s: PyBullet's connect alone takes ~25 ms)."""
    ids = smcspo_gym.ENV_IDS
    for k in range(20):  # warm-up: imports, caches, allocator arenas
        _cycle(ids[k % 2], k)
    gc.collect()
    clients, memory = connected_clients(), rss()
    for k in range(300):
        _cycle(ids[k % 2], k)
    gc.collect()
    assert connected_clients() == clients
    growth = rss() - memory
    assert growth < 50 * MB, f"resident memory grew by {growth / MB:.1f} MB over 300 cycles"


def test_an_env_dropped_without_close_releases_its_connection() -> None:
    before = connected_clients()
    for _ in range(5):
        env = gym.make("PUMA560-v0")
        env.reset(seed=0)
        del env
    gc.collect()
    assert connected_clients() == before


@pytest.mark.parametrize(
    "options",
    [
        {"control_hz": 0},
        {"physics_hz": 1000},
        {"payload_kg": -1.0},
        {"render_mode": "video"},
        {"trajectory": lambda t: (np.zeros(2),) * 3},
    ],
    ids=["control_hz", "physics_hz", "payload", "render_mode", "trajectory"],
)
def test_a_rejected_make_opens_no_connection(options: dict[str, Any]) -> None:
    before = connected_clients()
    with pytest.raises(ValueError):
        gym.make("PUMA560-v0", **options)
    gc.collect()
    assert connected_clients() == before


def test_each_env_owns_its_connection() -> None:
    before = connected_clients()
    a, b = gym.make("PUMA560-v0"), gym.make("PUMA560-v0")
    try:
        id_a, id_b = a.unwrapped.sim.client_id, b.unwrapped.sim.client_id
        assert id_a != id_b
        assert connected_clients() == before | {id_a, id_b}
        a.reset(seed=0)
        b.reset(seed=0)
        a.close()
        a.close()  # closing twice is safe
        assert connected_clients() == before | {id_b}
        obs, *_ = b.step(np.zeros(3))
        assert np.all(np.isfinite(obs))
    finally:
        a.close()
        b.close()
    assert connected_clients() == before


Rollout = tuple[np.ndarray, np.ndarray, np.ndarray]


def _actions(env_id: str, steps: int) -> np.ndarray:
    """Fixed torques: a smooth sweep within the limits, the same for every run."""
    robot = {"PUMA560-v0": robots.PUMA560, "SCARA-v0": robots.SCARA}[env_id]
    limit = np.array(robot.torque_limit)
    t = np.arange(steps)[:, None] / steps
    phase = np.arange(len(limit))[None, :]
    return 0.2 * limit * np.sin(2 * np.pi * (t * 3 + phase / 3))


class _Runner:
    """One env driven step by step by fixed actions, recording what it returns."""

    def __init__(self, env_id: str, seed: int, actions: np.ndarray, **kwargs: Any) -> None:
        self.env = gym.make(env_id, **kwargs)
        self.actions = actions
        obs, _ = self.env.reset(seed=seed)
        self.obs, self.rewards, self.q = [obs], [], []

    def step(self, k: int) -> None:
        obs, reward, terminated, truncated, info = self.env.step(self.actions[k])
        assert not (terminated or truncated)
        self.obs.append(obs)
        self.rewards.append(reward)
        self.q.append(info["q"])

    def result(self) -> Rollout:
        self.env.close()
        return np.array(self.obs), np.array(self.rewards), np.array(self.q)


def _alone(make: Callable[[], _Runner], steps: int) -> Rollout:
    runner = make()
    for k in range(steps):
        runner.step(k)
    return runner.result()


def test_interleaved_envs_give_exactly_the_trajectories_they_give_alone() -> None:
    steps = 60
    makers = [
        lambda: _Runner("PUMA560-v0", 0, _actions("PUMA560-v0", steps)),
        lambda: _Runner("PUMA560-v0", 1, -_actions("PUMA560-v0", steps), velocity_sensor=True),
        lambda: _Runner("SCARA-v0", 2, _actions("SCARA-v0", steps), velocity_sensor=True),
    ]
    alone = [_alone(make, steps) for make in makers]
    runners = [make() for make in makers]
    for k in range(steps):
        for runner in runners:
            runner.step(k)
        if k == steps // 2:  # a reset of another env mid-episode must not disturb the others
            extra = gym.make("PUMA560-v0")
            extra.reset(seed=3)
            extra.step(np.ones(3))
            extra.close()
    together = [runner.result() for runner in runners]
    for got, expected in zip(together, alone, strict=True):
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_array_equal(a, b)
    # The three rollouts differ from each other, so equality above is not vacuous.
    assert not np.array_equal(alone[0][0], alone[1][0][:, :12])
