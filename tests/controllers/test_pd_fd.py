"""pd-fd: the naive PD on finite-differenced positions, the benchmark's 0 anchor."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents import FiniteDifferencePD
from agents.design import PAPER_GAINS
from smcspo_gym.agent_names import lookup, needs_velocity
from smcspo_gym.episodes import run_episode, summarise


def test_its_gains_follow_the_stated_rule_from_lambda_d_and_the_inertia_at_the_start(make_env):
    env = make_env("SCARA-v0", episode_seconds=0.01)
    agent = FiniteDifferencePD.from_env(env)
    obs, _ = env.reset(seed=0)
    u0 = agent.predict(obs)[0]
    n = 2
    q, q_ref, qd_ref = obs[:n], obs[n : 2 * n], obs[2 * n : 3 * n]
    m = np.diag(env.unwrapped.nominal_model.inertia(q))
    lam = float(PAPER_GAINS["SCARA"]["lambda_d"])
    np.testing.assert_allclose(agent.gains["Kp"], m * lam**2, rtol=1e-15)
    np.testing.assert_allclose(agent.gains["Kd"], 2 * m * lam, rtol=1e-15)
    # the first step has no previous position: the finite difference is 0
    expected = -m * lam**2 * (q - q_ref) - 2 * m * lam * (0.0 - qd_ref)
    np.testing.assert_allclose(u0, expected, rtol=1e-12, atol=1e-12)
    obs2, *_ = env.step(u0)
    u1 = agent.predict(obs2)[0]
    qd_fd = (obs2[:n] - q) / env.unwrapped.dt
    e = obs2[:n] - obs2[n : 2 * n]
    expected = -m * lam**2 * e - 2 * m * lam * (qd_fd - obs2[2 * n : 3 * n])
    np.testing.assert_allclose(u1, expected, rtol=1e-12, atol=1e-12)


def test_it_is_a_registered_position_only_agent_that_tracks_worse_than_smcspo_on_the_puma():
    entry, _ = lookup("pd-fd")
    assert entry.kind == "classical" and not needs_velocity("pd-fd")
    errors = {}
    for name in ("pd-fd", "smcspo"):
        from smcspo_gym.evaluation.records import Condition, Run
        from smcspo_gym.evaluation.run import build_agent, parse_agent

        run = Run(Condition.of("PUMA560-v0", {"episode_seconds": 2.0}), parse_agent(name), "paper")
        env, agent = build_agent(run)
        try:
            errors[name] = summarise([run_episode(env, agent, 0)], 0.5).error_norm_rms
        finally:
            env.close()
    assert np.isfinite(errors["pd-fd"]) and errors["pd-fd"] > errors["smcspo"]


def test_it_refuses_an_observation_with_the_tachometer():
    env = gym.make("SCARA-v0", velocity_sensor=True)
    try:
        with pytest.raises(ValueError, match="positions only"):
            FiniteDifferencePD.from_env(env)
    finally:
        env.close()
