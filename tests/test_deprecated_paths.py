"""The module paths that moved in 0.2 go on working for one release, with a DeprecationWarning."""

from __future__ import annotations

import importlib
import sys

import pytest

MOVED = {
    "smcspo_gym.env": "smcspo_gym.envs.tracking",
    "smcspo_gym.robots": "smcspo_gym.envs.robots",
    "smcspo_gym.nominal": "smcspo_gym.envs.nominal",
    "smcspo_gym.sensors": "smcspo_gym.envs.sensors",
    "smcspo_gym.trajectories": "smcspo_gym.envs.trajectories",
    "smcspo_gym.wrappers": "smcspo_gym.envs.wrappers",
    "smcspo_gym.options": "smcspo_gym.envs.options",
    "smcspo_gym.linalg": "smcspo_gym.sim.linalg",
    "smcspo_gym.claims": "smcspo_gym.evaluation.claims",
    "smcspo_gym.report": "smcspo_gym.evaluation.report",
    "smcspo_gym.records": "smcspo_gym.evaluation.records",
    "smcspo_gym.figures": "smcspo_gym.evaluation.figures",
    "smcspo_gym.training": "smcspo_gym.rl.train",
    "smcspo_gym.rl_evaluation": "smcspo_gym.rl.evaluate",
    "smcspo_gym.policies": "smcspo_gym.rl.policies",
}


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_path_is_the_new_module_with_a_warning(old: str) -> None:
    if MOVED[old].startswith("smcspo_gym.rl."):
        pytest.importorskip("stable_baselines3")
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=MOVED[old].replace(".", r"\.")):
        module = importlib.import_module(old)
    assert module is importlib.import_module(MOVED[old])


def test_documented_wrapper_path_still_gives_residual_action() -> None:
    sys.modules.pop("smcspo_gym.wrappers", None)
    with pytest.warns(DeprecationWarning):
        from smcspo_gym.wrappers import ResidualAction
    from smcspo_gym.envs.wrappers import ResidualAction as new

    assert ResidualAction is new
