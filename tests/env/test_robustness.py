"""Envs and agents: bad input fails loudly with a clear error, never silently.

- Actions: non-finite -> ValueError naming the joint; wrong shape or dtype -> ValueError with the
  expected shape; out of range -> clipped and reported in ``info["torque"]``; property tests.
- Options: nonsensical ones raise ValueError naming the option and its range at ``gym.make``.
- Unstable physics ends the episode (``terminated``, ``info["failure"]``): no raise, no NaN.
- Agents: ``predict`` before ``reset``; wrong sizes; SMC/CTM on a position-only observation.

A rejected call must also leave the env or agent as it was: each error test checks that the
next valid call gives exactly what a fresh env or agent gives.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import smcspo_gym
from agents import CTM, SMC, SMCSPO
from smcspo_gym.envs import robots
from smcspo_gym.envs.tracking import ArmTrackingEnv

ENV_IDS = smcspo_gym.ENV_IDS
N_JOINTS = {"PUMA560-v0": 3, "SCARA-v0": 2}


def _n(env: gym.Env) -> int:
    return env.unwrapped.spec_robot.n_joints


def _joint_names(env: gym.Env) -> tuple[str, ...]:
    return env.unwrapped.spec_robot.joint_names


@pytest.fixture(scope="module")
def envs() -> Iterator[dict[str, gym.Env]]:
    """One ``gym.make`` env per id, shared by the module (each test resets what it uses)."""
    made = {env_id: gym.make(env_id) for env_id in ENV_IDS}
    yield made
    for env in made.values():
        env.close()


@pytest.fixture(scope="module")
def fresh_envs() -> Iterator[dict[str, gym.Env]]:
    """A second env per id, the reference that a rejected call must not have diverged from."""
    made = {env_id: gym.make(env_id) for env_id in ENV_IDS}
    yield made
    for env in made.values():
        env.close()


def _first_step(env: gym.Env, action: np.ndarray) -> tuple[Any, ...]:
    env.reset(seed=0)
    return env.step(action)


def _assert_same_step(got: tuple[Any, ...], expected: tuple[Any, ...]) -> None:
    obs, reward, terminated, truncated, info = got
    np.testing.assert_array_equal(obs, expected[0])
    assert reward == expected[1]
    assert (terminated, truncated) == expected[2:4]
    assert info["time"] == expected[4]["time"]
    np.testing.assert_array_equal(info["torque"], expected[4]["torque"])


# ---------------------------------------------------------------------------- actions
@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_action_names_the_joint_and_changes_nothing(
    envs: dict[str, gym.Env], fresh_envs: dict[str, gym.Env], env_id: str, bad: float
) -> None:
    env = envs[env_id]
    n, names = _n(env), _joint_names(env)
    env.reset(seed=0)
    for j in range(n):
        action = np.zeros(n)
        action[j] = bad
        with pytest.raises(ValueError) as excinfo:
            env.step(action)
        message = str(excinfo.value)
        assert names[j] in message
        assert all(other not in message for other in names if other != names[j])
    valid = np.full(n, 1.0)
    _assert_same_step(env.step(valid), _first_step(fresh_envs[env_id], valid))


WRONG_SHAPES = {
    "one-more": lambda n: np.zeros(n + 1),
    "one-less": lambda n: np.zeros(n - 1),
    "row": lambda n: np.zeros((1, n)),
    "column": lambda n: np.zeros((n, 1)),
    "scalar": lambda n: 0.0,
    "empty": lambda n: [],
    "none": lambda n: None,
}
WRONG_TYPES = {
    "text": lambda n: "torque",
    "dict": lambda n: {"joint1": 1.0},
    "object": lambda n: object(),
    "text-array": lambda n: np.array(["a"] * n),
    "ragged": lambda n: [[1.0], [1.0, 2.0]] + [0.0] * (n - 2),
}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "make_action",
    [*WRONG_SHAPES.values(), *WRONG_TYPES.values()],
    ids=[*WRONG_SHAPES, *WRONG_TYPES],
)
def test_wrong_shape_or_type_gives_the_expected_shape(
    envs: dict[str, gym.Env], fresh_envs: dict[str, gym.Env], env_id: str, make_action: Any
) -> None:
    env = envs[env_id]
    n = _n(env)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=rf"\({n},\)"):
        env.step(make_action(n))
    valid = np.full(n, -1.0)
    _assert_same_step(env.step(valid), _first_step(fresh_envs[env_id], valid))


@pytest.mark.parametrize(
    "make_action",
    [lambda n: np.full(n, 1.0 + 2.0j), lambda n: np.array(["1.5"] * n)],
    ids=["complex", "numeric-strings"],
)
def test_non_real_dtype_is_rejected(envs: dict[str, gym.Env], make_action: Any) -> None:
    env = envs["PUMA560-v0"]
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(3,\)"):
        env.step(make_action(3))


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("dtype", [np.float32, np.int64, np.int32])
def test_real_dtypes_are_accepted_as_float64(
    envs: dict[str, gym.Env], fresh_envs: dict[str, gym.Env], env_id: str, dtype: type
) -> None:
    n = N_JOINTS[env_id]
    action = np.arange(1, n + 1).astype(dtype)
    got = _first_step(envs[env_id], action)
    assert got[4]["torque"].dtype == np.float64
    _assert_same_step(got, _first_step(fresh_envs[env_id], action.astype(np.float64)))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_out_of_range_torque_is_clipped_and_reported(
    envs: dict[str, gym.Env], fresh_envs: dict[str, gym.Env], env_id: str
) -> None:
    env = envs[env_id]
    limit = env.unwrapped.torque_limit
    n = len(limit)
    factor = np.array([10.0, -3.0, 1e9])[:n]
    action = factor * limit
    original = action.copy()
    clipped = np.sign(factor) * limit
    got = _first_step(env, action)
    np.testing.assert_array_equal(got[4]["torque"], clipped)
    np.testing.assert_array_equal(action, original)  # the caller's array is not modified
    _assert_same_step(got, _first_step(fresh_envs[env_id], clipped))
    inside = 0.5 * limit * np.array([1.0, -1.0, 0.3])[:n]
    np.testing.assert_array_equal(_first_step(env, inside)[4]["torque"], inside)


def _action_strategy(n: int, limit: float) -> st.SearchStrategy[np.ndarray]:
    any_float = st.floats(allow_nan=True, allow_infinity=True, width=64)
    in_range = st.floats(-2.0 * limit, 2.0 * limit)
    return st.one_of(
        hnp.arrays(np.float64, (n,), elements=in_range),
        hnp.arrays(np.float64, (n,), elements=any_float),
        hnp.arrays(
            np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=n + 1), elements=any_float
        ),
    )


def _valid(action: np.ndarray, n: int) -> bool:
    return action.shape == (n,) and bool(np.all(np.isfinite(action)))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_actions_never_put_nan_into_an_observation(
    envs: dict[str, gym.Env], env_id: str
) -> None:
    env = envs[env_id]
    n = _n(env)
    limit = env.unwrapped.torque_limit

    @settings(
        max_examples=40,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(st.lists(_action_strategy(n, float(limit.max())), min_size=1, max_size=8))
    def check(actions: list[np.ndarray]) -> None:
        obs, _ = env.reset(seed=0)
        assert np.all(np.isfinite(obs))
        for action in actions:
            try:
                obs, reward, terminated, truncated, info = env.step(action)
            except ValueError:
                assert not _valid(action, n)
                continue
            assert _valid(action, n)
            assert obs.shape == env.observation_space.shape
            assert np.all(np.isfinite(obs))
            assert math.isfinite(reward)
            np.testing.assert_array_equal(info["torque"], np.clip(action, -limit, limit))
            if terminated or truncated:
                assert "failure" in info or truncated
                env.reset(seed=0)

    check()


def _unstable_env(torque: float, **kwargs: Any) -> ArmTrackingEnv:
    spec = dataclasses.replace(robots.PUMA560, torque_limit=(torque,) * 3)
    return ArmTrackingEnv(spec, **kwargs)


def test_random_huge_torques_terminate_cleanly() -> None:
    env = _unstable_env(1e12)
    try:
        magnitude = st.floats(0.0, 12.0).map(lambda e: 10.0**e)
        torque = st.tuples(magnitude, st.sampled_from([-1.0, 1.0])).map(lambda ms: ms[0] * ms[1])

        @settings(max_examples=25, deadline=None)
        @given(st.lists(st.lists(torque, min_size=3, max_size=3), min_size=1, max_size=15))
        def check(actions: list[list[float]]) -> None:
            obs, _ = env.reset(seed=0)
            for action in actions:
                previous = obs
                obs, reward, terminated, truncated, info = env.step(np.array(action))
                assert np.all(np.isfinite(obs)) and math.isfinite(reward)
                assert not truncated
                if terminated:
                    assert info["failure"]
                    np.testing.assert_array_equal(obs, previous)
                    return

        check()
    finally:
        env.close()


# ---------------------------------------------------------------------------- unstable physics
UNSTABLE = {
    "puma-1e6": (lambda: _unstable_env(1e6), np.full(3, 1e6)),
    "puma-1e300": (lambda: _unstable_env(1e300), np.full(3, 1e300)),
    "puma-no-gravity-one-joint": (
        lambda: _unstable_env(1e5, gravity=False, coulomb_friction=False),
        np.array([0.0, 0.0, 1e5]),
    ),
    "scara-1e9": (
        lambda: ArmTrackingEnv(dataclasses.replace(robots.SCARA, torque_limit=(1e9, 1e9))),
        np.array([1e9, -1e9]),
    ),
}


@pytest.mark.parametrize("case", UNSTABLE.values(), ids=UNSTABLE.keys())
def test_unstable_physics_terminates_with_a_failure(case: Any) -> None:
    make, action = case
    env = make()
    try:
        first, _ = env.reset(seed=0)
        obs = first
        for _ in range(100):
            previous = obs
            obs, reward, terminated, truncated, info = env.step(action)
            assert np.all(np.isfinite(obs)) and math.isfinite(reward)
            for key, value in info.items():
                if isinstance(value, np.ndarray | float):
                    assert not np.any(np.isnan(value)), key
            if terminated:
                break
        assert terminated and not truncated
        assert isinstance(info["failure"], str) and info["failure"]
        np.testing.assert_array_equal(obs, previous)  # the last valid observation
        with pytest.raises(RuntimeError, match="reset"):
            env.step(action)
        again, _ = env.reset(seed=0)
        np.testing.assert_array_equal(again, first)
    finally:
        env.close()


def test_a_joint_past_its_velocity_limit_ends_the_episode_saying_what_to_check() -> None:
    from smcspo_gym.envs.failures import speed_failure

    spec = dataclasses.replace(robots.SCARA, torque_limit=(1e3, 1e3))
    env = ArmTrackingEnv(spec)
    try:
        env.reset(seed=0)
        for _ in range(1, 51):
            _, _, terminated, _, info = env.step(np.full(2, 1e3))
            if terminated:
                break
        assert terminated, "1000 N*m on the SCARA leaves the velocity limit within 50 steps"
        qd = env.sim.state()[1]  # what was seen: the joint state the physics ended on
        vmax = np.array(spec.velocity_limits)
        j = int(np.argmax(np.abs(qd) > vmax))
        expected = speed_failure(spec.joint_names[j], float(qd[j]), float(vmax[j]))
        assert info["failure"] == expected
        assert "nominal model" in info["failure"] and "unstable physics" not in info["failure"]
    finally:
        env.close()


def test_failure_step_info_is_finite() -> None:
    env = _unstable_env(1.7e308)
    try:
        env.reset(seed=0)
        _, _, terminated, _, info = env.step(np.full(3, 1.7e308))
        assert terminated
        assert np.all(np.isfinite(info["perturbation"]))
    finally:
        env.close()


# ---------------------------------------------------------------------------- options
def _traj(shape_q: tuple[int, ...], n_out: int = 3, value: float = 0.0) -> Any:
    def trajectory(t: float) -> tuple[np.ndarray, ...]:
        return tuple(np.full(shape_q, value) for _ in range(n_out))

    return trajectory


BAD_OPTIONS = {
    "control_hz=0": ("PUMA560-v0", {"control_hz": 0}, r"control_hz.*> 0"),
    "control_hz<0": ("SCARA-v0", {"control_hz": -1000.0}, r"control_hz.*> 0"),
    "control_hz=nan": ("PUMA560-v0", {"control_hz": math.nan}, r"control_hz.*> 0"),
    "control_hz=inf": ("PUMA560-v0", {"control_hz": math.inf}, r"control_hz.*> 0"),
    "control_hz=text": ("PUMA560-v0", {"control_hz": "fast"}, r"control_hz must be a number"),
    "physics_hz=0": ("PUMA560-v0", {"physics_hz": 0}, r"physics_hz.*> 0"),
    "physics-not-multiple": ("PUMA560-v0", {"physics_hz": 1000}, r"physics_hz.*multiple of"),
    "physics-below-control": ("PUMA560-v0", {"physics_hz": 300}, r"physics_hz.*multiple of"),
    "control-not-divisor": ("SCARA-v0", {"control_hz": 3000}, r"physics_hz.*multiple of"),
    "payload<0": ("PUMA560-v0", {"payload_kg": -1.0}, r"payload_kg.*>= 0"),
    "payload-tiny<0": ("SCARA-v0", {"payload_kg": -1e-9}, r"payload_kg.*>= 0"),
    "payload=nan": ("PUMA560-v0", {"payload_kg": math.nan}, r"payload_kg.*>= 0"),
    "encoder<0": ("PUMA560-v0", {"encoder_counts": -5000}, r"encoder_counts.*> 0"),
    "encoder=0": ("SCARA-v0", {"encoder_counts": 0}, r"encoder_counts.*> 0"),
    "episode=0": ("PUMA560-v0", {"episode_seconds": 0.0}, r"episode_seconds.*> 0"),
    "coulomb<0": ("PUMA560-v0", {"coulomb_friction": -1.0}, r"coulomb_friction.*>= 0"),
    "ripple<0": ("PUMA560-v0", {"tachometer_ripple": -0.05}, r"tachometer_ripple.*>= 0"),
    "trajectory-n": ("PUMA560-v0", {"trajectory": _traj((2,))}, r"trajectory.*\(3,\)"),
    "trajectory-2d": ("SCARA-v0", {"trajectory": _traj((2, 1))}, r"trajectory.*\(2,\)"),
    "trajectory-pair": (
        "PUMA560-v0",
        {"trajectory": _traj((3,), 2)},
        r"trajectory.*\(q, qd, qdd\)",
    ),
    "trajectory-scalar": ("SCARA-v0", {"trajectory": lambda t: 0.0}, r"trajectory.*\(q, qd, qdd\)"),
    "trajectory-nan": (
        "PUMA560-v0",
        {"trajectory": _traj((3,), 3, math.nan)},
        r"trajectory.*non-finite",
    ),
    "trajectory-not-callable": (
        "PUMA560-v0",
        {"trajectory": [0.0, 0.0, 0.0]},
        r"trajectory.*callable",
    ),
    "render-unknown": ("PUMA560-v0", {"render_mode": "video"}, r"render_mode.*'rgb_array'"),
    "render-case": ("SCARA-v0", {"render_mode": "RGB_ARRAY"}, r"render_mode.*'rgb_array'"),
    "robot-unknown": ("PUMA560-v0", {"robot": "PUMA600"}, r"robot must be one of"),
}


@pytest.mark.parametrize("case", BAD_OPTIONS.values(), ids=BAD_OPTIONS.keys())
def test_nonsensical_option_fails_at_make_naming_it(case: tuple[str, dict[str, Any], str]) -> None:
    env_id, options, pattern = case
    with pytest.raises(ValueError, match=pattern):
        gym.make(env_id, **options)


def test_human_render_without_display_fails_at_make(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(ValueError, match=r"render_mode='human'.*DISPLAY.*'rgb_array'"):
        gym.make("PUMA560-v0", render_mode="human")


def test_initial_offset_beyond_the_joint_limits_fails_at_make() -> None:
    with pytest.raises(ValueError, match="initial_offset"):
        gym.make("PUMA560-v0", initial_offset=10.0)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"initial_offset": 10.0}, "initial_offset puts joint1"),
        ({"trajectory": _traj((2,))}, "trajectory"),
        ({"payload_kg": 2.0, "trajectory": 3}, "trajectory must be a callable"),
        ({"payload_kg": "2"}, "payload_kg must be a number"),
    ],
    ids=["offset", "trajectory-shape", "payload-and-bad-trajectory", "payload-string"],
)
def test_a_failed_reset_changes_nothing(options: dict[str, Any], match: str) -> None:
    env, twin = ArmTrackingEnv("PUMA560"), ArmTrackingEnv("PUMA560")
    try:
        for e in (env, twin):
            e.reset(seed=0)
            e.step(np.full(3, 5.0))
        with pytest.raises(ValueError, match=match):
            env.reset(options=options)
        assert env.options == twin.options and env.payload_kg == twin.payload_kg == 0.0
        assert env.sim.payload_kg == 0.0 and env.trajectory is not options.get("trajectory")
        # The episode goes on exactly as the untouched twin's, and so does the next reset.
        for _ in range(3):
            a, b = env.step(np.full(3, 5.0)), twin.step(np.full(3, 5.0))
            np.testing.assert_array_equal(a[0], b[0])
            assert a[1] == b[1]
        np.testing.assert_array_equal(env.reset(seed=1)[0], twin.reset(seed=1)[0])
    finally:
        env.close()
        twin.close()


class _GoesTwoDimensional:
    """Valid at reset, then ``(n, 1)`` arrays: as many values as needed, the wrong shape."""

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = (3,) if t == 0.0 else (3, 1)
        return np.zeros(shape), np.zeros(shape), np.zeros(shape)


def test_a_trajectory_that_changes_shape_mid_episode_is_named() -> None:
    env = ArmTrackingEnv("PUMA560", trajectory=_GoesTwoDimensional())
    try:
        env.reset(seed=0)
        q_before = env.sim.state()[0]
        with pytest.raises(ValueError, match=r"trajectory returned q of shape \(3, 1\)"):
            env.step(np.zeros(3))
        np.testing.assert_array_equal(env.sim.state()[0], q_before)
    finally:
        env.close()


# ---------------------------------------------------------------------------- agents
def _closed_loop(agent: Any, env: gym.Env, steps: int, reset_agent: bool) -> np.ndarray:
    obs, _ = env.reset(seed=0)
    if reset_agent:
        agent.reset()
    actions = []
    for _ in range(steps):
        action, _ = agent.predict(obs)
        actions.append(action)
        obs, *_ = env.step(action)
    return np.array(actions)


AGENTS = {
    "SMCSPO": (SMCSPO, {}),
    "SMCSPO-with-velocity": (SMCSPO, {"velocity_sensor": True}),
    "SMC": (SMC, {"velocity_sensor": True}),
    "CTM": (CTM, {"velocity_sensor": True}),
}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("case", AGENTS.values(), ids=AGENTS.keys())
def test_predict_before_reset_resets_itself(env_id: str, case: Any) -> None:
    cls, kwargs = case
    env = gym.make(env_id, **kwargs)
    try:
        never_reset = _closed_loop(cls.from_env(env), env, 20, reset_agent=False)
        was_reset = _closed_loop(cls.from_env(env), env, 20, reset_agent=True)
        assert never_reset.shape == (20, N_JOINTS[env_id])
        assert np.all(np.isfinite(never_reset))
        np.testing.assert_array_equal(never_reset, was_reset)
    finally:
        env.close()


def test_agent_built_without_an_env_predicts_before_reset(envs: dict[str, gym.Env]) -> None:
    env = envs["PUMA560-v0"]
    obs, _ = env.reset(seed=0)
    base = env.unwrapped
    action, state = SMCSPO(base.nominal_model, base.dt).predict(obs)
    assert action.shape == (3,) and np.all(np.isfinite(action)) and state is None


def _sizes(n: int) -> list[int]:
    return [0, 1, n, 4 * n - 1, 4 * n + 1, 5 * n - 1, 5 * n + 1, 6 * n, 8 * n]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("cls", [SMCSPO, SMC, CTM])
def test_wrong_observation_size_raises_and_changes_nothing(env_id: str, cls: type) -> None:
    env = gym.make(env_id, velocity_sensor=True)
    try:
        n = N_JOINTS[env_id]
        obs, _ = env.reset(seed=0)
        agent, fresh = cls.from_env(env), cls.from_env(env)
        for size in _sizes(n):
            with pytest.raises(ValueError, match=rf"expects an observation of .*got {size}\b"):
                agent.predict(np.zeros(size))
        for bad in (np.zeros((2, 5 * n)), np.zeros((1, 1, 5 * n)), np.full(5 * n, np.nan)):
            with pytest.raises(ValueError):
                agent.predict(bad)
        np.testing.assert_array_equal(agent.predict(obs)[0], fresh.predict(obs)[0])
        batch, _ = agent.predict(obs[None, :])
        assert batch.shape == (1, n)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("cls", [SMC, CTM])
def test_velocity_controllers_on_position_only_say_what_to_change(env_id: str, cls: type) -> None:
    position_only = gym.make(env_id)
    try:
        with pytest.raises(ValueError, match=r"velocity_sensor=True"):
            cls.from_env(position_only)
        obs, _ = position_only.reset(seed=0)
        base = position_only.unwrapped
        agent = cls(base.nominal_model, base.dt)
        with pytest.raises(ValueError, match=r"position-only.*velocity_sensor=True"):
            agent.predict(obs)
    finally:
        position_only.close()


# ------------------------------------------------------------------------ agents' gains
@pytest.mark.parametrize("agent", ["SMCSPO", "SMC", "CTM"])
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"lambda_d": "50"}, TypeError, r"lambda_d must be a number or numbers, got '50'"),
        ({"lambda_d": True}, TypeError, "lambda_d must be a number"),
        ({"lambda_d": [50.0, 50.0]}, ValueError, r"lambda_d must be a number or 3 numbers"),
        ({"lambda_d": -1.0}, ValueError, "lambda_d must be positive and finite"),
    ],
    ids=["string", "bool", "wrong-length", "negative"],
)
def test_a_bad_gain_is_refused_naming_it(
    agent: str, kwargs: dict[str, Any], error: type, match: str
) -> None:
    import agents

    env = gym.make("PUMA560-v0", velocity_sensor=True)
    try:
        with pytest.raises(error, match=match):
            getattr(agents, agent).from_env(env, **kwargs)
    finally:
        env.close()


def test_a_wrong_length_robust_gain_is_named() -> None:
    from agents import SMCSPO

    env = gym.make("PUMA560-v0")
    try:
        with pytest.raises(ValueError, match=r"robust_gain must be a number or 3 numbers"):
            SMCSPO.from_env(env, robust_gain=[1.0, 2.0])
        with pytest.raises(TypeError, match="robust_gain must be a number"):
            SMCSPO.from_env(env, robust_gain="500")
    finally:
        env.close()
