"""``Panda-v0`` with its defaults: the Gymnasium and SB3 checkers, the controller defaults by the
paper's procedure, the compiled physics loop, and the whole suite (eval, observers, sweep, train,
bench) in short runs.
"""

from __future__ import annotations

import json
import types
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym
import smcspo_gym.sim.simulator as sim_module
from agents import SMCSPO
from smcspo_gym.envs.robots import PANDA, PANDA_GAINS
from smcspo_gym.sim.simulator import Simulator

#: check_env's advice that does not apply (as for the other arms, tests/env/test_envs.py).
ACCEPTED_CHECKER_ADVICE = (
    "we recommend using a symmetric and normalized space",
    "observation space minimum value is -infinity",
    "observation space maximum value is infinity",
)


def test_panda_is_registered_with_its_spec() -> None:
    assert "Panda-v0" in smcspo_gym.ALL_ENV_IDS and "Panda-v0" not in smcspo_gym.ENV_IDS
    env = gym.make("Panda-v0")
    try:
        base = env.unwrapped
        assert base.spec_robot is PANDA
        assert base.control_hz == 1000.0 and base.n_substeps == 4 and base.gravity
        assert env.action_space.shape == (7,) and env.observation_space.shape == (28,)
        np.testing.assert_array_equal(env.action_space.high, [87, 87, 87, 87, 12, 12, 12])
        assert list(base.nominal_models) == ["rigid", "diagonal"]
        assert base.encoder.resolution is None  # ideal positions: Franka publishes none
        assert base.sim.sigmoid_friction is not None
    finally:
        env.close()
    env = gym.make("Panda-v0", velocity_sensor=True)
    try:
        assert env.observation_space.shape == (35,)
    finally:
        env.close()


def test_gymnasium_and_sb3_check_env_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    from gymnasium.utils.env_checker import check_env

    monkeypatch.delenv("DISPLAY", raising=False)
    env = gym.make("Panda-v0")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        unexpected = [
            str(w.message)
            for w in caught
            if not any(advice in str(w.message) for advice in ACCEPTED_CHECKER_ADVICE)
        ]
        assert not unexpected
    finally:
        env.close()
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make("Panda-v0")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the same advice, in SB3's words
            sb3_checker.check_env(env, warn=True)
    finally:
        env.close()


def _closed_loop(env_id: str, steps: int, **options: Any) -> list[Any]:
    env = gym.make(env_id, **options)
    try:
        agent = SMCSPO.from_env(env)
        obs, _ = env.reset(seed=3)
        out = []
        for _ in range(steps):
            action, _ = agent.predict(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            out.append((obs.tolist(), reward, info["q"].tolist(), info["perturbation"].tolist()))
            assert not terminated
        return out
    finally:
        env.close()


def test_the_default_gains_follow_the_papers_procedure_and_smcspo_tracks() -> None:
    """lambda_d by eq. (47) at 1 kHz; robust gains about 3x the peak |Psi| SMCSPO meets.

    Over one period of the default reference (4 s) the closed loop's peak |Psi| (measured: 5.7,
    15.0, 7.5, 47.0, 132.7, 89.9, 414.5 rad/s^2) stays below the gains, at a third of them, and
    SMCSPO tracks within 25 mrad RMS on every joint (measured up to 19.6 mrad, on joint 7,
    whose inertia is the smallest; the reference swings each joint by 0.5 rad).
    """
    env = gym.make("Panda-v0", episode_seconds=4.0)
    try:
        agent = SMCSPO.from_env(env)
        np.testing.assert_allclose(agent.lambda_d, 1.0 / (15 * 1e-3))
        np.testing.assert_array_equal(agent.gains.k2, PANDA_GAINS["robust_gain"])
        obs, _ = env.reset(seed=0)
        errors, psi = [], []
        done = False
        while not done:
            action, _ = agent.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            done = truncated
            errors.append(info["q"] - info["q_ref"])
            psi.append(np.abs(info["perturbation"]))
    finally:
        env.close()
    peak = np.max(psi, axis=0)
    ratio = np.array(PANDA_GAINS["robust_gain"]) / peak
    assert np.all(ratio > 2.5) and np.all(ratio < 3.5), ratio
    rms = np.sqrt(np.mean(np.square(errors), axis=0))
    assert np.all(rms < 0.025), rms


@pytest.mark.skipif(sim_module._substeps is None, reason="the compiled extension is not built")
def test_the_seven_joint_compiled_loop_is_bit_identical_to_the_python_loop(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The C loop (7 joints, sigmoid friction) and the Python loop, spied on to show each ran."""
    calls = {"C": 0, "Python": 0}
    real_run = sim_module._substeps.run
    real_step_python = Simulator._step_python

    def spy_run(*args: Any) -> Any:
        calls["C"] += 1
        return real_run(*args)

    def spy_step_python(self: Simulator, tau: list[float], n_substeps: int) -> Any:
        calls["Python"] += 1
        return real_step_python(self, tau, n_substeps)

    monkeypatch.setattr(sim_module, "_substeps", types.SimpleNamespace(run=spy_run))
    monkeypatch.setattr(Simulator, "_step_python", spy_step_python)
    options = {"payload_kg": 0.5, "initial_offset": 0.01}
    native = _closed_loop("Panda-v0", 300, **options)
    assert calls == {"C": 300, "Python": 0}
    monkeypatch.setattr(sim_module, "_substeps", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # "not built": the point of the test
        python = _closed_loop("Panda-v0", 300, **options)
    assert calls == {"C": 300, "Python": 300}
    assert native == python


@pytest.mark.skipif(sim_module._substeps is None, reason="the compiled extension is not built")
def test_armature_and_coulomb_on_seven_joints_run_the_compiled_loop_bit_identically() -> None:
    """Since the kernel (agents.kernel) the C loop inverts ``M + A`` of any size up to 16."""
    kwargs = dict(physics_hz=4000, gravity=True, viscous=None, payload_kg=0.0)
    terms = dict(coulomb=np.tile([1.0, -1.0], (7, 1)), armature=np.full(7, 0.1))
    sims = [Simulator(PANDA, native=native, **terms, **kwargs) for native in (None, False)]
    try:
        assert [s.native for s in sims] == [True, False]
        runs = []
        rng = np.random.default_rng(3)
        torques = [rng.uniform(-20.0, 20.0, 7).tolist() for _ in range(40)]
        for sim in sims:
            sim.reset(np.array(PANDA.home), np.zeros(7))
            runs.append([sim.step(tau, 4) for tau in torques])
        assert runs[0] == runs[1]
        assert runs[0][-1] != runs[0][0]
    finally:
        for sim in sims:
            sim.close()


def test_the_sigmoid_friction_option_switches_gaz_friction() -> None:
    env = gym.make("Panda-v0", sigmoid_friction=False)
    try:
        assert env.unwrapped.sim.sigmoid_friction is None
        env.reset(seed=0)
        q = np.array(PANDA.home)
        qd = np.full(7, 0.5)
        without = env.unwrapped.inverse_dynamics(q, qd, np.zeros(7))
    finally:
        env.close()
    env = gym.make("Panda-v0")
    try:
        env.reset(seed=0)
        with_friction = env.unwrapped.inverse_dynamics(q, qd, np.zeros(7))
    finally:
        env.close()
    # tau_f(0.5 rad/s) of joint 1: p1 / (1 + exp(-p2 (0.5 + p3))) - p1 / (1 + exp(-p2 p3)).
    p1, p2, p3 = PANDA.sigmoid_friction[0]
    expected = p1 / (1 + np.exp(-p2 * (0.5 + p3))) - p1 / (1 + np.exp(-p2 * p3))
    np.testing.assert_allclose(with_friction[0] - without[0], expected, rtol=1e-12)
    assert np.all(with_friction - without > 0)  # against the motion, on every joint


# ------------------------------------------------------------------ the suite, short runs
def test_smcspo_eval_on_the_panda(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from smcspo_gym.cli.evaluate import main

    out = tmp_path / "eval"
    code = main(
        [
            "--env",
            "Panda-v0",
            "--agents",
            "smcspo",
            "smc",
            "--set",
            "episode_seconds=1.5",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    captured = capsys.readouterr()
    printed = captured.out + captured.err
    assert "Panda-v0" in printed
    assert "skipped figs. 6-8 (need smcspo on SCARA-v0)" in printed  # the paper's arms' claims
    results = json.loads((out / "results.json").read_text())
    assert "Panda-v0" in json.dumps(results)


def test_smcspo_sweep_on_the_panda(tmp_path: Path) -> None:
    from smcspo_gym.cli.sweep import main

    out = tmp_path / "sweep"
    code = main(
        [
            "--env",
            "Panda-v0",
            "--agents",
            "smcspo",
            "--set",
            "episode_seconds=1.2",
            "--workers",
            "1",
            "--out",
            str(out),
            "--no-figures",
            "--quiet",
        ]
    )
    assert code == 0
    summary = (out / "summary.csv").read_text().splitlines()
    assert summary[1].startswith("Panda-v0,smcspo,rigid,")


def test_the_observer_suite_has_a_panda_condition() -> None:
    from smcspo_gym.evaluation.observers import CONDITIONS, suite

    assert ("Panda", "Panda-v0", {}) in CONDITIONS
    result = suite.run_suite(
        options={"episode_seconds": 1.5},
        conditions=[("Panda", "Panda-v0", {})],
        sensitivity=None,
        names=("spo", "eso"),
        active=False,
        noise_steps=200,
    )
    assert result is not None


def test_smcspo_bench_has_the_panda_rows() -> None:
    from smcspo_gym import bench

    assert "Panda-v0" in bench.ENV_ROBOTS
    result = bench.run(bench.BenchConfig(steps=30, repeats=1, env_ids=("Panda-v0",), workers=(1,)))
    keys = {row.key for row in result.rows if row.env == "Panda-v0"}
    for key in (
        "raw_pybullet",
        "env_step_default",
        "smcspo_predict_mean",
        "observer_spo_update",
        "closed_loop_smcspo_rtf",
    ):
        assert key in keys


@pytest.mark.rl
@pytest.mark.slow
def test_smcspo_train_on_the_panda_takes_its_residual_defaults_from_the_spec(
    tmp_path: Path,
) -> None:
    pytest.importorskip("stable_baselines3")
    from smcspo_gym.cli.train import main

    out = tmp_path / "run"
    code = main(
        [
            "--env",
            "Panda-v0",
            "--algo",
            "sac",
            "--timesteps",
            "300",
            "--out",
            str(out),
            "--set",
            "episode_seconds=0.1",
            "--eval-freq",
            "300",
            "--quiet",
        ]
    )
    assert code == 0
    config = json.loads((out / "config.json").read_text())
    assert config["env_id"] == "Panda-v0"
    assert config["residual"]["scale"] == list(PANDA.residual_scale)
