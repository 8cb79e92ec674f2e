"""The module paths that moved in 0.2 go on working for one release, with a DeprecationWarning.

They are served from one table, ``smcspo_gym._deprecated.MOVED``, by one import hook.
"""

from __future__ import annotations

import importlib
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

import smcspo_gym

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


def test_the_alias_table_is_the_one_place_and_no_old_path_is_a_file() -> None:
    from smcspo_gym import _deprecated

    assert _deprecated.MOVED == MOVED
    root = Path(smcspo_gym.__file__).parent
    for old, new in MOVED.items():
        name = old.rpartition(".")[2]
        assert not (root / f"{name}.py").exists() and not (root / name).exists(), old
        # every target is a real module of the source tree, not another alias
        assert importlib.util.find_spec(new).origin.startswith(str(root)), new  # type: ignore[union-attr]
        assert importlib.util.find_spec(old) is not None, old


ALIAS_SCRIPT = r"""
import importlib, pickle, sys, warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    import smcspo_gym.env                                   # line 5: the statement form
    import smcspo_gym.env as again                          # found in sys.modules: no warning
    from smcspo_gym.robots import RobotSpec                 # line 7: from-import
    robots = importlib.import_module("smcspo_gym.robots")   # already imported: no warning
    spec_class = pickle.loads(b"csmcspo_gym.nominal\nPumaSlenderRod\n.")  # a pickle's old path
import smcspo_gym.envs.tracking as tracking, smcspo_gym.envs.robots as new_robots
import smcspo_gym.envs.nominal as new_nominal
assert smcspo_gym.env is tracking and again is tracking, "the old module is the new one"
assert sys.modules["smcspo_gym.env"] is tracking
assert robots is new_robots and RobotSpec is new_robots.RobotSpec
assert spec_class is new_nominal.PumaSlenderRod
assert tracking.__spec__.name == "smcspo_gym.envs.tracking", "the new module is untouched"
assert tracking.__name__ == "smcspo_gym.envs.tracking"
found = [(str(w.message).split(" ")[0], w.category.__name__, w.lineno) for w in caught]
print(found)
assert found == [
    ("smcspo_gym.env", "DeprecationWarning", 5),
    ("smcspo_gym.robots", "DeprecationWarning", 7),
    ("smcspo_gym.nominal", "DeprecationWarning", found[2][2]),
], found
assert all(w.filename == "<string>" for w in caught[:2]), [w.filename for w in caught]
"""


def test_each_old_path_warns_once_at_the_import_and_gives_the_new_module_object() -> None:
    """A fresh interpreter: the statement, from-import, import_module and pickle forms."""
    proc = subprocess.run(
        [sys.executable, "-c", ALIAS_SCRIPT], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_a_missing_module_near_an_old_path_is_still_an_import_error() -> None:
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("smcspo_gym.env_does_not_exist")
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("smcspo_gym.env.nothing")
