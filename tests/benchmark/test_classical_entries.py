"""smcspo_gym.benchmark.classical: the classical entries that no agent name gives."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import smcspo_gym  # noqa: F401 - registers the envs
from agents import SMCSPO, FeedforwardSMCSPO
from smcspo_gym.benchmark.classical import smcspo_ff_x2
from smcspo_gym.benchmark.entry import information_class
from smcspo_gym.evaluation.calibration import feedforward_agent


def test_smcspo_ff_x2_is_smcspo_ff_with_twice_the_papers_lambda_d() -> None:
    env = gym.make("PUMA560-v0")
    try:
        agent = smcspo_ff_x2(env)
        paper = SMCSPO.from_env(env)
        same = feedforward_agent("smcspo-ff", env)
        assert isinstance(agent, FeedforwardSMCSPO)
        assert np.array_equal(agent.lambda_d, 2.0 * np.asarray(paper.lambda_d, float))
        # the same calibration as smcspo-ff's: identical identified Coulomb levels
        assert np.array_equal(np.asarray(agent.levels), np.asarray(same.levels))
    finally:
        env.close()


def test_smcspo_ff_x2_is_a_position_only_entry() -> None:
    assert information_class("smcspo_gym.benchmark.classical:smcspo_ff_x2") == "position-only"
