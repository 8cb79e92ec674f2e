"""URDFs as users bring them (issue 25): ``package://`` meshes, inconsistent inertias, drive
values the explicit step cannot take, and the messages that name what to fix.

The arms are pybullet_data's Franka Panda (``franka_panda/panda.urdf``, Apache-2.0) and KUKA
LBR iiwa (``kuka_iiwa/model.urdf``, BSD), and small URDFs written here.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.envs.tracking import ArmTrackingEnv
from smcspo_gym.sim import urdf as urdf_model

DATA = Path(pybullet_data.getDataPath())
PANDA = str(DATA / "franka_panda" / "panda.urdf")
KUKA = str(DATA / "kuka_iiwa" / "model.urdf")


# ------------------------------------------------------------------ package:// meshes (item 1)
def test_pybullet_datas_panda_with_package_meshes_loads_and_steps() -> None:
    spec = RobotSpec.from_urdf(PANDA, joints=tuple(f"panda_joint{i}" for i in range(1, 8)))
    assert spec.fixed_joints == ("panda_finger_joint1", "panda_finger_joint2")
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        _, _, terminated, _, _ = env.step(np.zeros(spec.n_joints, dtype=np.float32))
        assert not terminated
        assert env.sim.n == 7
    finally:
        env.close()


def test_a_package_mesh_is_resolved_as_pybullet_does_from_the_urdfs_folder_and_its_parents(
    tmp_path: Path,
) -> None:
    (tmp_path / "meshes").mkdir()
    mesh = tmp_path / "meshes" / "l1.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    urdf = tmp_path / "robot" / "urdf" / "arm.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text("<robot/>")
    assert urdf_model.resolve_mesh(urdf, "package://meshes/l1.obj") == str(mesh)
    assert urdf_model.resolve_mesh(urdf, "meshes/l1.obj") == str(mesh)
    assert urdf_model.resolve_mesh(urdf, str(mesh)) == str(mesh)
    assert urdf_model.resolve_mesh(urdf, "package://meshes/l2.obj") is None
    other = tmp_path / "elsewhere"
    (other / "meshes").mkdir(parents=True)
    (other / "meshes" / "l3.obj").write_text("v 0 0 0\n")
    assert urdf_model.resolve_mesh(urdf, "package://meshes/l3.obj", search_paths=[other]) == str(
        other / "meshes" / "l3.obj"
    )


def test_a_missing_package_mesh_is_refused_naming_it(tmp_path: Path) -> None:
    text = (DATA / "franka_panda" / "panda.urdf").read_text()
    (tmp_path / "panda.urdf").write_text(text)  # without its meshes
    with pytest.raises(ValueError, match=r"names the mesh 'package://meshes/.*', which is not"):
        RobotSpec.from_urdf(tmp_path / "panda.urdf")


def test_the_fixed_copy_names_every_mesh_by_its_absolute_path() -> None:
    copy = urdf_model.fixed_copy(PANDA, ("panda_finger_joint1",))
    names = [m.get("filename") for m in ET.parse(copy).iter("mesh")]
    assert names and all(Path(n).is_absolute() and Path(n).is_file() for n in names)
