"""The default residual scale lets a residual explore: random residuals survive training episodes.

Issue 25, item 3: with the Panda's earlier default (a tenth of its torque limits, 1.2 N*m on the
wrist) every training episode ended after about two agent steps, joint 7 past its velocity
limit. The default is now derived from the joints (:mod:`smcspo_gym.envs.residual_scale`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from smcspo_gym import ALL_ENV_IDS  # noqa: E402
from smcspo_gym.envs.residual_scale import (  # noqa: E402
    SPEED_FRACTION,
    TORQUE_FRACTION,
    default_residual_scale,
)
from smcspo_gym.envs.robots import PUMA560, SCARA  # noqa: E402
from smcspo_gym.rl.config import TrainConfig, robot_spec  # noqa: E402
from smcspo_gym.rl.evaluate import start_pose  # noqa: E402
from smcspo_gym.rl.train import make_training_env, short_episodes_warning  # noqa: E402

pytestmark = pytest.mark.rl

EPISODES = 10


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ALL_ENV_IDS)
def test_uniform_random_residuals_at_the_default_scale_survive_whole_training_episodes(
    env_id: str, tmp_path
) -> None:
    """smcspo-train's own training env (default base, hold, 8 s episode, random references and
    payloads), with uniform random residuals across the default scale: no episode ends early."""
    config = TrainConfig(env_id=env_id, out=str(tmp_path / "run"), verbose=False)
    env = make_training_env(config, start_pose(env_id, config.env_kwargs))
    full = math.ceil(env.unwrapped.max_episode_steps / config.hold_steps)
    assert full >= 480  # the whole 8 s episode, in agent steps (PUMA: 4800 control steps / 10)
    env.action_space.seed(0)
    lengths, failures = [], []
    try:
        for episode in range(EPISODES):
            env.reset(seed=episode)
            steps, terminated, truncated, info = 0, False, False, {}
            while not (terminated or truncated):
                _, _, terminated, truncated, info = env.step(env.action_space.sample())
                steps += 1
            lengths.append(steps)
            failures.append(info.get("failure"))
    finally:
        env.close()
    assert lengths == [full] * EPISODES, (config.scale, lengths, failures)


def test_the_paper_arms_keep_their_calibrated_scales() -> None:
    assert PUMA560.residual_scale == (30.0, 15.0, 8.0)
    assert SCARA.residual_scale == (10.0, 10.0)
    assert TrainConfig().scale == (30.0, 15.0, 8.0)


def test_the_panda_default_is_derived_from_its_joints_and_keeps_the_wrist_below_the_old_default():
    panda = robot_spec("Panda-v0")
    model = panda.nominal_models(panda)["rigid"]
    m = np.asarray(model.inertia(np.array(panda.home)))
    derived = default_residual_scale(m, panda.velocity_limits, panda.control_hz, panda.torque_limit)
    assert panda.residual_scale == tuple(derived.tolist())
    assert TrainConfig(env_id="Panda-v0").scale == panda.residual_scale
    # the bound: all residuals together change no joint's speed by more than SPEED_FRACTION of
    # its limit in one control step
    change = np.abs(np.linalg.inv(m)) @ derived / panda.control_hz
    assert np.all(change <= SPEED_FRACTION * np.array(panda.velocity_limits) * (1 + 1e-12))
    assert panda.residual_scale[6] < 0.1 * 1.2  # the wrist: a tenth of the earlier 1.2 N*m


def test_a_decoupled_arm_gets_its_own_inertia_times_its_speed_budget() -> None:
    m = np.diag([2.0, 0.5])
    scale = default_residual_scale(m, (3.0, 4.0), 100.0, (1e6, 1e6))
    expected = SPEED_FRACTION * np.array([3.0 * 2.0, 4.0 * 0.5]) * 100.0 / 2
    np.testing.assert_allclose(scale, expected, rtol=1e-12)
    # the armature adds to the inertia; the torque limits cap the scale
    with_armature = default_residual_scale(m, (3.0, 4.0), 100.0, (1e6, 1e6), armature=(1.0, 0.0))
    np.testing.assert_allclose(with_armature, expected * [1.5, 1.0], rtol=1e-12)
    capped = default_residual_scale(m, (3.0, 4.0), 100.0, (0.1, 1e6))
    assert capped[0] == TORQUE_FRACTION * 0.1 and capped[1] == scale[1]


def test_coupling_lowers_the_scale_of_the_joint_that_swings_the_other() -> None:
    light = np.diag([1.0, 0.01])
    coupled = np.array([[1.0, 0.09], [0.09, 0.01]])  # positive definite: 0.09**2 < 0.01
    a = default_residual_scale(light, (1.0, 1.0), 100.0, (1e6, 1e6))
    b = default_residual_scale(coupled, (1.0, 1.0), 100.0, (1e6, 1e6))
    assert b[0] < a[0] / 5


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.eye(2), (1.0,), 100.0, (1.0, 1.0)), "inertia must be"),
        ((np.eye(2), (1.0, -1.0), 100.0, (1.0, 1.0)), "velocity_limit must be positive"),
        ((np.eye(2), (1.0, 1.0), 0.0, (1.0, 1.0)), "control_hz must be positive"),
        ((-np.eye(2), (1.0, 1.0), 100.0, (1.0, 1.0)), "positive definite"),
    ],
)
def test_bad_input_is_a_clear_error(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        default_residual_scale(*args)


def test_short_training_episodes_warn_with_the_mean_and_the_scale() -> None:
    config = TrainConfig(env_id="Panda-v0", scale=(1.2,))
    message = short_episodes_warning(config, [2, 2, 3, 1], 800)
    assert message is not None
    assert "2 agent steps" in message and "800" in message and "--scale" in message
    assert short_episodes_warning(config, [80, 80], 800) is None  # a tenth: no warning
    assert short_episodes_warning(config, [], 800) is None  # no episode ended


@pytest.mark.slow
def test_a_run_whose_training_episodes_end_early_warns(tmp_path) -> None:
    """The Panda with its earlier default scale (a tenth of the torque limits): the episodes end
    after a few agent steps, and the run says so."""
    from smcspo_gym.rl.train import train

    config = TrainConfig(
        env_id="Panda-v0",
        base="smcspo",
        scale=(8.7, 8.7, 8.7, 8.7, 1.2, 1.2, 1.2),
        out=str(tmp_path / "run"),
        timesteps=200,
        env_kwargs={"episode_seconds": 0.5},  # 50 agent steps a whole episode
        checkpoint_freq=1_000,
        eval_freq=0,
        progress_bar=False,
        verbose=False,
        hyperparameters={"learning_starts": 100, "batch_size": 32},
    )
    with pytest.warns(UserWarning, match=r"training episodes averaged \d+ agent steps of the 50"):
        result = train(config)
    assert result["status"] == "done" and result["timesteps"] == 200
