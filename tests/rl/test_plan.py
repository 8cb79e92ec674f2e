"""The RL layer flows one way: a run's configuration resolved once, a saved run read once.

Issue 25, item 17: ``smcspo-train`` resolves a :class:`TrainConfig` once into a frozen
:class:`~smcspo_gym.rl.plan.TrainPlan` that the envs, the model, the training and the evaluation
read, and loading a saved policy reads its ``config.json`` once
(:class:`~smcspo_gym.rl.run_dir.SavedRun`).
"""

from __future__ import annotations

import dataclasses
import importlib
import json
from pathlib import Path

import gymnasium as gym
import pytest

pytest.importorskip("stable_baselines3")

import smcspo_gym  # noqa: E402, F401 - registers the envs
from smcspo_gym.rl import run_dir  # noqa: E402
from smcspo_gym.rl.plan import TrainPlan, resolve_run  # noqa: E402
from smcspo_gym.rl.policies import TrainedPolicyLoader, load_trained  # noqa: E402
from smcspo_gym.rl.run_dir import SavedRun  # noqa: E402
from smcspo_gym.rl.train import TrainConfig  # noqa: E402

pytestmark = pytest.mark.rl

SHORT = {"episode_seconds": 0.05}


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A pure-RL SAC model of PUMA560-v0 (short episodes) with its config.json."""
    from stable_baselines3 import SAC

    folder = tmp_path_factory.mktemp("model")
    env = gym.make("PUMA560-v0", **SHORT)
    try:
        SAC("MlpPolicy", env, buffer_size=10, device="cpu", seed=0).save(folder / "model.zip")
    finally:
        env.close()
    config = {"algo": "sac", "residual": None, "env_id": "PUMA560-v0", "env_kwargs": SHORT}
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def test_a_run_is_resolved_once_into_a_frozen_plan_and_the_callers_config_is_left_alone(
    tmp_path,
) -> None:
    config = TrainConfig(
        out=str(tmp_path / "run"),
        hold_steps=2,
        env_kwargs={"episode_seconds": 0.25},  # 150 control steps
        verbose=False,
    )
    plan = resolve_run(config)
    assert isinstance(plan, TrainPlan)
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.start = ()  # type: ignore[misc]
    with pytest.raises(TypeError):
        plan.hyperparameters["gamma"] = 0.5  # type: ignore[index]
    # smcspo-ff calibrated once, into the plan's copy of the config
    assert config.base == "smcspo-ff" and config.base_kwargs == {}
    assert len(plan.config.base_kwargs["levels"]) == 3
    assert plan.residual is not None and plan.residual["base_kwargs"] == plan.config.base_kwargs
    assert plan.episode_steps == 75
    assert plan.references[0].name == "paper" and len(plan.references) == 6
    assert plan.hyperparameters["buffer_size"] == 30_000  # min(200 000, timesteps)
    assert plan.checkpoint is None and plan.pure_rl_run is None


def test_a_saved_run_is_read_once_when_the_registry_loads_it(saved: Path, monkeypatch) -> None:
    reads: list[str] = []
    real = run_dir.read_config

    def counting(path):  # type: ignore[no-untyped-def]
        reads.append(str(path))
        return real(path)

    monkeypatch.setattr(run_dir, "read_config", counting)
    env, model = TrainedPolicyLoader("rl").load(str(saved), "PUMA560-v0", dict(SHORT))
    env.close()
    assert reads == [str(saved / "config.json")]
    assert model.observation_space.shape == env.observation_space.shape


def test_load_trained_takes_a_saved_run_read_before(saved: Path) -> None:
    run = SavedRun.open(saved)
    assert run.algo == "sac" and run.residual is None and run.env_id == "PUMA560-v0"
    with pytest.raises(TypeError):
        run.config["algo"] = "ppo"  # type: ignore[index]
    env, model = load_trained(run, "PUMA560-v0", dict(SHORT))
    env.close()
    assert type(model).__name__ == "SAC"


def test_the_names_of_the_split_modules_stay_importable_from_policies_and_train() -> None:
    """rl/policies.py and rl/train.py split by job; each name is the object of its new home."""
    homes = {
        "smcspo_gym.rl.algos": ["ALGOS", "RL_HINT", "algo_class"],
        "smcspo_gym.rl.model_files": [
            "UNTRUSTED_HINT",
            "load_model",
            "pickled_entries",
            "replacements",
        ],
        "smcspo_gym.rl.wrapping": ["wrap_env"],
        "smcspo_gym.rl.run_dir": ["CONFIG_NAME", "MODEL_NAME", "read_config", "resolve_model_path"],
    }
    policies = importlib.import_module("smcspo_gym.rl.policies")
    for home, names in homes.items():
        module = importlib.import_module(home)
        for name in names:
            assert getattr(policies, name) is getattr(module, name), name
    train = importlib.import_module("smcspo_gym.rl.train")
    plan = importlib.import_module("smcspo_gym.rl.plan")
    envs = importlib.import_module("smcspo_gym.rl.envs")
    for name in ("ppo_rollout_warning", "learning_starts_warning", "tensorboard_folder"):
        assert getattr(train, name) is getattr(plan, name), name
    for name in ("RandomPayload", "make_training_env", "training_trajectory", "vec_env"):
        assert getattr(train, name) is getattr(envs, name), name
    assert (
        train.zero_initial_action
        is importlib.import_module("smcspo_gym.rl.algos").zero_initial_action
    )
