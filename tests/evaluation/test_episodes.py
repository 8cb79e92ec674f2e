"""The one episode loop and the one metrics definition (smcspo_gym.episodes)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from agents import SMCSPO
from smcspo_gym.episodes import (
    Trace,
    norm_rms,
    rms,
    run_episode,
    summarise,
    torque_steps,
    window_mask,
)


def _trace(q: np.ndarray, torque: np.ndarray, dt: float = 0.5) -> Trace:
    """A trace of ``len(q) - 1`` steps: ``q`` holds the states at t_0 .. t_T, the ref is zero."""
    steps, n = torque.shape
    zeros = np.zeros((steps, n))
    return Trace(
        time=np.arange(steps) * dt,
        q=q[:-1],
        qd=zeros,
        q_ref=zeros,
        qd_ref=zeros,
        torque=torque,
        perturbation=zeros,
        qd_hat=None,
        s_hat=None,
        lambda_d=None,
        seed=0,
        time_end=steps * dt,
        q_end=q[-1],
        q_ref_end=np.zeros(n),
    )


def test_rms_definitions_match_the_formulas_written_out() -> None:
    x = np.array([[3.0, 0.0], [0.0, 4.0], [1.0, 2.0]])
    np.testing.assert_allclose(rms(x), [math.sqrt(10 / 3), math.sqrt(20 / 3)], rtol=1e-15)
    # sqrt(mean_k sum_j x_kj^2) = sqrt((9 + 16 + 5) / 3)
    assert norm_rms(x) == pytest.approx(math.sqrt(10.0), rel=1e-15)
    # the norm RMS is the root of the summed per-joint mean squares
    assert norm_rms(x) == pytest.approx(math.sqrt(np.sum(rms(x) ** 2)), rel=1e-14)
    np.testing.assert_array_equal(torque_steps(x), [[0, 0], [-3, 4], [1, -2]])
    assert math.isnan(norm_rms(np.zeros((0, 2))))
    assert np.all(np.isnan(rms(np.zeros((0, 2)))))


def test_control_activity_is_the_rms_torque_change_per_step_by_hand() -> None:
    # Two joints, four steps: u = [1, 0], [3, 0], [3, -4], [0, 0]. The changes are
    # [0, 0] (the first step counts as no change), [2, 0], [0, -4], [-3, 4].
    torque = np.array([[1.0, 0.0], [3.0, 0.0], [3.0, -4.0], [0.0, 0.0]])
    q = np.zeros((5, 2))
    s = summarise([_trace(q, torque)], 0.0)
    # per joint: sqrt((0 + 4 + 0 + 9) / 4), sqrt((0 + 0 + 16 + 16) / 4)
    np.testing.assert_allclose(s.rms_torque_step, [math.sqrt(13 / 4), math.sqrt(8.0)], rtol=1e-15)
    # the norm: sqrt((0 + 4 + 16 + 25) / 4)
    assert s.torque_step_norm_rms == pytest.approx(math.sqrt(45 / 4), rel=1e-15)
    # A window from 1 s (steps 2 and 3, t = 1.0, 1.5): the change into step 2 is counted
    # (3 -> 3, 0 -> -4), the first step's convention only applies at k = 0.
    late = summarise([_trace(q, torque)], 1.0)
    assert late.torque_step_norm_rms == pytest.approx(math.sqrt((16 + 25) / 2), rel=1e-15)
    # Two episodes pool their changes, each taken within its episode: the second episode's
    # first step (u = [5, 5]) counts as 0, not as 5 - 0 from the first episode's last torque.
    other = np.array([[5.0, 5.0], [5.0, 6.0]])
    pooled = summarise([_trace(q, torque), _trace(np.zeros((3, 2)), other)], 0.0)
    assert pooled.torque_step_norm_rms == pytest.approx(math.sqrt((45 + 0 + 1) / 6), rel=1e-15)
    np.testing.assert_allclose(pooled.rms_torque_step, [math.sqrt(13 / 6), math.sqrt(33 / 6)])


def test_before_and_after_samples_pick_the_states_either_side_of_each_torque() -> None:
    q = np.array([[0.0], [1.0], [2.0], [3.0]])  # t = 0, 0.5, 1.0, 1.5
    torque = np.array([[1.0], [1.0], [4.0]])
    tr = _trace(q, torque)
    before = summarise([tr], 0.0)
    after = summarise([tr], 0.0, samples="after")
    assert before.error_norm_rms == pytest.approx(math.sqrt((0 + 1 + 4) / 3))
    assert after.error_norm_rms == pytest.approx(math.sqrt((1 + 4 + 9) / 3))
    assert before.samples == after.samples == 3
    assert after.max_error[0] == 3.0 and before.max_error[0] == 2.0
    assert after.torque_norm_rms == pytest.approx(math.sqrt(18 / 3))
    # A window from 1 s: before keeps t = 1.0 (error 2, torque 4); after keeps the states at
    # t = 1.0 and 1.5 (errors 2 and 3) with the torques that led to them (1 and 4).
    late_before = summarise([tr], 1.0)
    late_after = summarise([tr], 1.0, samples="after")
    assert late_before.samples == 1 and late_before.rms_error[0] == 2.0
    assert late_after.samples == 2
    assert late_after.rms_error[0] == pytest.approx(math.sqrt(13 / 2))
    assert late_after.rms_torque[0] == pytest.approx(math.sqrt(17 / 2))
    np.testing.assert_array_equal(window_mask(tr, 1.0), [False, False, True])
    with pytest.raises(ValueError, match="samples"):
        summarise([tr], 0.0, samples="during")  # type: ignore[arg-type]


def test_pooling_two_episodes_is_the_rms_over_all_their_samples() -> None:
    a = _trace(np.array([[1.0], [1.0], [1.0]]), np.ones((2, 1)))
    b = _trace(np.array([[3.0], [3.0], [3.0], [3.0], [3.0]]), np.ones((4, 1)))
    pooled = summarise([a, b], 0.0)
    assert pooled.samples == 6
    assert pooled.error_norm_rms == pytest.approx(math.sqrt((2 * 1 + 4 * 9) / 6))


def test_run_episode_records_every_control_step_and_the_end_state() -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.05)
    try:
        agent = SMCSPO.from_env(env)
        trace = run_episode(env, agent, seed=3)
        steps = env.unwrapped.max_episode_steps
        assert trace.steps == steps == 30 and trace.q.shape == (30, 3)
        assert trace.failure is None and trace.seed == 3
        assert trace.time_end == pytest.approx(steps / 600.0)
        np.testing.assert_array_equal(trace.q_end, env.unwrapped.sim.state()[0])
        # the same episode again gives the same trace: the agent was reset
        again = run_episode(env, agent, seed=3)
        np.testing.assert_array_equal(trace.torque, again.torque)
        # the after samples are the before samples shifted by one step
        times, err = trace.error_samples("after")
        np.testing.assert_array_equal(err[:-1], trace.error[1:])
        np.testing.assert_array_equal(times[:-1], trace.time[1:])
    finally:
        env.close()
