"""The Gymnasium interface of SCARA-v0 and PUMA560-v0, and every constructor option."""

from __future__ import annotations

import copy
import math
import pickle
import sys
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, env_render_passive_checker
from gymnasium.wrappers import RecordVideo, TimeLimit

import smcspo_gym
from smcspo_gym.envs.robots import PUMA560, SCARA
from smcspo_gym.envs.tracking import ArmTrackingEnv

MakeEnv = Callable[..., gym.Env]
ENV_IDS = list(smcspo_gym.ENV_IDS)
N_JOINTS = {"SCARA-v0": 2, "PUMA560-v0": 3}
SPECS = {"SCARA-v0": SCARA, "PUMA560-v0": PUMA560}
RESET_KEYS = {"time", "q", "qd", "q_ref", "qd_ref", "qdd_ref"}
STEP_KEYS = RESET_KEYS | {
    "torque",
    "perturbation",
    "reward_tracking",
    "reward_torque",
    "reward_torque_change",
}
#: check_env's advice that does not apply: torques in N*m are the documented action, and the
#: observation holds unbounded angles and reference derivatives.
ACCEPTED_CHECKER_ADVICE = (
    "we recommend using a symmetric and normalized space",
    "observation space minimum value is -infinity",
    "observation space maximum value is infinity",
)


def _at_rest(n: int) -> Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """A constant reference at q = 0, so that reset puts the arm exactly at rest."""

    def reference(_t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.zeros(n), np.zeros(n), np.zeros(n)

    return reference


def _hold_torque(env: gym.Env, q: np.ndarray) -> np.ndarray:
    """Gravity compensation at ``q`` (the plant's own bias torque at rest)."""
    return env.unwrapped.sim.bias_torque(q, np.zeros(len(q)))


def _pd_torque(env: gym.Env, info: dict[str, Any]) -> np.ndarray:
    """A stiff PD tracker with gravity compensation: keeps the arm moving inside its limits."""
    e = info["q_ref"] - info["q"]
    ed = info["qd_ref"] - info["qd"]
    return 400.0 * e + 40.0 * ed + _hold_torque(env, info["q"])


# ----------------------------------------------------------------------------- Gymnasium API
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_headless_with_its_default_arguments(
    make_env: MakeEnv, env_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Gymnasium's checker on ``env.unwrapped``, render and close checks included.

    The checker makes the env again in every mode of ``metadata["render_modes"]``. Without a
    display an instance lists only ``"rgb_array"`` (``"human"`` could not be made here), so the
    checker renders that one; the class still declares both. With a display, see
    tests/env/test_render_human.py.
    """
    monkeypatch.delenv("DISPLAY", raising=False)
    env = make_env(env_id)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert env.unwrapped.metadata["render_modes"] == ["rgb_array"]
    assert ArmTrackingEnv.metadata["render_modes"] == ["human", "rgb_array"]
    unexpected = [
        str(w.message)
        for w in caught
        if not any(advice in str(w.message) for advice in ACCEPTED_CHECKER_ADVICE)
    ]
    assert unexpected == []
    # An env made with a display set lists "human" too: the list follows the machine.
    monkeypatch.setenv("DISPLAY", ":0")
    assert make_env(env_id).unwrapped.metadata["render_modes"] == ["human", "rgb_array"]


def _rollout(env: gym.Env, seed: int, actions: np.ndarray) -> list[tuple[Any, ...]]:
    obs, info = env.reset(seed=seed)
    out: list[tuple[Any, ...]] = [(obs, 0.0, False, False, info)]
    for action in actions:
        step = env.step(action)
        out.append(step)
        if step[2] or step[3]:
            break
    return out


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_and_actions_give_identical_episodes(make_env: MakeEnv, env_id: str) -> None:
    kwargs = dict(velocity_sensor=True, episode_seconds=0.2)  # the tachometer draws from the seed
    env_a, env_b = make_env(env_id, **kwargs), make_env(env_id, **kwargs)
    limit = env_a.action_space.high
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, size=(400, len(limit))) * limit
    run_a, run_b = _rollout(env_a, 123, actions), _rollout(env_b, 123, actions)
    assert len(run_a) == len(run_b) > 100
    for (obs_a, r_a, te_a, tr_a, info_a), (obs_b, r_b, te_b, tr_b, info_b) in zip(run_a, run_b):
        assert np.array_equal(obs_a, obs_b)
        assert (r_a, te_a, tr_a) == (r_b, te_b, tr_b)
        assert info_a.keys() == info_b.keys()
        for key in info_a:
            assert np.array_equal(info_a[key], info_b[key]), key
    # The same env replayed after a reset with the same seed gives the same episode too.
    run_again = _rollout(env_a, 123, actions)
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(run_a, run_again))
    # ... and another seed draws other tachometer phases.
    run_other = _rollout(env_a, 124, actions)
    assert not np.array_equal(run_a[-1][0], run_other[-1][0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observations_are_in_the_space_and_never_shared(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id, velocity_sensor=True, episode_seconds=0.05)
    obs, info = env.reset(seed=0)
    history = [(obs, obs.copy(), info, {k: np.copy(v) for k, v in info.items()})]
    assert env.observation_space.contains(obs)
    truncated = False
    while not truncated:
        obs, _, terminated, truncated, info = env.step(_pd_torque(env, info))
        assert not terminated
        assert env.observation_space.contains(obs)
        for old_obs, _, old_info, _ in history:
            assert not np.shares_memory(obs, old_obs)
            for key, value in info.items():
                if isinstance(value, np.ndarray) and key in old_info:
                    assert not np.shares_memory(value, old_info[key]), key
        history.append((obs, obs.copy(), info, {k: np.copy(v) for k, v in info.items()}))
    for obs, saved, info, saved_info in history:  # nothing returned earlier was modified
        assert np.array_equal(obs, saved)
        for key in saved_info:
            assert np.array_equal(info[key], saved_info[key]), key


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_keys_at_reset_and_step(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id)
    n = N_JOINTS[env_id]
    _, info = env.reset(seed=0)
    assert set(info) == RESET_KEYS
    _, _, _, _, info = env.step(np.zeros(n))
    assert set(info) == STEP_KEYS
    for key in ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "torque", "perturbation"):
        assert info[key].shape == (n,), key
    assert info["time"] == pytest.approx(env.unwrapped.dt, rel=1e-12)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_terms_sum_to_the_reward(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id, initial_offset=0.01)
    _, info = env.reset(seed=0)
    for _ in range(10):
        _, reward, _, _, info = env.step(_pd_torque(env, info))
        assert reward == info["reward_tracking"] + info["reward_torque"]
        assert info["reward_tracking"] < 0.0 and info["reward_torque"] < 0.0


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torques_are_clipped_and_reported(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id)
    limit = env.action_space.high
    np.testing.assert_array_equal(limit, SPECS[env_id].torque_limit)
    env.reset(seed=0)
    action = np.array([3.0, -3.0, 0.5][: len(limit)]) * limit
    _, _, _, _, info = env.step(action)
    np.testing.assert_array_equal(info["torque"], np.clip(action, -limit, limit))
    for bad in (np.full(len(limit), np.nan), np.zeros(len(limit) + 1)):
        with pytest.raises(ValueError):
            env.step(bad)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_truncation_at_episode_seconds_times_control_hz(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id, episode_seconds=0.05)
    expected_steps = round(0.05 * SPECS[env_id].control_hz)  # 50 (SCARA), 30 (PUMA)
    _, info = env.reset(seed=0)
    for k in range(1, expected_steps + 1):
        _, _, terminated, truncated, info = env.step(_pd_torque(env, info))
        assert not terminated
        assert truncated == (k == expected_steps), k
    assert info["time"] == pytest.approx(0.05, rel=1e-9)


def test_default_episode_is_eight_seconds(make_env: MakeEnv) -> None:
    for env_id in ENV_IDS:
        env = make_env(env_id)
        assert env.unwrapped.episode_seconds == 8.0
        assert env.unwrapped.max_episode_steps == round(8.0 * SPECS[env_id].control_hz)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array_and_close(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (360, 480, 3) and frame.dtype == np.uint8
    assert frame.min() < frame.max()  # something is drawn
    env_render_passive_checker(env.unwrapped)
    sim = env.unwrapped.sim
    env.close()
    assert not sim.connected
    env.close()  # closing twice is allowed


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_mode_none_renders_nothing(make_env: MakeEnv, env_id: str) -> None:
    env = make_env(env_id)
    env.reset(seed=0)
    assert env.unwrapped.render() is None


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_mode_human_without_display_raises(
    make_env: MakeEnv, env_id: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(ValueError, match="DISPLAY"):
        make_env(env_id, render_mode="human")
    with pytest.raises(ValueError):
        make_env(env_id, render_mode="video")


# ----------------------------------------------------------------------------- termination
def test_joint_leaving_its_limits_terminates_with_a_failure(make_env: MakeEnv) -> None:
    """PUMA with zero torque: joint 2 falls onto its lower limit (-pi/4) in about 0.6 s."""
    env = make_env("PUMA560-v0", episode_seconds=3.0)
    obs, info = env.reset(seed=0)
    lower, upper = env.unwrapped.sim.lower, env.unwrapped.sim.upper
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        previous_obs = obs
        obs, _, terminated, truncated, info = env.step(np.zeros(3))
        steps += 1
        assert np.all(np.isfinite(obs))
    assert terminated and not truncated and steps < 1800
    assert "joint2" in info["failure"] and "limits" in info["failure"]
    # The observation and state are the last valid ones: no NaN, nothing outside the limits.
    assert np.array_equal(obs, previous_obs)
    assert np.all(info["q"] >= lower) and np.all(info["q"] <= upper)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(3))


# ----------------------------------------------------------------------------- perturbation
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_perturbation_identity(make_env: MakeEnv, env_id: str) -> None:
    """``Psi[k] = (qd[k+1] - qd[k]) / dt - (I(q[k])^-1 + I(q[k+1])^-1) torque[k] / 2``."""
    env = make_env(env_id, episode_seconds=0.25)
    nominal = env.unwrapped.nominal_model
    dt = env.unwrapped.dt
    assert nominal.n_joints == N_JOINTS[env_id]
    _, info = env.reset(seed=0)
    previous = info
    truncated = False
    steps = 0
    while not truncated:
        _, _, terminated, truncated, info = env.step(_pd_torque(env, previous))
        assert not terminated
        inv_k = np.linalg.inv(nominal.inertia(previous["q"]))
        inv_k1 = np.linalg.inv(nominal.inertia(info["q"]))
        expected = (info["qd"] - previous["qd"]) / dt - 0.5 * (inv_k + inv_k1) @ info["torque"]
        np.testing.assert_allclose(info["perturbation"], expected, rtol=1e-9, atol=1e-9)
        previous = info
        steps += 1
    assert steps == round(0.25 * SPECS[env_id].control_hz)


def test_unknown_robot_raises() -> None:
    from smcspo_gym.envs.tracking import ArmTrackingEnv

    with pytest.raises(ValueError, match="robot"):
        ArmTrackingEnv("KUKA")


# ----------------------------------------------------------------------------- options: rates
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_control_hz(make_env: MakeEnv, env_id: str) -> None:
    """The control rate sets dt and the step count; it does not change the physics.

    With a constant torque, two steps at 2f are the same physics steps as one step at f.
    """
    n = N_JOINTS[env_id]
    default_hz = SPECS[env_id].control_hz
    slow = make_env(env_id, control_hz=default_hz / 2, episode_seconds=0.1)
    fast = make_env(env_id, control_hz=default_hz, episode_seconds=0.1)
    assert slow.unwrapped.dt == 2.0 / default_hz and fast.unwrapped.dt == 1.0 / default_hz
    assert slow.unwrapped.n_substeps == 2 * fast.unwrapped.n_substeps
    torque = np.array([1.0, -0.5, 0.3][:n])
    slow.reset(seed=0)
    fast.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, _, truncated, info_slow = slow.step(torque)
        fast.step(torque)
        _, _, _, _, info_fast = fast.step(torque)
        assert np.array_equal(info_slow["q"], info_fast["q"])
        assert np.array_equal(info_slow["qd"], info_fast["qd"])
        steps += 1
    assert steps == round(0.1 * default_hz / 2)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_physics_hz(make_env: MakeEnv, env_id: str) -> None:
    """The physics rate sets the substep count; results converge at first order with it."""
    n = N_JOINTS[env_id]
    control_hz = SPECS[env_id].control_hz
    torque = np.array([1.0, -0.5, 0.3][:n])
    finals = {}
    for factor in (5, 10, 20, 40):
        env = make_env(env_id, physics_hz=factor * control_hz, episode_seconds=0.1)
        assert env.unwrapped.n_substeps == factor
        assert env.unwrapped.sim.physics_dt == pytest.approx(1.0 / (factor * control_hz))
        _, info = env.reset(seed=0)
        truncated = False
        while not truncated:
            _, _, _, truncated, info = env.step(torque)
        finals[factor] = info["q"]
    d1 = np.max(np.abs(finals[5] - finals[10]))
    d2 = np.max(np.abs(finals[10] - finals[20]))
    d3 = np.max(np.abs(finals[20] - finals[40]))
    assert d1 > 0.0
    assert 1.7 < d1 / d2 < 2.3 and 1.7 < d2 / d3 < 2.3, (d1, d2, d3)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(control_hz=600.0, physics_hz=1000.0),  # ratio 5/3
        dict(control_hz=600.0, physics_hz=6100.0),  # ratio 10.17
        dict(control_hz=600.0, physics_hz=300.0),  # physics slower than control
        dict(control_hz=0.0),
        dict(physics_hz=-6000.0),
        dict(control_hz=math.nan),
    ],
)
def test_invalid_rates_raise(make_env: MakeEnv, kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        make_env("PUMA560-v0", **kwargs)


@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, "long"])
def test_invalid_episode_seconds_raise(make_env: MakeEnv, value: Any) -> None:
    with pytest.raises(ValueError):
        make_env("SCARA-v0", episode_seconds=value)


# ----------------------------------------------------------------------------- options: plant
def _one_step_acceleration(env: gym.Env, torque: np.ndarray) -> np.ndarray:
    _, info = env.reset(seed=0)
    qd0 = info["qd"]
    _, _, _, _, info = env.step(torque)
    return (info["qd"] - qd0) / env.unwrapped.dt


def test_gravity_option_puma(make_env: MakeEnv) -> None:
    """Gravity off: an arm at rest under zero torque stays put. On: it starts to fall as
    ``qdd = -(M + A)^-1 g(q)`` over one 1/600 s step from rest, to 1e-4: in that step q moves
    ~1e-5 rad and qd reaches ~1e-2 rad/s, so M(q) and the velocity terms change the acceleration
    by ~1e-5 relative (measured 6e-6)."""
    kwargs = dict(coulomb_friction=False, viscous_friction=False, trajectory=_at_rest(3))
    env_off = make_env("PUMA560-v0", gravity=False, **kwargs)
    assert np.array_equal(_one_step_acceleration(env_off, np.zeros(3)), np.zeros(3))
    env_on = make_env("PUMA560-v0", **kwargs)
    assert env_on.unwrapped.gravity  # PUMA default
    qdd = _one_step_acceleration(env_on, np.zeros(3))
    sim = env_on.unwrapped.sim
    q = np.zeros(3)
    expected = -np.linalg.solve(
        sim.mass_matrix(q) + np.diag(PUMA560.reflected_inertia), sim.bias_torque(q, np.zeros(3))
    )
    np.testing.assert_allclose(qdd, expected, rtol=1e-4, atol=1e-4 * np.max(np.abs(expected)))


def test_gravity_option_scara_has_no_effect(make_env: MakeEnv) -> None:
    runs = []
    for gravity in (True, False):
        env = make_env("SCARA-v0", gravity=gravity, episode_seconds=0.1)
        _, info = env.reset(seed=0)
        states, truncated = [], False
        while not truncated:
            _, _, _, truncated, info = env.step(np.array([2.0, -1.0]))
            states.append(np.concatenate([info["q"], info["qd"]]))
        runs.append(np.array(states))
    assert np.array_equal(runs[0], runs[1])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_viscous_friction_option(make_env: MakeEnv, env_id: str) -> None:
    """Viscous on adds ``-(M + A)^-1 B qd`` to the acceleration (B: SCARA 5.5, PUMA B G^2).

    From a reference whose start velocity is 1 rad/s on every joint, with zero torque and
    nothing else on, the one-step acceleration difference matches the formula at the step's
    mean velocity to 2 %: the velocity decays by up to ~4 % within the step (SCARA M22 / b is
    27 ms, the step 1 ms), and the mean velocity accounts for that to second order.
    """
    n = N_JOINTS[env_id]
    spec = SPECS[env_id]

    def moving(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return np.full(n, 0.2 + t), np.ones(n), np.zeros(n)

    kwargs = dict(gravity=False, coulomb_friction=False, armature=False, trajectory=moving)
    accelerations, mean_qd = {}, {}
    for viscous in (True, False):
        env = make_env(env_id, viscous_friction=viscous, **kwargs)
        _, info0 = env.reset(seed=0)
        _, _, _, _, info1 = env.step(np.zeros(n))
        accelerations[viscous] = (info1["qd"] - info0["qd"]) / env.unwrapped.dt
        mean_qd[viscous] = 0.5 * (info0["qd"] + info1["qd"])
        if viscous:
            np.testing.assert_array_equal(env.unwrapped.sim.viscous, spec.viscous)
            m = env.unwrapped.sim.mass_matrix(info0["q"])
        else:
            assert env.unwrapped.sim.viscous is None
    expected = -np.linalg.solve(m, spec.viscous * mean_qd[True])
    np.testing.assert_allclose(
        accelerations[True] - accelerations[False], expected, rtol=2e-2, atol=0
    )


def test_armature_option(make_env: MakeEnv) -> None:
    """From rest, one step of torque accelerates as ``(M + A)^-1 tau`` (on) or ``M^-1 tau``
    (off), to 1e-4 (as for gravity: M(q) and the velocity terms change by ~1e-5 within the step;
    measured 8e-7 and 7e-6). Armature off would be 30-60 % off on the "on" formula."""
    torque = np.array([5.0, -8.0, 3.0])
    kwargs = dict(
        gravity=False, coulomb_friction=False, viscous_friction=False, trajectory=_at_rest(3)
    )
    for armature in (True, False):
        env = make_env("PUMA560-v0", armature=armature, **kwargs)
        qdd = _one_step_acceleration(env, torque)
        m = env.unwrapped.sim.mass_matrix(np.zeros(3))
        if armature:
            m = m + np.diag(PUMA560.reflected_inertia)
            np.testing.assert_array_equal(env.unwrapped.sim.armature, PUMA560.reflected_inertia)
        else:
            assert env.unwrapped.sim.armature is None
        expected = np.linalg.solve(m, torque)
        np.testing.assert_allclose(qdd, expected, rtol=1e-4, atol=1e-4 * np.max(np.abs(expected)))


def test_armature_is_none_on_scara(make_env: MakeEnv) -> None:
    env = make_env("SCARA-v0", armature=True)
    assert env.unwrapped.sim.armature is None  # Jm = 0: no rotor inertia to add


@pytest.mark.parametrize(
    ("env_id", "option", "expected"),
    [
        ("PUMA560-v0", None, PUMA560.coulomb),  # default True: the Corke levels
        ("PUMA560-v0", True, PUMA560.coulomb),
        ("PUMA560-v0", False, np.zeros((3, 2))),
        ("PUMA560-v0", 3.0, np.array([[3.0, -3.0]] * 3)),
        ("PUMA560-v0", [1.0, 2.0, 0.5], np.array([[1.0, -1.0], [2.0, -2.0], [0.5, -0.5]])),
        ("SCARA-v0", None, np.zeros((2, 2))),  # default False, as in the paper
        ("SCARA-v0", True, np.zeros((2, 2))),  # documented: no catalogue for SCARA
        ("SCARA-v0", 0.4, np.array([[0.4, -0.4]] * 2)),
        ("SCARA-v0", [0.4, 0.1], np.array([[0.4, -0.4], [0.1, -0.1]])),
    ],
)
def test_coulomb_friction_option_levels(
    make_env: MakeEnv, env_id: str, option: Any, expected: np.ndarray
) -> None:
    kwargs = {} if option is None else {"coulomb_friction": option}
    env = make_env(env_id, **kwargs)
    np.testing.assert_array_equal(env.unwrapped.coulomb, expected)
    if np.any(expected):
        np.testing.assert_array_equal(env.unwrapped.sim.coulomb, expected)
    else:
        assert env.unwrapped.sim.coulomb is None


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_coulomb_friction_changes_the_motion(make_env: MakeEnv, env_id: str) -> None:
    """A small torque moves the arm without Coulomb friction and not with a 1 N*m level.

    (Stick/slip itself, and the PUMA's asymmetric levels, are in test_sensors_friction.py.)
    """
    n = N_JOINTS[env_id]
    torque = np.full(n, 0.5)
    kwargs = dict(gravity=False, trajectory=_at_rest(n), episode_seconds=0.1)
    for level, moves in ((False, True), (1.0, False)):
        env = make_env(env_id, coulomb_friction=level, **kwargs)
        _, info = env.reset(seed=0)
        for _ in range(20):
            _, _, _, _, info = env.step(torque)
        assert (np.min(np.abs(info["qd"])) > 1e-3) == moves


@pytest.mark.parametrize("value", [-1.0, [1.0, -2.0, 1.0], [1.0, 2.0], math.nan])
def test_invalid_coulomb_friction_raises(make_env: MakeEnv, value: Any) -> None:
    with pytest.raises(ValueError):
        make_env("PUMA560-v0", coulomb_friction=value)


# ----------------------------------------------------------------------------- options: sensing
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_velocity_sensor_option(make_env: MakeEnv, env_id: str) -> None:
    n = N_JOINTS[env_id]
    plain = make_env(env_id)
    assert plain.observation_space.shape == (4 * n,)
    assert plain.reset(seed=0)[0].shape == (4 * n,)
    env = make_env(env_id, velocity_sensor=True, initial_offset=0.02)
    assert env.observation_space.shape == (5 * n,)
    obs, info = env.reset(seed=0)
    assert obs.shape == (5 * n,)
    for _ in range(20):
        obs, _, _, _, info = env.step(_pd_torque(env, info))
        assert obs.shape == (5 * n,)
        measured = obs[4 * n :]
        assert np.all(np.abs(measured - info["qd"]) <= 0.05 * np.abs(info["qd"]) * (1 + 1e-12))
    assert not np.array_equal(measured, info["qd"])  # there is ripple


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_tachometer_ripple_option(make_env: MakeEnv, env_id: str) -> None:
    n = N_JOINTS[env_id]
    exact = make_env(env_id, velocity_sensor=True, tachometer_ripple=0.0, initial_offset=0.02)
    rippled = make_env(env_id, velocity_sensor=True, tachometer_ripple=0.3, initial_offset=0.02)
    for env, ripple in ((exact, 0.0), (rippled, 0.3)):
        _, info = env.reset(seed=0)
        worst = 0.0
        for _ in range(30):
            obs, _, _, _, info = env.step(_pd_torque(env, info))
            error = np.abs(obs[4 * n :] - info["qd"])
            assert np.all(error <= ripple * np.abs(info["qd"]) * (1 + 1e-12))
            worst = max(worst, float(np.max(error / np.abs(info["qd"]))))
        if ripple == 0.0:
            assert worst == 0.0
        else:
            assert worst > 0.5 * ripple
    with pytest.raises(ValueError):
        make_env(env_id, velocity_sensor=True, tachometer_ripple=-0.1)


@pytest.mark.parametrize(("env_id", "counts"), [("PUMA560-v0", 1000), ("SCARA-v0", 4096)])
def test_encoder_counts_option(make_env: MakeEnv, env_id: str, counts: int) -> None:
    n = N_JOINTS[env_id]
    gears = np.abs(np.array(SPECS[env_id].gear_ratio))
    step = 2.0 * math.pi / (counts * gears)
    env = make_env(env_id, encoder_counts=counts, initial_offset=0.0123)
    obs, info = env.reset(seed=0)
    for _ in range(10):
        obs, _, _, _, info = env.step(_pd_torque(env, info))
        n_counts = obs[:n] / step
        np.testing.assert_allclose(n_counts, np.round(n_counts), rtol=0, atol=1e-9)
        assert np.all(np.abs(obs[:n] - info["q"]) <= 0.5 * step * (1 + 1e-9))
    ideal = make_env(env_id, encoder_counts=None)
    obs, info = ideal.reset(seed=0)
    assert np.array_equal(obs[:n], info["q"])
    with pytest.raises(ValueError):
        make_env(env_id, encoder_counts=0)


def test_encoder_defaults(make_env: MakeEnv) -> None:
    assert make_env("PUMA560-v0").unwrapped.encoder.counts == 5000
    assert make_env("SCARA-v0").unwrapped.encoder.counts is None


# ----------------------------------------------------------------------------- options: payload
def test_payload_kg_option_puma(make_env: MakeEnv) -> None:
    """The payload adds ``J_v^T m g`` to the holding torque at the reset pose (wrist centre)."""
    rtb = pytest.importorskip("roboticstoolbox")
    bare = make_env("PUMA560-v0")
    loaded = make_env("PUMA560-v0", payload_kg=3.0)
    _, info = bare.reset(seed=0)
    loaded.reset(seed=0)
    assert loaded.unwrapped.payload_kg == 3.0 and bare.unwrapped.payload_kg == 0.0
    q = info["q"]
    robot = rtb.models.DH.Puma560()
    jv = robot.jacob0(np.concatenate([q, np.zeros(3)]))[:3, :3]
    expected = jv.T @ np.array([0.0, 0.0, 3.0 * 9.81])
    difference = _hold_torque(loaded, q) - _hold_torque(bare, q)
    np.testing.assert_allclose(difference, expected, rtol=1e-6, atol=1e-6 * np.max(expected))
    with pytest.raises(ValueError):
        make_env("PUMA560-v0", payload_kg=-1.0)


def test_payload_kg_option_scara_is_wired(make_env: MakeEnv) -> None:
    """The SCARA tip payload reaches the simulator and changes the inertia.

    The exact point-mass check, ``+ m J^T J`` on eq. (51), is
    test_scara_model.py::test_payload_is_a_point_mass_at_the_tip.
    """
    bare = make_env("SCARA-v0")
    loaded = make_env("SCARA-v0", payload_kg=2.0)
    bare.reset(seed=0)
    loaded.reset(seed=0)
    assert loaded.unwrapped.payload_kg == 2.0 and loaded.unwrapped.sim.payload_kg == 2.0
    q = np.array([0.1, 0.7])
    added = loaded.unwrapped.sim.mass_matrix(q) - bare.unwrapped.sim.mass_matrix(q)
    assert np.all(np.linalg.eigvalsh(added) >= 0.0) and added[1, 1] > 0.0


def test_payload_kg_reset_option_equals_the_constructor_option(make_env: MakeEnv) -> None:
    """``reset(options={"payload_kg": m})`` gives the episode of ``gym.make(..., payload_kg=m)``."""
    made = make_env("PUMA560-v0", payload_kg=2.5)
    switched = make_env("PUMA560-v0")
    torque = np.array([5.0, 70.0, 15.0])
    runs = []
    for env, options in ((made, None), (switched, {"payload_kg": 2.5})):
        env.reset(seed=4, options=options)
        runs.append([env.step(torque)[4]["q"].tolist() for _ in range(50)])
    assert runs[0] == runs[1]
    assert switched.unwrapped.payload_kg == 2.5 == switched.unwrapped.sim.payload_kg
    switched.reset(seed=4)  # "from this episode on": the payload stays
    assert switched.unwrapped.sim.payload_kg == 2.5
    with pytest.raises(ValueError, match="payload_kg"):
        switched.reset(options={"payload_kg": -1.0})


def test_unknown_reset_option_is_refused_by_name(make_env: MakeEnv) -> None:
    env = make_env("SCARA-v0")
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['payload'\]"):
        env.reset(options={"payload": 1.0})


# ----------------------------------------------------------------------------- options: reference
class _Recorder:
    """A reference ``t -> (q, qd, qdd)`` with a ``reset(rng)`` hook that draws an amplitude."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.amplitude = 0.1
        self.rngs: list[np.random.Generator] = []

    def reset(self, rng: np.random.Generator) -> None:
        self.rngs.append(rng)
        self.amplitude = float(rng.uniform(0.05, 0.15))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, w = self.amplitude, 3.0
        phase = np.arange(self.n, dtype=float)
        return (
            0.1 + a * np.sin(w * t + phase),
            a * w * np.cos(w * t + phase),
            -a * w * w * np.sin(w * t + phase),
        )


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_trajectory_option(make_env: MakeEnv, env_id: str) -> None:
    n = N_JOINTS[env_id]
    reference = _Recorder(n)
    env = make_env(env_id, trajectory=reference, episode_seconds=0.02)
    obs, info = env.reset(seed=5)
    assert reference.rngs[-1] is env.unwrapped.np_random  # the hook gets the env's generator
    amplitude = reference.amplitude
    env.reset(seed=5)
    assert reference.amplitude == amplitude  # reproducible under the seed
    obs, info = env.reset(seed=5)
    q0, qd0, _ = reference(0.0)
    assert np.array_equal(info["q"], q0) and np.array_equal(info["qd"], qd0)
    dt = env.unwrapped.dt
    for k in range(5):
        expected = np.concatenate(reference(k * dt))
        assert np.array_equal(obs[n : 4 * n], expected)
        assert np.array_equal(
            np.concatenate([info["q_ref"], info["qd_ref"], info["qdd_ref"]]), expected
        )
        obs, _, _, _, info = env.step(_pd_torque(env, info))
    # options["trajectory"] replaces the reference from the next episode on
    other = _at_rest(n)
    obs, info = env.reset(seed=0, options={"trajectory": other})
    assert np.array_equal(info["q_ref"], np.zeros(n)) and np.array_equal(info["q"], np.zeros(n))


@pytest.mark.parametrize(
    "bad",
    [
        42,
        lambda t: (np.zeros(1), np.zeros(1), np.zeros(1)),  # wrong shape
        lambda t: (np.zeros(3), np.zeros(3)),  # two arrays
        lambda t: (np.full(3, np.nan), np.zeros(3), np.zeros(3)),
    ],
)
def test_invalid_trajectory_raises(make_env: MakeEnv, bad: Any) -> None:
    with pytest.raises(ValueError):
        make_env("PUMA560-v0", trajectory=bad)


def test_default_references_are_the_papers(make_env: MakeEnv) -> None:
    """Eq. (57) on the PUMA, ``0.34 (1 - cos(pi t / 2))``, and Section 8's SCARA reference."""
    puma = make_env("PUMA560-v0").unwrapped
    scara = make_env("SCARA-v0").unwrapped
    w = math.pi / 2
    for t in (0.0, 0.37, 1.0, 2.5):
        q, qd, qdd = puma.trajectory(t)
        np.testing.assert_allclose(q, np.full(3, 0.34 * (1 - math.cos(w * t))), rtol=0, atol=1e-15)
        np.testing.assert_allclose(qd, np.full(3, 0.34 * w * math.sin(w * t)), rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            qdd, np.full(3, 0.34 * w * w * math.cos(w * t)), rtol=0, atol=1e-15
        )
        q, qd, qdd = scara.trajectory(t)
        a = math.pi / 18
        np.testing.assert_allclose(
            q, [a * math.sin(w * t), a * math.cos(w * t)], rtol=0, atol=1e-15
        )
        np.testing.assert_allclose(
            qd, [a * w * math.cos(w * t), -a * w * math.sin(w * t)], rtol=0, atol=1e-15
        )


def test_default_puma_reference_starts_exactly_at_rest(make_env: MakeEnv) -> None:
    env = make_env("PUMA560-v0")
    _, info = env.reset(seed=0)
    assert np.array_equal(info["q"], np.zeros(3)) and np.array_equal(info["qd"], np.zeros(3))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_initial_offset_option(make_env: MakeEnv, env_id: str) -> None:
    n = N_JOINTS[env_id]
    env = make_env(env_id)
    _, info = env.reset(seed=0)
    ref_q, ref_qd = info["q_ref"], info["qd_ref"]
    assert np.array_equal(info["q"], ref_q) and np.array_equal(info["qd"], ref_qd)  # default 0
    env = make_env(env_id, initial_offset=0.05)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["q"], ref_q + 0.05, rtol=0, atol=1e-15)
    assert np.array_equal(info["qd"], ref_qd)
    per_joint = np.array([0.02, -0.03, 0.01][:n])
    env = make_env(env_id, initial_offset=per_joint)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["q"], ref_q + per_joint, rtol=0, atol=1e-15)
    _, info = env.reset(seed=0, options={"initial_offset": -per_joint})  # per-episode override
    np.testing.assert_allclose(info["q"], ref_q - per_joint, rtol=0, atol=1e-15)
    with pytest.raises(ValueError):
        make_env(env_id, initial_offset=[0.1] * (n + 1))


# ----------------------------------------------------------------------------- options: reward
@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("shape", ["log", "quadratic", None])
def test_reward_error_scale_torque_weight_and_shape(
    make_env: MakeEnv, env_id: str, shape: str | None
) -> None:
    limit = np.array(SPECS[env_id].torque_limit)
    for scale, weight in ((0.01, 1e-3), (0.05, 0.0), (0.002, 0.5)):
        kwargs = {} if shape is None else {"reward_shape": shape}
        env = make_env(
            env_id,
            initial_offset=0.01,
            reward_error_scale=scale,
            reward_torque_weight=weight,
            **kwargs,
        )
        _, info = env.reset(seed=0)
        for _ in range(5):
            _, reward, _, _, info = env.step(_pd_torque(env, info))
            e = info["q"] - info["q_ref"]
            x = float(np.sum(e**2)) / scale**2
            tracking = -x if shape == "quadratic" else -math.log(1.0 + x)  # log: the default
            effort = -weight * float(np.sum((info["torque"] / limit) ** 2))
            assert info["reward_tracking"] == pytest.approx(tracking, rel=1e-12, abs=0)
            assert info["reward_torque"] == pytest.approx(effort, rel=1e-12, abs=0)
            assert reward == pytest.approx(tracking + effort, rel=1e-12, abs=0)
    for bad in (0.0, -0.01):
        with pytest.raises(ValueError):
            make_env(env_id, reward_error_scale=bad)
    with pytest.raises(ValueError, match="reward_shape must be one of"):
        make_env(env_id, reward_shape="cubic")


def test_the_default_reward_of_an_untrained_policy_is_of_order_ten_per_step() -> None:
    """What off-the-shelf RL sees: a random policy's reward, and SMCSPO's, on PUMA560-v0."""
    from agents import SMCSPO

    env = gym.make("PUMA560-v0")
    try:
        env.action_space.seed(0)
        obs, _ = env.reset(seed=0)
        rewards = []
        for _ in range(300):
            obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            rewards.append(reward)
            if terminated or truncated:
                break
        assert -20.0 < float(np.mean(rewards)) < -1.0
        agent = SMCSPO.from_env(env)
        obs, _ = env.reset(seed=0)
        agent.reset()
        rewards = []
        for _ in range(env.unwrapped.max_episode_steps):
            obs, reward, terminated, truncated, _ = env.step(agent.predict(obs)[0])
            rewards.append(reward)
            if terminated or truncated:
                break
        assert -1.5 < float(np.mean(rewards[600:])) < -0.01
    finally:
        env.close()


# ----------------------------------------------------------------------------- episode length
# gym.make's max_episode_steps and the env's episode_seconds give one TimeLimit.
def _time_limits(env: gym.Env) -> list[int]:
    """The limits of every TimeLimit in the wrapper stack, outermost first."""
    limits = []
    while isinstance(env, gym.Wrapper):
        if isinstance(env, TimeLimit):
            limits.append(env._max_episode_steps)
        env = env.env
    return limits


def _steps_to_truncation(env: gym.Env, most: int) -> int:
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    for k in range(1, most + 1):
        _, _, terminated, truncated, _ = env.step(action)
        assert not terminated
        if truncated:
            return k
    raise AssertionError(f"no truncation in {most} steps")


def test_max_episode_steps_longer_than_the_default_episode_is_obeyed(make_env: MakeEnv) -> None:
    """PUMA at rest (no gravity): 4810 steps, past the default 4800 (8 s at 600 Hz)."""
    env = make_env("PUMA560-v0", gravity=False, max_episode_steps=4810)
    assert _time_limits(env) == [4810]
    assert env.spec.max_episode_steps == 4810
    assert env.unwrapped.max_episode_steps == 4810
    assert env.unwrapped.episode_seconds == pytest.approx(4810 / 600, rel=1e-15)
    assert _steps_to_truncation(env, 5000) == 4810


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_each_way_of_giving_the_episode_length_leaves_one_time_limit(
    make_env: MakeEnv, env_id: str
) -> None:
    hz = SPECS[env_id].control_hz
    cases = [
        ({}, round(8.0 * hz)),
        ({"max_episode_steps": 25}, 25),
        ({"episode_seconds": 0.03}, round(0.03 * hz)),
        ({"max_episode_steps": round(0.03 * hz), "episode_seconds": 0.03}, round(0.03 * hz)),
    ]
    for kwargs, steps in cases:
        env = make_env(env_id, **kwargs)
        assert _time_limits(env) == [steps], kwargs
        assert env.spec.max_episode_steps == steps, kwargs
        assert env.unwrapped.max_episode_steps == steps, kwargs
        assert round(env.unwrapped.episode_seconds * hz) == steps, kwargs
        assert isinstance(env.env, gym.wrappers.OrderEnforcing)  # gym.make's wrappers are kept
        assert isinstance(env.env.env, gym.wrappers.PassiveEnvChecker)
        if steps < 100:
            assert _steps_to_truncation(env, 100) == steps, kwargs
        # gym.make(env.spec) makes the same stack again.
        again = make_env(env.spec)
        assert _time_limits(again) == [steps], kwargs
        assert again.unwrapped.max_episode_steps == steps, kwargs


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_max_episode_steps_and_episode_seconds_that_disagree_are_an_error(
    make_env: MakeEnv, env_id: str
) -> None:
    with pytest.raises(ValueError, match=r"max_episode_steps=100 and episode_seconds=2.*disagree"):
        make_env(env_id, max_episode_steps=100, episode_seconds=2)


def test_the_module_id_form_and_make_vec_take_max_episode_steps(make_env: MakeEnv) -> None:
    env = make_env("smcspo_gym:PUMA560-v0", max_episode_steps=7)
    assert _time_limits(env) == [7] and _steps_to_truncation(env, 20) == 7
    envs = gym.make_vec("PUMA560-v0", num_envs=2, max_episode_steps=7)
    try:
        envs.reset(seed=0)
        for k in range(1, 8):
            _, _, terminated, truncated, _ = envs.step(np.zeros((2, 3)))
            assert not terminated.any()
            assert list(truncated) == [k == 7, k == 7], k
    finally:
        envs.close()


def test_a_pickled_env_keeps_the_episode_length_that_gym_make_gave(make_env: MakeEnv) -> None:
    env = make_env("SCARA-v0", max_episode_steps=12)
    clone = pickle.loads(pickle.dumps(env))
    try:
        assert _time_limits(clone) == [12]
        assert clone.unwrapped.max_episode_steps == 12
        assert clone.unwrapped.spec == env.unwrapped.spec
        assert clone.spec.max_episode_steps == 12
        assert _steps_to_truncation(clone, 20) == 12
    finally:
        clone.close()


# ----------------------------------------------------------------------------- render after close
@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_render_after_close_raises_the_closed_env_error(
    make_env: MakeEnv, render_mode: str | None
) -> None:
    """Not PyBullet's "Not connected to physics server"."""
    env = make_env("PUMA560-v0", render_mode=render_mode)
    env.reset(seed=0)
    env.close()
    for call in (env.render, env.unwrapped.render, lambda: env.unwrapped.step(np.zeros(3))):
        with pytest.raises(RuntimeError, match="this env is closed; make a new one"):
            call()


# ----------------------------------------------------------------------------- video speed
# render() gives one frame per control step, so render_fps is the control rate.
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_fps_is_the_control_rate_of_each_instance(make_env: MakeEnv, env_id: str) -> None:
    class_metadata = dict(ArmTrackingEnv.metadata)
    default = make_env(env_id)
    slow = make_env(env_id, control_hz=250, physics_hz=5000)
    assert default.metadata["render_fps"] == SPECS[env_id].control_hz  # 600 (PUMA), 1000 (SCARA)
    assert slow.metadata["render_fps"] == 250
    assert default.unwrapped.metadata is not slow.unwrapped.metadata
    assert ArmTrackingEnv.metadata == class_metadata  # the class dict is never written to


class _FakeClip:
    """Stands in for moviepy's ImageSequenceClip (not installed here): records frames and fps."""

    made: list[tuple[int, float]] = []

    def __init__(self, frames: list[np.ndarray], fps: float) -> None:
        _FakeClip.made.append((len(frames), fps))

    def write_videofile(self, path: str, logger: Any = None) -> None:
        pass


def test_a_video_recorded_by_record_video_lasts_as_long_as_the_episode(
    make_env: MakeEnv, monkeypatch: pytest.MonkeyPatch, tmp_path: Any
) -> None:
    """Gymnasium's RecordVideo, its moviepy encoder replaced by a recorder of what it is given.

    A 0.05 s PUMA episode is 30 control steps: 31 frames (reset and each step) at the fps that
    RecordVideo takes from ``metadata["render_fps"]``, so the video lasts 31/600 s = 0.0517 s,
    the episode plus one frame (it was 31/30 s, 20 times the episode, with render_fps 30).
    """
    import types

    fake = types.ModuleType("moviepy.video.io.ImageSequenceClip")
    fake.ImageSequenceClip = _FakeClip  # type: ignore[attr-defined]
    for name in ("moviepy", "moviepy.video", "moviepy.video.io"):
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
    monkeypatch.setitem(sys.modules, "moviepy.video.io.ImageSequenceClip", fake)
    _FakeClip.made = []
    env = RecordVideo(
        make_env("PUMA560-v0", render_mode="rgb_array", episode_seconds=0.05, gravity=False),
        str(tmp_path / "videos"),
        disable_logger=True,
    )
    assert _steps_to_truncation(env, 100) == 30
    env.close()
    ((frames, fps),) = _FakeClip.made
    assert frames == 31 and fps == 600
    assert frames / fps == pytest.approx(0.05 + 1 / 600, rel=1e-12)


# ----------------------------------------------------------------------------- pickling
# A copy is the env as made, in a new world that was never reset (docs/environments.md says why).
def test_a_copy_made_mid_episode_is_a_new_env_that_must_be_reset(make_env: MakeEnv) -> None:
    env = make_env("PUMA560-v0", velocity_sensor=True, episode_seconds=0.5)
    env.reset(seed=5)
    for _ in range(10):
        env.step(np.full(3, 5.0))
    for clone in (copy.deepcopy(env.unwrapped), pickle.loads(pickle.dumps(env.unwrapped))):
        try:
            assert clone.sim.client_id != env.unwrapped.sim.client_id
            with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
                clone.step(np.zeros(3))
            assert clone.spec == env.unwrapped.spec and clone.max_episode_steps == 300
            # Reset with a seed, the copy runs the episode the original runs after the same reset.
            a, _ = env.unwrapped.reset(seed=9)
            b, _ = clone.reset(seed=9)
            np.testing.assert_array_equal(a, b)
            for _ in range(5):
                a = env.unwrapped.step(np.full(3, 5.0))[0]
                b = clone.step(np.full(3, 5.0))[0]
                np.testing.assert_array_equal(a, b)
        finally:
            clone.close()
