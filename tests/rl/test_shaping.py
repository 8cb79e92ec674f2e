"""--action-tau (a low-passed residual action) and --estimate-history (past estimates observed)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from smcspo_gym.envs.wrappers import ResidualAction
from smcspo_gym.rl.shaping import EstimateHistory, LowPassResidual

SCALE = (30.0, 15.0, 8.0)


def _residual_env(hold: int = 10) -> ResidualAction:
    return ResidualAction(gym.make("PUMA560-v0"), scale=SCALE, hold_steps=hold)


def test_a_constant_action_reaches_the_first_order_step_response() -> None:
    inner = _residual_env()
    env = LowPassResidual(inner, tau=0.05, hold_steps=10)
    try:
        alpha = 1.0 - math.exp(-10 * inner.unwrapped.dt / 0.05)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (21 + 3,) and env.observation_space.shape == (24,)
        np.testing.assert_array_equal(obs[-3:], 0.0)
        action = np.array([1.0, -0.5, 0.0])
        for k in range(1, 6):
            obs, _, _, _, info = env.step(action)
            expected = (1.0 - (1.0 - alpha) ** k) * action
            np.testing.assert_allclose(obs[-3:], expected, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(info["residual"], np.array(SCALE) * expected, rtol=1e-12)
        env.reset(seed=1)
        np.testing.assert_array_equal(env.state, 0.0)
    finally:
        env.close()


def test_the_history_holds_the_last_k_perturbation_estimates_newest_first() -> None:
    inner = _residual_env()
    env = EstimateHistory(inner, k=3)
    try:
        n, d = 3, inner.env_obs_size
        block = slice(d + n, d + 2 * n)
        obs, _ = env.reset(seed=0)
        assert obs.shape == (21 + 9,) and env.observation_space.shape == (30,)
        seen = [obs[block].copy()] * 3  # at a reset every slot holds the first
        np.testing.assert_array_equal(obs[21:], np.concatenate(seen))
        for _ in range(5):
            obs, *_ = env.step(np.array([0.3, -0.2, 0.1]))
            np.testing.assert_array_equal(obs[21:], np.concatenate(seen[::-1]))
            seen = [*seen[1:], obs[block].copy()]
    finally:
        env.close()


def test_bad_shaping_values_are_refused() -> None:
    from smcspo_gym.rl.config import TrainConfig

    with pytest.raises(ValueError, match="action_tau must be >= 0"):
        TrainConfig(action_tau=-1.0)
    with pytest.raises(ValueError, match="estimate_history must be an integer >= 0"):
        TrainConfig(estimate_history=-2)
    with pytest.raises(ValueError, match="pure RL has none"):
        TrainConfig(residual=False, action_tau=0.05)
    with pytest.raises(ValueError, match="time constant must be > 0"):
        LowPassResidual(_residual_env(), tau=0.0, hold_steps=10)


def test_a_shaped_protocol_run_saves_its_shaping_and_scores(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    from smcspo_gym.benchmark.entry import read_entry
    from smcspo_gym.cli.score import main as score_main
    from smcspo_gym.cli.train import main as train_main

    out = tmp_path / "run"
    args = ["--protocol", "track-v1", "--env", "SCARA-v0", "--timesteps", "24", "--quiet"]
    args += ["--eval-freq", "0", "--set", "episode_seconds=0.5", "--out", str(out)]
    assert train_main([*args, "--action-tau", "0.05", "--estimate-history", "2"]) == 0
    residual = json.loads((out / "config.json").read_text())["residual"]
    assert residual["action_tau"] == 0.05 and residual["estimate_history"] == 2
    entry = tmp_path / "entry"
    run = ["run", f"residual:{out}", "--quick", "--workers", "0", "--out", str(entry), "--quiet"]
    assert score_main(run) == 0
    manifest, rows = read_entry(entry)
    assert manifest["complete"] and all(r["failure"] is None for r in rows)
    assert manifest["hyperparameters"]["residual"]["estimate_history"] == 2
