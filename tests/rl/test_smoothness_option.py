"""smcspo-train --torque-change-penalty: the training reward's smoothness term (issue 21)."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

import smcspo_gym  # noqa: E402, F401 - registers the envs
from smcspo_gym.cli import train as cli  # noqa: E402
from smcspo_gym.rl import train as training  # noqa: E402
from smcspo_gym.rl.config import TrainConfig, run_config  # noqa: E402
from smcspo_gym.rl.evaluate import start_pose  # noqa: E402

pytestmark = pytest.mark.rl


def _config_of(argv: list[str], monkeypatch: pytest.MonkeyPatch) -> TrainConfig:
    seen: list[TrainConfig] = []

    def fake_train(config: TrainConfig) -> dict:
        seen.append(config)
        return {"status": "interrupted"}

    monkeypatch.setattr(training, "train", fake_train)
    assert cli.main([*argv, "--quiet"]) == 130
    return seen[0]


def test_the_penalty_goes_to_the_training_env_only_and_into_config_json(
    monkeypatch: pytest.MonkeyPatch, tmp_path
) -> None:
    config = _config_of(["--torque-change-penalty", "40", "--out", str(tmp_path)], monkeypatch)
    default = TrainConfig()
    assert config.train_env_kwargs == default.train_env_kwargs | {"torque_change_penalty": 40.0}
    assert "torque_change_penalty" not in config.env_kwargs  # the evaluation's env is as before
    assert run_config(config, {})["train_env_kwargs"]["torque_change_penalty"] == 40.0
    start = start_pose(config.env_id, config.env_kwargs)
    env = training.make_training_env(config, start)
    try:
        assert env.unwrapped.torque_change_penalty == 40.0
        assert env.unwrapped.reward_error_scale == 0.03  # the other training options stay
    finally:
        env.close()


def test_without_the_option_the_config_is_the_default(monkeypatch, tmp_path) -> None:
    config = _config_of(["--out", str(tmp_path)], monkeypatch)
    assert config.train_env_kwargs == TrainConfig().train_env_kwargs


def test_a_negative_penalty_is_a_usage_error(capsys) -> None:
    assert cli.main(["--torque-change-penalty", "-1"]) == 2
    assert "torque-change-penalty" in capsys.readouterr().err
