"""``envs/robots.py`` split by job (issue 25 item 13): the names stay, the Panda is built lazily,
and specs still pickle into spawned workers."""

from __future__ import annotations

import multiprocessing
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pybullet_data

from smcspo_gym.envs import robots
from smcspo_gym.envs.robots import RobotSpec

KUKA = str(Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")

LAZY = """
import smcspo_gym.sim.urdf as urdf
parsed = []
original = urdf.parse
urdf.parse = lambda path: parsed.append(str(path)) or original(path)
import gymnasium as gym
import smcspo_gym
import smcspo_gym.envs.robots as robots
import smcspo_gym.envs.tracking
assert "Panda-v0" in gym.registry
assert sorted(robots.ROBOTS) == ["PUMA560", "Panda", "SCARA"], sorted(robots.ROBOTS)
assert parsed == [], parsed
assert robots.PANDA.name == "Panda" and robots.ROBOTS["Panda"] is robots.PANDA
assert [p.rsplit("/", 1)[-1] for p in parsed] == ["panda.urdf"], parsed
print("lazy")
"""


def test_importing_the_package_parses_no_urdf_and_the_panda_is_built_once_on_first_use() -> None:
    out = subprocess.run(
        [sys.executable, "-c", LAZY], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("lazy")


def test_every_documented_name_is_importable_from_robots() -> None:
    for name in robots.__all__:
        assert getattr(robots, name) is not None, name
    assert robots.ROBOTS["PUMA560"] is robots.PUMA560 and robots.ROBOTS["SCARA"] is robots.SCARA
    assert robots.urdf_spec(KUKA) == RobotSpec.from_urdf(KUKA)


def _first_observation(spec: RobotSpec) -> list[float]:
    from smcspo_gym.envs.tracking import ArmTrackingEnv

    env = ArmTrackingEnv(spec)
    try:
        obs, _ = env.reset(seed=0)
        return obs.tolist()
    finally:
        env.close()


def test_specs_pickle_into_spawned_workers() -> None:
    specs = [robots.PANDA, RobotSpec.from_urdf(KUKA, armature=0.05, coulomb=1.0)]
    for spec in specs:
        assert pickle.loads(pickle.dumps(spec)) == spec
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        remote = pool.map(_first_observation, specs)
    for spec, obs in zip(specs, remote):
        np.testing.assert_array_equal(obs, _first_observation(spec))
