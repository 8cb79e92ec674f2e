"""EnvOptions: strict types, clear messages naming the real cause, and an arm built from data."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents import SMCSPO
from smcspo_gym.cli.set_options import parse_set_options
from smcspo_gym.envs.options import OPTIONS, EnvOptions
from smcspo_gym.envs.robots import PUMA560, Camera, RobotSpec
from smcspo_gym.envs.tracking import ArmTrackingEnv
from smcspo_gym.envs.trajectories import Harmonic


# ------------------------------------------------------------------------------- strict types
@pytest.mark.parametrize(
    "options",
    [
        {"control_hz": "600"},
        {"physics_hz": "6000"},
        {"episode_seconds": "8"},
        {"encoder_counts": "5000"},
        {"payload_kg": "2"},
        {"initial_offset": "0.1"},
        {"initial_offset": ["0.1", 0.0, 0.0]},
        {"coulomb_friction": "3"},
        {"tachometer_ripple": "0.05"},
        {"reward_error_scale": "0.01"},
        {"gravity": 1},
        {"control_hz": True},
    ],
    ids=lambda o: f"{next(iter(o))}={next(iter(o.values()))!r}",
)
def test_a_value_of_the_wrong_type_is_refused_naming_the_option(options: dict[str, Any]) -> None:
    name = next(iter(options))
    with pytest.raises(TypeError, match=name) as caught:
        gym.make("PUMA560-v0", **options)
    assert isinstance(caught.value, ValueError)  # also what "bad values raise ValueError" catches


def test_a_string_payload_at_reset_is_refused_and_changes_nothing() -> None:
    env = gym.make("PUMA560-v0")
    try:
        env.reset(seed=0)
        with pytest.raises(TypeError, match="payload_kg must be a number"):
            env.reset(options={"payload_kg": "2"})
        assert env.unwrapped.payload_kg == 0.0
    finally:
        env.close()


def test_reset_options_that_are_not_a_dict_are_refused_as_such() -> None:
    env = gym.make("SCARA-v0")
    try:
        with pytest.raises(TypeError, match=r"reset options must be a dict, got 'notadict'"):
            env.reset(options="notadict")
    finally:
        env.close()


def test_numpy_numbers_are_numbers() -> None:
    opts = EnvOptions.create(PUMA560, control_hz=np.float64(300.0), encoder_counts=np.int64(1000))
    assert opts.control_hz == 300.0 and opts.encoder_counts == 1000.0


def test_options_round_trip_through_their_kwargs() -> None:
    opts = EnvOptions.create(PUMA560, coulomb_friction=2.0, payload_kg=1, initial_offset=0.01)
    assert EnvOptions.create(PUMA560, **opts.as_kwargs()) == opts
    assert opts.coulomb_friction == (2.0, 2.0, 2.0) and opts.n_substeps == 10


def test_the_options_table_documents_every_field_and_feeds_set() -> None:
    fields = set(EnvOptions.__dataclass_fields__)
    assert set(OPTIONS) == fields
    assert all(o.doc and o.type and o.default for o in OPTIONS.values())
    assert parse_set_options(["payload_kg=2", "coulomb_friction=false"]) == {
        "payload_kg": 2,
        "coulomb_friction": False,
    }
    with pytest.raises(ValueError, match="'velocity_sensor' cannot be set with --set"):
        parse_set_options(["velocity_sensor=true"])  # fixed by the agent, not by --set


# --------------------------------------------------------------------- messages naming the cause
def _start_at(q0: float) -> Any:
    return lambda t: (np.array([q0, 0.0, 0.0]), np.zeros(3), np.zeros(3))


def test_a_reference_starting_outside_the_limits_is_blamed_not_the_zero_offset() -> None:
    with pytest.raises(ValueError, match="the reference starts joint1 at 10 rad") as caught:
        gym.make("PUMA560-v0", trajectory=_start_at(10.0))
    assert "initial_offset" not in str(caught.value)


def test_an_offset_that_leaves_the_limits_is_blamed_on_the_offset() -> None:
    with pytest.raises(ValueError, match="initial_offset puts joint1 at 10"):
        gym.make("PUMA560-v0", initial_offset=[10.0, 0.0, 0.0])


def test_a_trajectory_returning_strings_is_named() -> None:
    def words(t: float) -> Any:
        return ["a", "b", "c"], np.zeros(3), np.zeros(3)

    with pytest.raises(ValueError, match=r"trajectory returned q that is not numbers"):
        gym.make("PUMA560-v0", trajectory=words)


def test_a_reference_too_fast_for_the_arm_fails_at_make_saying_so() -> None:
    fast = Harmonic(offset=[0.0] * 3, amplitude=1.0, omega=100.0, phase=0.0)  # qd(0) = 100 rad/s
    with pytest.raises(ValueError, match="beyond the arm's velocity limit.*too fast"):
        gym.make("PUMA560-v0", trajectory=fast)


# ------------------------------------------------------------------------ an arm from data alone
@dataclass(frozen=True)
class PointPendulum:
    """The exact inertia of tests/data/pendulum.urdf about its hinge: m l^2 + I_yy."""

    n_joints: int = 1
    robot: str = "pendulum"
    name: str = "exact"

    def inertia(self, q: np.ndarray) -> np.ndarray:
        return np.array(self.inertia_rows(q))

    def inertia_rows(self, q: Any) -> list[list[float]]:
        return [[1.0 * 0.5**2 + 0.001]]


def pendulum_spec() -> RobotSpec:
    return RobotSpec(
        name="pendulum",
        urdf=str(Path(__file__).parents[1] / "data" / "pendulum.urdf"),
        joint_names=("hinge",),
        payload_link="tip",
        restore_inertia={},
        gear_ratio=(1.0,),
        rotor_inertia=(0.0,),
        viscous_motor=(0.0,),
        coulomb_motor=((0.0, 0.0),),
        torque_limit=(20.0,),
        velocity_limit=50.0,
        control_hz=500.0,
        physics_hz=5000.0,
        encoder_counts=None,
        coulomb_default=False,
        gravity_default=True,
        reference=lambda: Harmonic(offset=0.0, amplitude=0.2, omega=math.pi, phase=math.pi / 2),
        nominal_models=lambda spec: {"exact": PointPendulum()},
        camera=Camera(target=(0.0, 0.0, 1.0), distance=2.0),
        residual_scale=(1.0,),
    )


def test_a_one_joint_arm_built_from_data_alone_has_the_gravity_it_should() -> None:
    """Psi of eq. (2) with the exact nominal inertia is gravity's acceleration m g l cos(q) / I."""
    env = ArmTrackingEnv(pendulum_spec(), viscous_friction=False)
    try:
        obs, info = env.reset(seed=0)
        assert obs.shape == (4,) and env.nominal_model == PointPendulum()
        rng = np.random.default_rng(0)
        for _ in range(50):
            q0 = float(env.sim.state()[0][0])
            obs, _, terminated, _, info = env.step(rng.uniform(-5.0, 5.0, 1))
            q1 = float(info["q"][0])
            expected = (
                9.81
                * 0.5
                * 0.5
                * (math.cos(q0) + math.cos(q1))
                / PointPendulum().inertia_rows(0)[0][0]
            )
            assert not terminated
            assert info["perturbation"][0] == pytest.approx(expected, rel=1e-4)
    finally:
        env.close()


def test_smcspo_tracks_the_one_joint_arm() -> None:
    env = ArmTrackingEnv(pendulum_spec(), episode_seconds=2.0)
    try:
        agent = SMCSPO.from_env(env, nominal="exact", lambda_d=40.0, robust_gain=(100.0,))
        obs, _ = env.reset(seed=0)
        agent.reset()
        errors = []
        for _ in range(env.max_episode_steps):
            action, _ = agent.predict(obs)
            obs, _, terminated, _, info = env.step(action)
            assert not terminated
            errors.append(float(info["q"][0] - info["q_ref"][0]))
        assert np.sqrt(np.mean(np.square(errors[250:]))) < 2e-3  # rad, after the first 0.5 s
    finally:
        env.close()


# ------------------------------------------------------- one home for each default (issue 25)
@pytest.mark.parametrize("robot", ["PUMA560", "SCARA", "Panda"])
def test_each_default_and_its_check_live_in_the_options_table(robot: str) -> None:
    from smcspo_gym.envs.option_table import ROBOT
    from smcspo_gym.envs.robots import ROBOTS

    spec = ROBOTS[robot]
    made = EnvOptions.create(spec).as_kwargs()
    for name, option in OPTIONS.items():
        assert made[name] == option.check(name, option.default_for(spec), spec), name
        if option.value is ROBOT:
            assert option.default == "robot"
            if option.spec_attr is not None:
                assert option.default_for(spec) == getattr(spec, option.spec_attr)
        else:
            assert option.default_for(spec) is option.value
