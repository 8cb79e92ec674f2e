"""The tables' sensing column says what each env measures: an encoder, or ideal positions."""

from __future__ import annotations

import gymnasium as gym
import pytest

import smcspo_gym
from smcspo_gym.evaluation.records import Condition, Run
from smcspo_gym.evaluation.run import Runner, parse_agent, sensing_label

#: Only the PUMA has encoders by default; the SCARA and the Panda read ideal positions.
POSITION = {"SCARA-v0": "ideal position", "PUMA560-v0": "encoder", "Panda-v0": "ideal position"}


@pytest.mark.parametrize("env_id", smcspo_gym.ALL_ENV_IDS)
@pytest.mark.parametrize("tachometer", [False, True])
def test_the_label_names_the_encoder_only_where_the_env_has_one(env_id, tachometer) -> None:
    env = gym.make(env_id, velocity_sensor=tachometer)
    try:
        assert (env.unwrapped.encoder.resolution is None) == (POSITION[env_id] != "encoder")
        expected = POSITION[env_id] + ("+tachometer" if tachometer else "")
        assert sensing_label(env) == expected
    finally:
        env.close()


def test_an_encoder_given_to_the_panda_is_labelled_encoder() -> None:
    env = gym.make("Panda-v0", encoder_counts=4096)
    try:
        assert sensing_label(env) == "encoder"
    finally:
        env.close()


def test_the_panda_runs_of_the_eval_say_ideal_position() -> None:
    runner = Runner([0], 0.0)
    condition = Condition.of("Panda-v0", {"episode_seconds": 0.01})
    for name, label in (("smcspo", "ideal position"), ("smc", "ideal position+tachometer")):
        run = Run(condition, parse_agent(name), "rigid")
        runner.prepare(run)
        assert runner.sensing(run) == label
