"""URDFs as users bring them (issue 25): ``package://`` meshes, inconsistent inertias, drive
values the explicit step cannot take, and the messages that name what to fix.

The arms are pybullet_data's Franka Panda (``franka_panda/panda.urdf``, Apache-2.0) and KUKA
LBR iiwa (``kuka_iiwa/model.urdf``, BSD), and small URDFs written here.
"""

from __future__ import annotations

import warnings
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


# ------------------------------------------------------- inertias off the triangle (item 2)
def _rotated(moments: tuple[float, float, float]) -> str:
    """``<inertia>`` attributes of principal ``moments`` about axes turned off the link's."""
    r = urdf_model.rpy_matrix((0.3, -0.5, 0.9))
    t = r @ np.diag(moments) @ r.T
    values = (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2])
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    return " ".join(f'{k}="{float(v)!r}"' for k, v in zip(keys, values))


def _two_link(tmp_path: Path, moments: tuple[float, float, float]) -> Path:
    """A two-joint arm whose first link has principal ``moments`` on turned axes."""
    text = f"""<?xml version="1.0"?>
<robot name="cad">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.2 0.01 0"/><mass value="2"/>
    <inertia {_rotated(moments)}/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0.02"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.012" iyz="0" izz="0.011"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="20" velocity="4"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="4"/>
  </joint>
</robot>
"""
    path = tmp_path / "cad.urdf"
    path.write_text(text)
    return path


#: Principal moments that break the triangle inequality by 0.3 %, as CAD exports do.
CAD_MOMENTS = (0.01, 0.01, 0.02006)


def test_an_inertia_off_the_triangle_is_refused_naming_the_option(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"link 'l1' has an inertia .*repair_inertia=True"):
        RobotSpec.from_urdf(_two_link(tmp_path, CAD_MOMENTS))
    with pytest.raises(ValueError, match="repair_inertia must be True or False"):
        RobotSpec.from_urdf(_two_link(tmp_path, CAD_MOMENTS), repair_inertia="yes")


def test_the_consistent_inertia_raises_the_two_smaller_moments_just_enough_axes_kept() -> None:
    r = urdf_model.rpy_matrix((0.3, -0.5, 0.9))
    t = r @ np.diag(CAD_MOMENTS) @ r.T
    six = (t[0, 0], t[0, 1], t[0, 2], t[1, 1], t[1, 2], t[2, 2])
    out, change = urdf_model.consistent_inertia(six)
    fixed = np.array([[out[0], out[1], out[2]], [out[1], out[3], out[4]], [out[2], out[4], out[5]]])
    moments = np.linalg.eigvalsh(fixed)
    np.testing.assert_allclose(moments, [0.01003, 0.01003, 0.02006], rtol=1e-8)
    assert moments[0] + moments[1] >= moments[2]
    # Axes kept: the turned frame still diagonalises the repaired tensor.
    body = r.T @ fixed @ r
    assert np.max(np.abs(body - np.diag(np.diag(body)))) < 1e-15
    assert change == pytest.approx(np.linalg.norm(fixed - t) / np.linalg.norm(t))
    assert 1e-3 < change < 2e-3
    consistent = (0.01, 0.0, 0.0, 0.02, 0.0, 0.02)
    assert urdf_model.consistent_inertia(consistent) == (consistent, 0.0)


def test_a_repaired_inertia_is_what_pybullet_loads_and_what_the_rigid_model_uses(
    tmp_path: Path,
) -> None:
    import pybullet

    with pytest.warns(UserWarning, match=r"repair_inertia: link 'l1'.*relative change of 0\.00"):
        spec = RobotSpec.from_urdf(_two_link(tmp_path, CAD_MOMENTS), repair_inertia=True)
    assert spec.restore_inertia_links == {}
    rigid = spec.nominal_models(spec)["rigid"]
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        sim = env.sim
        loaded = pybullet.getDynamicsInfo(sim.body_id, 0, physicsClientId=sim.client_id)[2]
        assert sorted(loaded) == pytest.approx([0.01003, 0.01003, 0.02006], rel=1e-8)
        for q in ([0.0, 0.0], [0.7, -1.1], [-1.5, 1.9]):
            m_pb = np.array(
                pybullet.calculateMassMatrix(sim.body_id, q, physicsClientId=sim.client_id)
            )
            np.testing.assert_allclose(rigid.inertia(np.array(q)), m_pb, rtol=0, atol=1e-12)
    finally:
        env.close()


# ------------------------------------------------------ the drive the spec declares (item 5)
def test_the_derived_nominal_models_include_the_declared_armature() -> None:
    bare = RobotSpec.from_urdf(KUKA)
    spec = RobotSpec.from_urdf(KUKA, armature=0.05)
    q = np.array([0.3, -0.4, 0.5, 1.0, -0.2, 0.6, 0.1])
    for name in ("rigid", "diagonal"):
        without = bare.nominal_models(bare)[name]
        model = spec.nominal_models(spec)[name]
        np.testing.assert_array_equal(model.inertia(q), without.inertia(q) + 0.05 * np.eye(7))
        assert model.name == name and model.robot == "lbr_iiwa"
        assert model.default_gains["lambda_d"] == without.default_gains["lambda_d"]


def test_smcspo_on_the_default_rigid_model_tracks_an_iiwa_with_armature() -> None:
    """A whole 8 s episode; on ``M(q)`` alone it left the velocity limit at step 2165.

    Measured on ``M(q) + A``: RMS error 2.1e-4 rad, peak 7.1e-4 rad.
    """
    from agents import SMCSPO

    spec = RobotSpec.from_urdf(KUKA, armature=0.05)
    env = ArmTrackingEnv(spec)
    try:
        obs, _ = env.reset(seed=0)
        agent = SMCSPO.from_env(env)
        agent.reset()
        errors = []
        for step in range(8000):
            action, _ = agent.predict(obs)
            obs, _, terminated, _, info = env.step(action)
            assert not terminated, (step, info.get("failure"))
            errors.append(obs[:7] - obs[7:14])
        assert len(errors) == 8000
        assert np.max(np.abs(errors)) < 1e-3
    finally:
        env.close()


def test_viscous_friction_the_explicit_step_cannot_take_is_refused_with_its_bound() -> None:
    # 1e3 N*m*s/rad ended the episode at step 1 at 9254 rad/s; joint 1 sees 0.0485 kg*m^2.
    with pytest.raises(
        ValueError,
        match=r"viscous of 'lbr_iiwa_joint_1' is 1000 N\*m\*s/rad: the explicit friction step "
        r"is unstable at physics_hz=10000 .* bound is viscous < 2 \* inertia / dt_physics = 970\.9",
    ):
        RobotSpec.from_urdf(KUKA, viscous=1e3)
    # Joint 7 sees 9.0e-4 kg*m^2 at home: the bound is 18.03 at 10 kHz, 36.07 at 20 kHz.
    with pytest.raises(ValueError, match=r"'lbr_iiwa_joint_7' .* = 18\.03 N\*m\*s/rad"):
        RobotSpec.from_urdf(KUKA, viscous=[0.0] * 6 + [20.0])
    RobotSpec.from_urdf(KUKA, viscous=[0.0] * 6 + [20.0], physics_hz=20000.0)
    RobotSpec.from_urdf(KUKA, viscous=[0.0] * 6 + [16.0])


def test_the_velocity_limit_failure_says_what_was_seen_and_what_to_check() -> None:
    from smcspo_gym.envs.failures import speed_failure

    text = speed_failure("lbr_iiwa_joint_7", -10.0004, 10.0)
    assert text.startswith("lbr_iiwa_joint_7 speed -10 rad/s exceeds the velocity limit 10 rad/s")
    for what in ("controller", "nominal model", "armature", "drive value", "physics rate"):
        assert what in text
    assert "unstable physics" not in text


# ---------------------------------------------------------------- bad-input messages (item 8)
def _scaled_identity(q: np.ndarray) -> np.ndarray:
    return np.eye(7) * np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -0.01])


def _singular(q: np.ndarray) -> np.ndarray:
    return np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0])


def _asymmetric(q: np.ndarray) -> np.ndarray:
    m = np.eye(7)
    m[0, 6] = 0.5
    return m


@pytest.mark.parametrize(
    ("function", "message"),
    [
        (_singular, r"nominal model 'mine' is singular at the home pose"),
        (_scaled_identity, r"nominal model 'mine' is not positive definite at the home pose"),
        (_asymmetric, r"nominal model 'mine' is not symmetric at the home pose"),
    ],
    ids=["singular", "negative", "asymmetric"],
)
def test_a_custom_nominal_model_is_checked_at_home_naming_it(
    function: object, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        RobotSpec.from_urdf(KUKA, nominal_models={"mine": function})
    with pytest.raises(ValueError, match=message):
        RobotSpec.from_urdf(KUKA, nominal_models={"mine": function}, robust_gain=10.0)


class _Fixed:
    """A user's nominal model: one inertia matrix at every ``q``."""

    def __init__(self, matrix: list[list[float]]) -> None:
        self.matrix = np.array(matrix)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        return self.matrix.copy()


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        ([[1.0, 0.0], [0.0, 0.0]], r"nominal model 'mine' is singular at the home pose"),
        ([[1.0, 0.0], [0.0, -0.01]], r"nominal model 'mine' is not positive definite at the home"),
        ([[1.0, 0.5], [0.0, 1.0]], r"nominal model 'mine' is not symmetric at the home pose"),
    ],
    ids=["singular", "negative", "asymmetric"],
)
def test_a_custom_nominal_model_on_a_hand_built_spec_is_checked_when_the_env_is_built(
    matrix: list[list[float]], message: str
) -> None:
    import dataclasses

    from smcspo_gym.envs import nominal, robots

    def models(spec: RobotSpec) -> dict[str, object]:  # the user's, second after the paper's
        return {"paper": nominal.ScaraInertia(), "mine": _Fixed(matrix)}

    with pytest.raises(ValueError, match=message):
        ArmTrackingEnv(dataclasses.replace(robots.SCARA, nominal_models=models))
    good = {"paper": nominal.ScaraInertia(), "mine": _Fixed([[1.0, 0.1], [0.1, 0.5]])}
    env = ArmTrackingEnv(dataclasses.replace(robots.SCARA, nominal_models=lambda spec: good))
    assert list(env.nominal_models) == ["paper", "mine"]
    env.close()


MASSLESS = """<?xml version="1.0"?>
<robot name="massless">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="l2"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="{effort}" velocity="4"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="{velocity}"/></joint>
</robot>
"""


def test_a_singular_urdf_mass_matrix_names_the_joint_and_the_link_that_move_no_mass(
    tmp_path: Path,
) -> None:
    path = tmp_path / "massless.urdf"
    path.write_text(MASSLESS.format(effort=20, velocity=4))
    with pytest.raises(ValueError, match=r"joint 'j2' moves no mass or inertia: link 'l2'"):
        RobotSpec.from_urdf(path)


def test_a_zero_effort_or_velocity_limit_is_called_zero_not_missing(tmp_path: Path) -> None:
    path = tmp_path / "zero.urdf"
    path.write_text(MASSLESS.format(effort=0, velocity=4))
    with pytest.raises(ValueError, match=r"joints \['j1'\] have <limit effort=\"0\">"):
        RobotSpec.from_urdf(path, torque_limit=None)
    path.write_text(MASSLESS.format(effort=1, velocity=0))
    with pytest.raises(ValueError, match=r"joints \['j2'\] have <limit velocity=\"0\">"):
        RobotSpec.from_urdf(path)


def test_the_rigid_trees_inverse_dynamics_names_a_bad_argument() -> None:
    spec = RobotSpec.from_urdf(KUKA)
    tree = spec.nominal_models(spec)["rigid"].tree
    zero = np.zeros(7)
    for k, name in enumerate(("q", "qd", "qdd")):
        args = [zero, zero, zero]
        args[k] = "abc"
        with pytest.raises(ValueError, match=rf"^{name} must be 7 finite numbers, got 'abc'"):
            tree.inverse_dynamics(*args)
    with pytest.raises(ValueError, match=r"^qd must be 7 finite numbers"):
        tree.inverse_dynamics(zero, np.zeros(6), zero)


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"physics_hz": 1500.0}, r"physics_hz \(1500\) must be a whole multiple of control_hz"),
        ({"control_hz": 1000.0, "physics_hz": 500.0}, r"physics_hz \(500\) must be a whole"),
        ({"tachometer_segments": 0}, r"tachometer_segments must be a whole number >= 1"),
        ({"tachometer_segments": 2.5}, r"tachometer_segments must be a whole number >= 1"),
        ({"tachometer_ripple": -0.1}, r"tachometer_ripple must be a finite number >= 0"),
    ],
    ids=["ratio", "slower", "segments-0", "segments-float", "ripple"],
)
def test_rates_and_the_tachometer_are_checked_in_from_urdf(
    fields: dict[str, object], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        RobotSpec.from_urdf(KUKA, **fields)


# -------------------------------------------------------- register_arm over an id (item 9)
def test_register_arm_over_an_existing_id_warns_as_gymnasium_does() -> None:
    import gymnasium as gym

    import smcspo_gym

    spec = RobotSpec.from_urdf(KUKA)
    try:
        smcspo_gym.register_arm("TestOverride-v0", spec)
        with pytest.warns(UserWarning, match="Overriding environment TestOverride-v0"):
            smcspo_gym.register_arm("TestOverride-v0", spec, episode_seconds=0.5)
        assert gym.spec("TestOverride-v0").kwargs["episode_seconds"] == 0.5
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            smcspo_gym.register_arm("TestOverride-v0", spec, replace=True)
        assert "episode_seconds" not in gym.spec("TestOverride-v0").kwargs
    finally:
        gym.registry.pop("TestOverride-v0", None)


@pytest.mark.parametrize("env_id", ["PUMA560-v0", "SCARA-v0", "Panda-v0"])
def test_register_arm_refuses_a_built_in_id_unless_told_to_replace_it(env_id: str) -> None:
    import gymnasium as gym

    import smcspo_gym

    spec = RobotSpec.from_urdf(KUKA)
    before = gym.spec(env_id)
    registered = dict(gym.registry)  # in its order (the docs' envs table follows it)
    with pytest.raises(ValueError, match=rf"{env_id} is a built-in id .* replace=True"):
        smcspo_gym.register_arm(env_id, spec)
    assert gym.spec(env_id) is before
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            smcspo_gym.register_arm(env_id, spec, replace=True)
        assert gym.spec(env_id).kwargs["robot"] == spec
    finally:
        gym.registry.clear()
        gym.registry.update(registered)
