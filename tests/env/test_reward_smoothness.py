"""The reward's torque-change (smoothness) term, env option ``torque_change_penalty`` (issue 21)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers the envs

#: Torques within PUMA560's limits: a hold, two jumps, a hold.
ACTIONS = [
    np.array([10.0, 20.0, 5.0]),
    np.array([10.0, 20.0, 5.0]),
    np.array([12.0, 17.0, 5.5]),
    np.array([-3.0, 17.0, 4.0]),
    np.array([-3.0, 17.0, 4.0]),
]


def _rewards(**options: float) -> tuple[list[float], list[dict], np.ndarray]:
    env = gym.make("PUMA560-v0", episode_seconds=0.1, **options)
    try:
        env.reset(seed=3)
        out, infos = [], []
        for a in ACTIONS:
            _, reward, terminated, _, info = env.step(a)
            assert not terminated
            out.append(reward)
            infos.append(info)
        return out, infos, np.array(env.unwrapped.torque_limit)
    finally:
        env.close()


def test_the_reward_changes_by_exactly_the_penalty_term() -> None:
    weight = 250.0
    plain, plain_infos, limit = _rewards()
    smooth, infos, _ = _rewards(torque_change_penalty=weight)
    previous = ACTIONS[0]  # the first step's change counts as 0
    for k, (a, r0, r1, i0, i1) in enumerate(
        zip(ACTIONS, plain, smooth, plain_infos, infos, strict=True)
    ):
        by_hand = -weight * float(np.sum(((a - previous) / limit) ** 2))
        previous = a
        assert i1["reward_torque_change"] == pytest.approx(by_hand, rel=1e-13, abs=0.0), k
        # the other terms are those of the env without the penalty, bit for bit
        assert i1["reward_tracking"] == i0["reward_tracking"]
        assert i1["reward_torque"] == i0["reward_torque"]
        assert r1 == i0["reward_tracking"] + i0["reward_torque"] + i1["reward_torque_change"]
        assert r1 - r0 == pytest.approx(by_hand, rel=1e-9, abs=1e-15)
    assert infos[0]["reward_torque_change"] == 0.0 == infos[1]["reward_torque_change"]
    assert infos[2]["reward_torque_change"] < 0 and infos[3]["reward_torque_change"] < 0


def test_the_default_penalty_is_zero_and_the_reward_is_the_two_old_terms_bit_for_bit() -> None:
    rewards, infos, _ = _rewards()
    explicit, _, _ = _rewards(torque_change_penalty=0.0)
    assert rewards == explicit
    for r, info in zip(rewards, infos, strict=True):
        assert info["reward_torque_change"] == 0.0
        assert r == info["reward_tracking"] + info["reward_torque"]


def test_a_new_episode_starts_without_a_previous_torque() -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.1, torque_change_penalty=1.0)
    try:
        env.reset(seed=0)
        env.step(np.array([50.0, 0.0, 0.0]))
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.array([-50.0, 0.0, 0.0]))
        assert info["reward_torque_change"] == 0.0
    finally:
        env.close()


@pytest.mark.parametrize("bad", [-1.0, float("nan"), "a lot"])
def test_a_bad_penalty_is_refused_by_name(bad: object) -> None:
    with pytest.raises((ValueError, TypeError), match="torque_change_penalty"):
        gym.make("PUMA560-v0", torque_change_penalty=bad)
