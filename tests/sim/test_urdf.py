"""The URDF reader and the rigid-body model of an arm's actuated chain (smcspo_gym.sim.urdf).

The rigid-body model (``RigidTree``) is checked against PyBullet, which reads the same file with
its own parser and computes ``M(q)`` and the inverse dynamics with its own Featherstone code:
the two agree to rounding (1e-12 relative) at random poses of every arm here. The compiled mass
matrix (``_rigid.c``) is checked against the numpy reference implementation.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pybullet
import pybullet_data
import pytest

from smcspo_gym.sim import quiet_stdout
from smcspo_gym.sim import urdf as urdf_model
from smcspo_gym.sim.simulator import asset_path

KUKA = str(Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")
BRANCHED = """<?xml version="1.0"?>
<robot name="branched">
  <link name="base"/>
  <link name="a"/>
  <link name="b"><inertial><origin xyz="0.3 0.1 0" rpy="0.2 0.1 0.3"/><mass value="2"/>
    <inertia ixx="0.1" ixy="0.01" ixz="0.02" iyy="0.2" iyz="-0.01" izz="0.25"/></inertial></link>
  <link name="c"><inertial><origin xyz="0 0 0.2"/><mass value="1.5"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
  <link name="d"><inertial><origin xyz="0.1 0 0"/><mass value="0.7"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0.5 0 0" rpy="0.3 -0.2 0.1"/><axis xyz="0 1 1"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0.4 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="3"/></joint>
  <joint name="fix" type="fixed"><parent link="c"/><child link="d"/>
    <origin xyz="0 0.2 0.1" rpy="0.5 0 0"/></joint>
</robot>
"""


def _branched(tmp_path: Path) -> str:
    path = tmp_path / "branched.urdf"
    path.write_text(BRANCHED)
    return str(path)


def _pybullet(path: str, doc: urdf_model.Urdf) -> tuple[int, int]:
    """The URDF in a fresh DIRECT client, massless links made massless, as the simulator does."""
    with quiet_stdout():
        cid = pybullet.connect(pybullet.DIRECT)
        body = pybullet.loadURDF(
            path, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid
        )
    links = {
        pybullet.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j
        for j in range(pybullet.getNumJoints(body, physicsClientId=cid))
    }
    for name in doc.massless_links:
        pybullet.changeDynamics(body, links[name], mass=0.0, physicsClientId=cid)
        pybullet.changeDynamics(
            body, links[name], localInertiaDiagonal=[0, 0, 0], physicsClientId=cid
        )
    for name, diagonal in doc.triangle_violations().items():
        pybullet.changeDynamics(
            body, links[name], localInertiaDiagonal=list(diagonal), physicsClientId=cid
        )
    pybullet.setGravity(0, 0, -9.81, physicsClientId=cid)
    return cid, body


CASES = {
    "kuka": (KUKA, None),
    "puma": (asset_path("puma560.urdf"), None),
    "scara": (asset_path("scara.urdf"), None),
    "branched": ("branched", ("j1", "j2", "j3")),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_rigid_tree_equals_pybullet(case: str, tmp_path: Path) -> None:
    path, joints = CASES[case]
    if path == "branched":
        path = _branched(tmp_path)
    doc = urdf_model.parse(path)
    joints = joints or tuple(j.name for j in doc.joints if j.type == "revolute")
    tree = urdf_model.RigidTree.build(doc, joints)
    cid, body = _pybullet(path, doc)
    try:
        rng = np.random.default_rng(3)
        for _ in range(10):
            q, qd, qdd = rng.uniform(-1.5, 1.5, (3, tree.n))
            m_pb = np.array(pybullet.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
            tau_pb = np.array(
                pybullet.calculateInverseDynamics(
                    body, q.tolist(), qd.tolist(), qdd.tolist(), physicsClientId=cid
                )
            )
            scale = np.abs(m_pb).max()
            np.testing.assert_allclose(tree.mass_matrix_numpy(q), m_pb, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(tree.mass_matrix(q), m_pb, rtol=0, atol=1e-12 * scale)
            np.testing.assert_allclose(
                tree.inverse_dynamics(q, qd, qdd), tau_pb, rtol=0, atol=1e-12 * np.abs(tau_pb).max()
            )
    finally:
        pybullet.disconnect(physicsClientId=cid)


def test_the_compiled_mass_matrix_is_built_and_agrees_with_numpy() -> None:
    doc = urdf_model.parse(KUKA)
    tree = urdf_model.RigidTree.build(doc, doc.joint_names)
    assert tree.compiled, "smcspo_gym.sim._rigid is not built"
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-3, 3, 7)
        reference = tree.mass_matrix_numpy(q)
        np.testing.assert_allclose(tree.mass_matrix(q), reference, rtol=0, atol=1e-14)
        np.testing.assert_allclose(tree.mass_matrix(q.tolist()), reference, rtol=0, atol=1e-14)
        np.testing.assert_allclose(tree.mass_matrix_rows(q.tolist()), reference, rtol=0, atol=1e-14)
    clone = pickle.loads(pickle.dumps(tree))
    assert clone == tree and clone.compiled
    np.testing.assert_array_equal(clone.mass_matrix(q), tree.mass_matrix(q))


def test_the_tree_order_and_the_links_without_inertial(tmp_path: Path) -> None:
    doc = urdf_model.parse(_branched(tmp_path))
    assert doc.joint_names == ("j1", "j2", "j3", "fix")
    assert doc.massless_links == ("a",)
    assert doc.joint("j2").type == "continuous"
    assert doc.joint("j2").axis == pytest.approx((0.0, 2**-0.5, 2**-0.5))


BAD = {
    "<robot": "does not parse as XML",
    "<robt name='x'><link name='a'/></robt>": "not <robot>",
    "<robot name='x'/>": "has no <link>",
    "<robot><link name='a'/><link name='a'/></robot>": "two links called 'a'",
    "<robot><link name='a'/><link name='b'/></robot>": "must have one root link",
    "<robot><link name='a'/><link name='b'/><joint name='j' type='revolute'><parent link='a'/>"
    "<child link='b'/></joint></robot>": "revolute but has no <limit>",
    "<robot><link name='a'/><link name='b'/><joint name='j' type='hinge'><parent link='a'/>"
    "<child link='b'/></joint></robot>": "has type 'hinge'",
    "<robot><link name='a'/><joint name='j' type='fixed'><parent link='a'/>"
    "<child link='c'/></joint></robot>": "names the link 'c', which is not there",
    "<robot><link name='a'><inertial><mass value='-1'/></inertial></link></robot>": "negative mass",
    "<robot><link name='a'><inertial><mass value='x'/></inertial></link></robot>": "not a number",
    "<robot><link name='a'/><link name='b'/><joint name='j' type='revolute'><parent link='a'/>"
    "<child link='b'/><limit lower='1' upper='-1'/></joint></robot>": "above upper",
    "<robot><link name='a'/><link name='b'/><joint name='j' type='fixed'><parent link='a'/>"
    "<child link='b'/><origin xyz='1 2'/></joint></robot>": "must be 3 finite numbers",
}


@pytest.mark.parametrize("text", sorted(BAD))
def test_a_bad_urdf_is_refused_naming_the_fault(text: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match=BAD[text].replace("(", r"\(").replace(")", r"\)")):
        urdf_model.parse(path)


def test_a_missing_urdf_is_refused() -> None:
    with pytest.raises(ValueError, match="does not exist"):
        urdf_model.parse("/nonexistent/arm.urdf")
