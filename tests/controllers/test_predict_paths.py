"""``predict`` as ``run_episode`` calls it (``episode_start`` given) takes the fast path too."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import CTM, SMC, SMCSPO
from agents.policy import AgentBase

AGENTS = {
    "smcspo": lambda env: SMCSPO.from_env(env),
    "smc:eso": lambda env: SMC.from_env(env, observer="eso"),
    "ctm:levant": lambda env: CTM.from_env(env, observer="levant"),
}


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_the_evaluation_loops_predict_and_the_bare_one_are_the_same_path(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.1)
    try:
        runs = []
        for with_start in (True, False):
            agent = AGENTS[name](env)
            obs, _ = env.reset(seed=0)
            agent.reset()
            actions = []
            with monkeypatch.context() as patch:
                # The general path checks the observation's size; the fast path need not.
                def refuse(self: AgentBase, size: int) -> None:
                    raise AssertionError("predict left the fast path")

                patch.setattr(AgentBase, "_check_obs_size", refuse)
                for k in range(60):
                    start = np.array([k == 0]) if with_start else None
                    action, _ = agent.predict(obs, episode_start=start)
                    actions.append(action)
                    obs, *_ = env.step(action)
            runs.append(np.array(actions))
        np.testing.assert_array_equal(runs[0], runs[1])
        assert np.any(runs[0] != 0.0)
    finally:
        env.close()


def test_episode_start_on_the_fast_path_restarts_the_agent_as_reset_does() -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.1)
    try:
        obs0, _ = env.reset(seed=0)
        agent = SMCSPO.from_env(env)
        first, _ = agent.predict(obs0, episode_start=np.array([True]))
        obs, *_ = env.step(first)
        agent.predict(obs, episode_start=np.array([False]))
        again, _ = agent.predict(obs0, episode_start=np.array([True]))
        fresh = SMCSPO.from_env(env)
        fresh.reset()
        expected, _ = fresh.predict(obs0)
        np.testing.assert_array_equal(again, expected)
        np.testing.assert_array_equal(first, expected)
    finally:
        env.close()
