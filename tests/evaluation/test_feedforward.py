"""smcspo-ff and smcspo-ff-oracle: the feedforward law, the identification, both evaluations.

The identification tolerance is 5 % of the true jump ``Tc+ - Tc-`` per joint. Measured at the
defaults the identified jumps are within 1.3 % (PUMA, Corke levels), 2.3 % (PUMA, 10 N*m) and
2.1 % (SCARA, 2 N*m) of the true ones, and on the PUMA within -3.4 % / +5.9 % over the whole
range of span and speed threshold tried (see :mod:`smcspo_gym.evaluation.calibration`); 5 % is
about twice the worst deviation at the defaults. A fit that underestimates the levels 3x, or even
one at the 80 % level the issue tries, fails it.
"""

from __future__ import annotations

import json
import os

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401  (registers the ids)
from agents import SMCSPO, FeedforwardSMCSPO
from smcspo_gym.episodes import run_episode, summarise
from smcspo_gym.evaluation import evaluate, parse_agent, report
from smcspo_gym.evaluation.calibration import (
    feedforward_agent,
    fit_coulomb,
    identify_coulomb,
)

JUMP_TOLERANCE = 0.05


# ---------------------------------------------------------------------------------- the law
def test_with_zero_levels_smcspo_ff_is_smcspo_bit_for_bit(make_env) -> None:
    env = make_env("PUMA560-v0", episode_seconds=2.5)  # one velocity reversal, at 2 s
    plain = run_episode(env, SMCSPO.from_env(env), 0)
    ff = run_episode(env, FeedforwardSMCSPO.from_env(env, levels=np.zeros((3, 2))), 0)
    assert np.array_equal(plain.torque, ff.torque)
    assert np.array_equal(plain.q, ff.q)
    assert np.array_equal(plain.s_hat, ff.s_hat)


def test_the_feedforward_adds_the_level_of_the_reference_velocity_sign_and_the_spo_sees_the_rest(
    make_env,
) -> None:
    """On the same observations the torques differ by exactly ``u_ff`` and the estimates agree.

    The observer is told ``I^-1 (u - u_ff)``: the feedforward predicts the friction, so what the
    SPO must still estimate is the unpredicted part (see :mod:`agents.feedforward`).
    """
    env = make_env("PUMA560-v0", episode_seconds=2.5)
    levels = np.array([[3.0, -5.0], [2.0, -1.0], [0.5, -0.25]])
    plain = SMCSPO.from_env(env)
    ff = FeedforwardSMCSPO.from_env(env, levels=levels)
    obs, _ = env.reset(seed=0)
    seen_signs = set()
    for k in range(1500):
        u_plain, _ = plain.predict(obs, episode_start=np.array([k == 0]))
        u_ff, _ = ff.predict(obs, episode_start=np.array([k == 0]))
        qd_ref = obs[6:9]
        expected = np.where(qd_ref > 0, levels[:, 0], np.where(qd_ref < 0, levels[:, 1], 0.0))
        seen_signs.update(np.sign(qd_ref).tolist())
        np.testing.assert_allclose(u_ff - u_plain, expected, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(ff.estimate.perturbation_hat, plain.estimate.perturbation_hat)
        obs, *_ = env.step(u_plain)
    assert {-1.0, 0.0, 1.0} <= seen_signs  # the start (0), then both directions


def test_telling_the_observer_the_whole_torque_would_count_the_friction_twice(make_env) -> None:
    """The design choice of :mod:`agents.feedforward`, measured with the true levels.

    If the SPO integrated ``I^-1 u`` (feedforward included), it would still estimate the whole
    friction and the law would cancel it on top of the feedforward. Measured (paper reference,
    window from 1 s): SMCSPO 7.27 mrad, the feedforward as predicted friction 1.06 mrad, as a
    torque the observer is told 11.53 mrad.
    """

    class ToldTheWholeTorque(FeedforwardSMCSPO):
        def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
            torque = super()._act(obs, values)
            u_ff = self.feedforward(values[6:9])
            inertia = self.nominal_model.inertia(obs[:3])
            self._v = (np.array(self._v) + np.linalg.solve(inertia, u_ff)).tolist()
            return torque

    env = make_env("PUMA560-v0")
    true = env.unwrapped.coulomb

    def error(agent: SMCSPO) -> float:
        return summarise([run_episode(env, agent, 0)], 1.0).error_norm_rms

    plain = error(SMCSPO.from_env(env))
    predicted = error(FeedforwardSMCSPO.from_env(env, levels=true))
    told = error(ToldTheWholeTorque.from_env(env, levels=true))
    assert predicted < 0.2 * plain
    assert told > plain


@pytest.mark.parametrize(
    "levels",
    [np.zeros((2, 2)), [[1.0, -1.0]] * 4, [[-1.0, -1.0]] * 3, [[1.0, 1.0]] * 3, [[np.nan, -1]] * 3],
)
def test_bad_levels_are_a_clear_value_error(make_env, levels) -> None:
    env = make_env("PUMA560-v0", episode_seconds=0.1)
    with pytest.raises(ValueError, match="Coulomb levels"):
        FeedforwardSMCSPO.from_env(env, levels=levels)


# ---------------------------------------------------------------------------------- the fit
def test_the_fit_recovers_the_levels_of_an_exact_rigid_body_torque() -> None:
    """Torque data that are exactly linear in the regressors give the jump to round-off."""
    dt = 1.0 / 600.0
    t = np.arange(4800) * dt
    w = np.pi / 2
    q = np.stack([0.3 * (1 - np.cos(w * t)), 0.2 * (1 - np.cos(w * t)) + 0.1], axis=1)
    qdd = np.stack([0.3 * w * w * np.cos(w * t), 0.2 * w * w * np.cos(w * t)], axis=1)
    # The central differences of the fit see the sampled positions; give them their own values.
    h = 6
    qd_c = np.zeros_like(q)
    qdd_c = np.zeros_like(q)
    qd_c[h:-h] = (q[2 * h :] - q[: -2 * h]) / (2 * h * dt)
    qdd_c[h:-h] = (q[2 * h :] - 2 * q[h:-h] + q[: -2 * h]) / (h * dt) ** 2
    assert np.max(np.abs(qdd_c[h:-h] - qdd[h:-h])) < 1e-3  # and they are the true ones, closely
    levels = np.array([[4.0, -7.0], [2.5, -1.5]])
    friction = np.where(qd_c > 0, levels[:, 0], levels[:, 1])
    torque = 2.0 * qdd_c + 0.4 * qdd_c[:, ::-1] + 5.0 * qd_c + 9.0 * q - 3.0 * q**2 + friction
    jump, terms, samples = fit_coulomb(q, torque, dt, span=h, min_speed=0.05)
    np.testing.assert_allclose(jump, levels[:, 0] - levels[:, 1], rtol=1e-8)
    assert np.all(samples > 4000)
    # The levels themselves only up to the constant the regressors share (see the docstring).
    np.testing.assert_allclose(terms[:, 0] - terms[:, 1], jump, rtol=1e-12)


def test_a_joint_that_never_reverses_cannot_be_identified() -> None:
    t = np.arange(1000) / 600.0
    q = np.stack([np.sin(t), 0.5 * t], axis=1)  # joint 1 only ever moves forward
    with pytest.raises(ValueError, match="joint 1 does not slide in both directions"):
        fit_coulomb(q, np.zeros_like(q), 1.0 / 600.0)
    with pytest.raises(ValueError, match="shape"):
        fit_coulomb(q, np.zeros((10, 2)), 1.0 / 600.0)
    with pytest.raises(ValueError, match="span"):
        fit_coulomb(q, np.zeros_like(q), 1.0 / 600.0, span=0)


@pytest.mark.parametrize(
    ("env_id", "coulomb_friction"),
    [("PUMA560-v0", 10.0), ("PUMA560-v0", True), ("SCARA-v0", 2.0)],
    ids=["PUMA 10 N*m symmetric", "PUMA Corke asymmetric", "SCARA 2 N*m"],
)
def test_identification_recovers_the_plants_coulomb_jump_within_five_percent(
    make_env, env_id, coulomb_friction
) -> None:
    """Measured jump ratios: 1.023/1.009/1.007, 1.005/1.013/0.995 and 1.021/1.001."""
    env = make_env(env_id, coulomb_friction=coulomb_friction)
    true = env.unwrapped.coulomb
    true_jump = true[:, 0] - true[:, 1]
    found = identify_coulomb(env)
    np.testing.assert_allclose(found.jump, true_jump, rtol=JUMP_TOLERANCE)
    # The levels are the jump split evenly: the mean is a constant torque the SPO cancels and
    # no data of the arm separate from gravity.
    np.testing.assert_array_equal(found.levels, np.stack([found.jump / 2, -found.jump / 2], 1))
    # A 3x underestimate, or the 80 % levels, would fail this test.
    assert np.all(np.abs(0.8 * true_jump - found.jump) > JUMP_TOLERANCE * true_jump)


def test_identification_finds_no_friction_where_there_is_none(make_env) -> None:
    found = identify_coulomb(make_env("PUMA560-v0", coulomb_friction=False))
    # Measured: 0 on every joint after clipping (the unclipped jumps are a few 0.1 N*m at most).
    assert np.all(found.jump < 0.5)


def test_the_oracle_uses_exactly_the_plants_levels(make_env) -> None:
    for kwargs in ({}, {"coulomb_friction": (20.0, 5.0, 2.0)}):
        env = make_env("PUMA560-v0", episode_seconds=0.1, **kwargs)
        agent = feedforward_agent("smcspo-ff-oracle", env)
        assert np.array_equal(agent.levels, env.unwrapped.coulomb)
    with pytest.raises(ValueError, match="kind"):
        feedforward_agent("smcspo-ff-magic", env)


# ---------------------------------------------------------------------------------- smcspo-eval
def test_smcspo_ff_beats_smcspo_on_the_paper_reference_in_smcspo_eval() -> None:
    """Corke friction, paper reference, window from 1 s.

    Measured: SMCSPO 7.27 mrad, smcspo-ff 1.03 (ratio 0.141), the oracle 1.06 (0.145).
    """
    result = evaluate(
        ["PUMA560-v0"],
        ["smcspo", "smcspo-ff", "smcspo-ff-oracle"],
        nominals=["paper"],
        claims=False,
    )
    (table,) = result.tables
    runs = {r.key: r for r in table.runs}
    assert set(runs) == {"smcspo", "smcspo-ff", "smcspo-ff-oracle"}
    assert result.summary(runs["smcspo"]).error_norm_rms == pytest.approx(7.27e-3, abs=0.01e-3)
    assert result.ratio(runs["smcspo-ff"], table) < 0.16
    assert result.ratio(runs["smcspo-ff-oracle"], table) < 0.16
    assert result.runner.sensing(runs["smcspo-ff"]) == "encoder"
    doc = report.to_json(result)["envs"]["PUMA560-v0"]["agents"]
    assert "coulomb_levels" not in doc["smcspo"]
    oracle = doc["smcspo-ff-oracle"]["coulomb_levels"]
    true = gym.make("PUMA560-v0").unwrapped.coulomb
    assert [[oracle[j]["Tc+"], oracle[j]["Tc-"]] for j in oracle] == true.tolist()
    found = doc["smcspo-ff"]["coulomb_levels"]
    assert all(found[j]["Tc+"] == -found[j]["Tc-"] > 0 for j in found)


def test_the_feedforward_agents_parse_and_stay_out_of_the_defaults() -> None:
    from smcspo_gym.cli.evaluate import DEFAULT_AGENTS

    for name in ("smcspo-ff", "smcspo-ff-oracle"):
        spec = parse_agent(name)
        assert spec.classical and not spec.needs_velocity and spec.label == name
        assert name not in DEFAULT_AGENTS
    with pytest.raises(ValueError, match="smcspo-ff-oracle"):
        parse_agent("smcspo-fff")


# ---------------------------------------------------------------------------------- RL evaluation
@pytest.mark.rl
def test_evaluation_json_holds_both_baselines_beside_smcspo_and_the_residual(tmp_path) -> None:
    pytest.importorskip("stable_baselines3")
    from smcspo_gym.rl import evaluate as rl_evaluation
    from smcspo_gym.rl.train import TrainConfig, train

    out = str(tmp_path / "run")
    config = TrainConfig(
        out=out,
        timesteps=150,
        hold_steps=2,
        env_kwargs={"episode_seconds": 0.25},
        checkpoint_freq=1000,
        eval_freq=0,
        progress_bar=False,
        verbose=False,
        hyperparameters={"learning_starts": 100, "batch_size": 32, "buffer_size": 5_000},
    )
    train(config)
    with open(os.path.join(out, "evaluation.json")) as f:
        evaluation = json.load(f)
    calibration = evaluation["calibration"]
    true = np.array(calibration["oracle_levels"])
    assert np.array_equal(true, gym.make("PUMA560-v0").unwrapped.coulomb)
    np.testing.assert_allclose(
        calibration["smcspo_ff_jump"], true[:, 0] - true[:, 1], rtol=JUMP_TOLERANCE
    )
    for set_name in ("paper", "held_out"):
        summary = evaluation["sets"][set_name]
        for agent in ("smcspo", "smcspo_ff", "smcspo_ff_oracle", "residual"):
            assert summary[agent]["rms_error"] > 0 and summary[agent]["completed"], agent
        for key in ("smcspo_ff_vs_smcspo", "smcspo_ff_oracle_vs_smcspo", "residual_vs_smcspo_ff"):
            assert set(summary[key]) == {"error_reduction", "torque_increase"}
    # smcspo_ff's episodes use the calibrated levels on every reference.
    refs = [rl_evaluation.Reference(**r) for r in evaluation["references"]]
    start = rl_evaluation.start_pose("PUMA560-v0", config.env_kwargs)
    again = rl_evaluation.policy_metrics(
        "PUMA560-v0",
        config.env_kwargs,
        refs[3],
        start,
        config.seed,
        feedforward=np.array(calibration["smcspo_ff_levels"]),
    )
    assert again["rms_error"] == evaluation["per_reference"][refs[3].name]["smcspo_ff"]["rms_error"]
    table = rl_evaluation.summary_table(evaluation)
    assert "smcspo_ff_oracle (oracle)" in table and "smcspo_ff " in table
