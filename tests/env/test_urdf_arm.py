"""An arm from any URDF: ``RobotSpec.from_urdf``, ``register_arm``, the nominal models.

The arm of these tests is pybullet_data's KUKA LBR iiwa (``kuka_iiwa/model.urdf``, BSD-licensed,
by R. Krug and T. Stoyanov, AASS Research Center, Orebro University), and small URDFs written
here.
"""

from __future__ import annotations

import math
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet_data
import pytest

import smcspo_gym
from agents import SMCSPO
from smcspo_gym.envs import nominal, robots
from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.envs.tracking import ArmTrackingEnv
from smcspo_gym.sim import simulator

KUKA = str(Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")
KUKA_JOINTS = tuple(f"lbr_iiwa_joint_{k}" for k in range(1, 8))

THREE = """<?xml version="1.0"?>
<robot name="three">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
    <visual><geometry><mesh filename="meshes/l1.obj"/></geometry></visual></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="20" velocity="4"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="4"/>
  </joint>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="flange" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def kuka() -> RobotSpec:
    return RobotSpec.from_urdf(KUKA)


def _three(tmp_path: Path) -> str:
    """THREE in ``tmp_path``, with its mesh (a triangle) beside it."""
    (tmp_path / "meshes").mkdir(exist_ok=True)
    (tmp_path / "meshes" / "l1.obj").write_text("v 0 0 0\nv 0.4 0 0\nv 0 0.05 0\nf 1 2 3\n")
    path = tmp_path / "three.urdf"
    path.write_text(THREE)
    return str(path)


# ---------------------------------------------------------------------------- from_urdf
def test_from_urdf_takes_the_urdfs_joints_and_limits(kuka: RobotSpec) -> None:
    assert kuka.name == "lbr_iiwa" and kuka.joint_names == KUKA_JOINTS
    assert kuka.torque_limit == (300.0,) * 7 and kuka.velocity_limits == (10.0,) * 7
    assert kuka.position_limits[0] == pytest.approx((-2.96705972839, 2.96705972839))
    assert kuka.position_limits[1] == pytest.approx((-2.09439510239, 2.09439510239))
    assert kuka.fixed_joints == () and kuka.home == (0.0,) * 7
    assert kuka.control_hz == 1000.0 and kuka.physics_hz == 10000.0
    assert list(kuka.nominal_models(kuka)) == ["rigid", "diagonal"]


def test_the_default_reference_is_a_cosine_excursion_from_home_within_the_limits(
    kuka: RobotSpec,
) -> None:
    ref = kuka.reference()
    lower, upper = np.array(kuka.position_limits).T
    vmax = np.array(kuka.velocity_limits)
    q0, qd0, _ = ref(0.0)
    np.testing.assert_array_equal(q0, kuka.home)
    np.testing.assert_array_equal(qd0, np.zeros(7))  # from rest
    for t in np.linspace(0.0, 4.0, 81):
        q, qd, _ = ref(t)
        assert np.all(lower < q) and np.all(q < upper)
        assert np.all(np.abs(qd) <= 0.5 * vmax)
    q_far, _, _ = ref(2.0)  # half a period: the far end, 2 x 0.25 rad out
    np.testing.assert_allclose(np.abs(q_far - np.array(kuka.home)), 0.5, atol=1e-12)


def test_non_actuated_joints_are_fixed_and_links_without_inertial_are_massless(
    tmp_path: Path,
) -> None:
    spec = RobotSpec.from_urdf(_three(tmp_path))  # j3 is continuous: fixed by default
    assert spec.joint_names == ("j1", "j2") and spec.fixed_joints == ("j3",)
    assert spec.massless_links == ("tool",)
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        assert env.sim.n == 2
        rigid = env.nominal_models["rigid"]
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = rng.uniform(-1.5, 1.5, 2)
            # PyBullet's plant (its own parser, j3 fixed, the tool massless) is the URDF's.
            np.testing.assert_allclose(env.sim.mass_matrix(q), rigid.inertia(q), atol=1e-12)
    finally:
        env.close()


def test_a_continuous_joint_can_be_actuated_and_has_no_position_limits(tmp_path: Path) -> None:
    spec = RobotSpec.from_urdf(
        _three(tmp_path), joints=("j1", "j2", "j3"), velocity_limit=4.0, torque_limit=5.0
    )
    assert spec.position_limits[2] == (-math.inf, math.inf) and spec.fixed_joints == ()
    env = ArmTrackingEnv(spec)
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (12,)
        assert env.sim.upper[2] == math.inf
        _, _, terminated, _, _ = env.step(np.zeros(3))
        assert not terminated
    finally:
        env.close()


def test_the_fields_override_the_urdf(kuka: RobotSpec) -> None:
    spec = RobotSpec.from_urdf(
        KUKA,
        name="iiwa",
        joints=KUKA_JOINTS,
        torque_limit=[176, 176, 110, 110, 110, 40, 40],
        velocity_limit=1.5,
        position_limits=[(-1.0, 1.0)] * 7,
        viscous=0.5,
        coulomb=2.0,
        armature=0.1,
        control_hz=500.0,
        encoder_counts=4096,
        home=[0.1] * 7,
        lambda_d=20.0,
        robust_gain=100.0,
    )
    assert spec.name == "iiwa" and spec.torque_limit[5] == 40.0 and spec.velocity_limits[3] == 1.5
    assert spec.physics_hz == 5000.0 and spec.encoder_counts == 4096
    np.testing.assert_array_equal(spec.viscous, [0.5] * 7)
    np.testing.assert_array_equal(spec.coulomb, [[2.0, -2.0]] * 7)
    np.testing.assert_array_equal(spec.reflected_inertia, [0.1] * 7)
    assert spec.coulomb_default
    for model in spec.nominal_models(spec).values():
        assert model.default_gains == {"lambda_d": 20.0, "robust_gain": (100.0,) * 7}
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        np.testing.assert_array_equal(env.sim.lower, [-1.0] * 7)
        assert env.control_hz == 500.0 and env.encoder.counts == 4096
    finally:
        env.close()


def _no_pybullet(*args: object, **kwargs: object) -> None:
    raise AssertionError("PyBullet was called")


BAD_FIELDS = {
    "joints": (("lbr_iiwa_joint_1", "elbow"), "joint 'elbow' is not in"),
    "torque_limit": ([300.0] * 6, r"torque_limit must be a number or 7 numbers"),
    "velocity_limit": (-1.0, "velocity_limit must be positive"),
    "position_limits": ([(1.0, -1.0)] * 7, "lower 1 >= upper -1"),
    "viscous": ([-0.1] * 7, "viscous must be >= 0"),
    "coulomb": ([(1.0, 1.0)] * 7, r"coulomb pairs must be \(Tc\+ >= 0, Tc- <= 0\)"),
    "armature": ("heavy", "armature must be a number"),
    "home": ([3.0] * 7, "home of 'lbr_iiwa_joint_1' is 3 rad, not inside its limits"),
    "control_hz": (0.0, "control_hz must be a positive rate"),
    "size": (3, r"unknown from_urdf field\(s\) \['size'\]"),
}


@pytest.mark.parametrize("key", sorted(BAD_FIELDS))
def test_a_bad_field_is_refused_before_any_pybullet_call(
    key: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    value, message = BAD_FIELDS[key]
    monkeypatch.setattr(simulator.bullet_client, "BulletClient", _no_pybullet)
    monkeypatch.setattr(simulator.pybullet, "connect", _no_pybullet)
    with pytest.raises(ValueError, match=message):
        RobotSpec.from_urdf(KUKA, **{key: value})


def test_a_bad_urdf_is_refused_before_any_pybullet_call(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(simulator.bullet_client, "BulletClient", _no_pybullet)
    with pytest.raises(ValueError, match="does not exist"):
        RobotSpec.from_urdf(tmp_path / "missing.urdf")
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot><link name='a'>")
    with pytest.raises(ValueError, match="does not parse"):
        RobotSpec.from_urdf(broken)
    _three(tmp_path)  # its mesh
    unlimited = tmp_path / "unlimited.urdf"
    unlimited.write_text(THREE.replace('effort="10" velocity="4"', 'effort="10"'))
    with pytest.raises(ValueError, match=r"joints \['j2'\] have no <limit velocity>"):
        RobotSpec.from_urdf(unlimited)
    with pytest.raises(ValueError, match="list the joints in the URDF's tree order"):
        RobotSpec.from_urdf(_three(tmp_path), joints=("j2", "j1"))
    with pytest.raises(ValueError, match="joint 'flange' is fixed; only revolute and continuous"):
        RobotSpec.from_urdf(_three(tmp_path), joints=("j1", "flange"))
    (tmp_path / "meshes" / "l1.obj").unlink()
    with pytest.raises(ValueError, match="names the mesh 'meshes/l1.obj', which is not there"):
        RobotSpec.from_urdf(tmp_path / "three.urdf")


# ---------------------------------------------------------------------------- nominal models
def test_the_nominal_models_are_the_urdfs_mass_matrix_its_diagonal_and_a_users(
    tmp_path: Path,
) -> None:
    spec = RobotSpec.from_urdf(KUKA, nominal_models={"unit": _unit_inertia})
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        models = env.unwrapped.nominal_models
        assert list(models) == ["rigid", "diagonal", "unit"]
        assert env.nominal_model is models["rigid"]
        rng = np.random.default_rng(2)
        for _ in range(10):
            q = rng.uniform(-2.0, 2.0, 7)
            m = env.sim.mass_matrix(q)  # the plant's rigid body (no payload, mass_scale 1)
            np.testing.assert_allclose(models["rigid"].inertia(q), m, rtol=0, atol=1e-12)
            np.testing.assert_allclose(models["rigid"].inertia_rows(q.tolist()), m, atol=1e-12)
            home = models["rigid"].inertia(np.zeros(7))
            np.testing.assert_array_equal(models["diagonal"].inertia(q), np.diag(np.diag(home)))
            np.testing.assert_array_equal(models["unit"].inertia(q), np.eye(7))
        for name in models:
            agent = SMCSPO.from_env(env, nominal=name)
            assert agent.nominal_model is models[name]
            assert np.all(agent.gains.k2 >= robots.MIN_ROBUST_GAIN)
            np.testing.assert_allclose(agent.lambda_d, 1000.0 / 15.0)  # eq. (47), 1 ms
    finally:
        env.close()


def _unit_inertia(q: np.ndarray) -> np.ndarray:
    return np.eye(7)


def test_a_users_model_of_the_wrong_shape_is_refused() -> None:
    model = nominal.FunctionInertia(lambda q: np.eye(2), 7, name="small")
    with pytest.raises(ValueError, match=r"'small' must return a finite \(7, 7\)"):
        model.inertia(np.zeros(7))


def test_the_default_robust_gains_bound_the_perturbation_smcspo_meets(kuka: RobotSpec) -> None:
    """The paper's procedure: k2 = 3 x peak |Psi| along the default reference (eq. (9)).

    The predicted peak (exact tracking, from the inverse dynamics) is what the closed loop
    meets: the measured peak of the env's Psi under SMCSPO stays within 5 % of it, so the
    gains bound it with the factor 3 of the design.
    """
    env = ArmTrackingEnv(kuka, episode_seconds=4.0)
    try:
        rigid = env.nominal_models["rigid"]
        predicted = np.array(rigid.default_gains["robust_gain"]) / 3.0
        agent = SMCSPO.from_env(env, nominal="rigid")
        obs, _ = env.reset(seed=0)
        peak = np.zeros(7)
        for _ in range(env.max_episode_steps):
            action, _ = agent.predict(obs)
            obs, _, terminated, _, info = env.step(action)
            assert not terminated
            peak = np.maximum(peak, np.abs(info["perturbation"]))
        np.testing.assert_allclose(peak, predicted, rtol=0.05)
        assert np.all(peak < agent.gains.k2)
    finally:
        env.close()


# ---------------------------------------------------------------------------- register_arm
def test_register_arm_makes_an_id_that_gym_make_builds(kuka: RobotSpec) -> None:
    smcspo_gym.register_arm("TestKuka-v0", kuka, episode_seconds=0.5)
    env = gym.make("TestKuka-v0")
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (28,) and env.unwrapped.spec_robot == kuka
        assert env.spec.max_episode_steps == 500
        clone = pickle.loads(pickle.dumps(env.unwrapped))
        clone.reset(seed=0)
        clone.close()
    finally:
        env.close()
    with pytest.raises(TypeError, match="spec must be a RobotSpec"):
        smcspo_gym.register_arm("TestKuka-v1", KUKA)
    with pytest.raises(ValueError, match="episode_seconds"):
        smcspo_gym.register_arm("TestKuka-v1", kuka, episode_seconds=-1.0)
    assert "TestKuka-v1" not in gym.registry


@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_a_registered_arm_runs_in_fresh_vector_env_workers(kuka: RobotSpec, context: str) -> None:
    """Workers in fresh processes rebuild the arm from the pickled env spec, the same as serial."""
    smcspo_gym.register_arm("TestKukaVec-v0", kuka, replace=True, episode_seconds=0.01)
    actions = 5.0 * np.sin(np.arange(30)[:, None, None] / 5.0 + np.arange(7)) * np.ones((1, 2, 1))
    serial = gym.make_vec("TestKukaVec-v0", num_envs=2, vectorization_mode="sync")
    parallel = gym.make_vec(
        "TestKukaVec-v0",
        num_envs=2,
        vectorization_mode="async",
        vector_kwargs={"context": context},
    )
    try:
        a, _ = serial.reset(seed=3)
        b, _ = parallel.reset(seed=3)
        np.testing.assert_array_equal(a, b)
        for action in actions:
            a, *_ = serial.step(action)
            b, *_ = parallel.step(action)
            np.testing.assert_array_equal(a, b)
    finally:
        serial.close()
        parallel.close()
