"""The observer benchmark (``smcspo-eval --suite observers``), the laws on observers as agent
names, and bring-your-own agents (``--agents MODULE:FACTORY``), issue 13."""

from __future__ import annotations

import contextlib
import csv
import io
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy.signal

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import CTM, observers
from agents.observers import analysis
from smcspo_gym.cli import evaluate as cli
from smcspo_gym.episodes import run_episode
from smcspo_gym.evaluation import observers as suite_mod
from smcspo_gym.evaluation.run import evaluate, parse_agent
from smcspo_gym.factories import FactoryAgent, build_agent, resolve_factory

PNG = b"\x89PNG\r\n\x1a\n"
BYO = "tests.byo_agents"


@pytest.fixture(scope="module")
def scara_stream() -> suite_mod.Stream:
    """One SMCSPO SCARA episode of 1.5 s, recorded as the suite does."""
    return suite_mod.record("SCARA", "SCARA-v0", {"episode_seconds": 1.5})


# ---------------------------------------------------------------------------- the suite
def test_a_small_suite_writes_its_tables_json_csv_and_real_pngs(tmp_path: Path) -> None:
    """In process, one condition and three observers (the quick check of the whole chain)."""
    from smcspo_gym.evaluation.observer_figures import write_observer_figures

    suite = suite_mod.run_suite(
        window_start=0.2,
        options={"episode_seconds": 0.5},
        conditions=suite_mod.CONDITIONS[1:2],
        sensitivity=None,
        names=("spo", "eso", "levant"),
        noise_steps=500,
    )
    text = suite_mod.markdown_observer_tables(suite)
    assert "### Observers, passive: PUMA Corke Coulomb" in text
    assert "| levant | bandwidth | not defined |" in text
    assert "| adrc |" in text and "| smcspo |" in text
    assert "Largest |Psi^_spo - Psi^_eso| over the whole run" in text
    # Start-up and reversals included, the SPO never leaves its boundary layer here: it is the ESO.
    assert max(suite.conditions[0]["spo_vs_eso_max_psi_gap"]) < 1e-8
    files = suite_mod.write_observer_results(suite, tmp_path, {"command": ["test"]})
    assert [f.name for f in files] == ["observers.json", "observers.csv"]
    doc = json.loads(files[0].read_text())
    active = doc["conditions"][0]["active"]
    assert list(active) == ["smcspo", "smc:spo", "smc:eso", "smc:levant"] + [
        "ctm:spo",
        "adrc",
        "ctm:levant",
    ]
    # SMC on the SPO tracks as SMCSPO does (measured: equal to rtol 1e-7; the same SPO).
    np.testing.assert_allclose(active["smc:spo"]["rms_error"], active["smcspo"]["rms_error"])
    figures = write_observer_figures(suite, tmp_path)
    assert len(figures) == 2
    for png in figures:
        data = png.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, png.name


@pytest.mark.slow
def test_the_suite_writes_its_tables_json_csv_and_real_pngs_end_to_end(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The CLI on tiny episodes (0.6 s; to keep it short, Levant's noise gain on 2000 samples
    and the figures' sinusoidal drive at three frequencies)."""
    from smcspo_gym.evaluation import observer_figures

    real = suite_mod.run_suite
    monkeypatch.setattr(suite_mod, "run_suite", lambda **kw: real(**kw, noise_steps=2000))
    monkeypatch.setattr(observer_figures, "SINE_GRID", np.array([0.5, 1.0, 2.0]))
    out_dir = tmp_path / "obs"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(
            [
                "--suite",
                "observers",
                "--set",
                "episode_seconds=0.6",
                "--window-start",
                "0.2",
                "--out",
                str(out_dir),
                "--quiet",
            ]
        )
    assert code == 0
    text = out.getvalue()
    labels = [c[0] for c in suite_mod.CONDITIONS] + [suite_mod.SENSITIVITY[0]]
    for label in labels:
        assert f"### Observers, passive: {label}" in text
    for label in labels[:-1]:  # every condition but the encoder-sensitivity one
        assert f"### Observers, active: {label}" in text
    assert "| adrc |" in text and "| smc:eso |" in text and "| ctm:levant |" in text
    doc = json.loads((out_dir / "observers.json").read_text())
    assert doc["suite"] == "observers" and doc["window_start"] == 0.2
    assert [c["label"] for c in doc["conditions"]] == labels
    puma = doc["conditions"][1]
    assert set(puma["passive"]) == {"poles", "bandwidth"}
    assert puma["passive"]["bandwidth"]["levant"] is None  # the rule is not defined for it
    for name in observers.NAMES:
        e = puma["passive"]["poles"][name]
        assert len(e["psi_rel_rms"]) == 3 and all(np.isfinite(e["psi_rel_rms"]))
    assert doc["conditions"][-1]["active"] is None  # the 1000-count condition: passive only
    assert all(c["active"] is not None for c in doc["conditions"][:-1])
    rows = list(csv.DictReader(io.StringIO((out_dir / "observers.csv").read_text())))
    passive = [r for r in rows if r["scoring"] == "passive"]
    active = [r for r in rows if r["scoring"] == "active"]
    # SCARA, PUMA x 2, Panda, PUMA 1000 counts: 2 + 3 + 3 + 7 + 3 joints; 8 observers poles,
    # 7 bandwidth (no Levant).
    assert len(passive) == 15 * (2 + 3 + 3 + 7 + 3)
    assert len(active) == 17 * (2 + 3 + 3 + 7)  # SMCSPO + 2 laws x 8 observers
    pngs = sorted(out_dir.glob("*.png"))
    assert len(pngs) == 2 * len(labels)
    for png in pngs:
        data = png.read_bytes()
        assert data.startswith(PNG) and len(data) > 10_000, png.name


def test_the_suite_refuses_envs_agents_and_options_it_sets_itself(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for extra in (["--env", "SCARA-v0"], ["--agents", "smc"], ["--nominal", "paper"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(["--suite", "observers", "--out", str(tmp_path / "x"), *extra])
        assert exc.value.code == 2
        assert f"drop {extra[0]}" in capsys.readouterr().err
    code = cli.main(
        ["--suite", "observers", "--set", "encoder_counts=2000", "--out", str(tmp_path / "y")]
    )
    assert code == 2
    assert "'encoder_counts'" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()


# ---------------------------------------------------------------------------- passive scoring
def test_the_recorded_positions_are_the_encoder_readings_of_the_true_angles() -> None:
    stream = suite_mod.record("PUMA", "PUMA560-v0", {"episode_seconds": 0.3})
    env = gym.make("PUMA560-v0")
    try:
        expected = np.array([env.unwrapped.encoder.read(q) for q in stream.trace.q])
    finally:
        env.close()
    assert stream.resolution is not None and np.all(stream.resolution > 0)
    np.testing.assert_array_equal(stream.q_meas, expected)
    assert not np.array_equal(stream.q_meas, stream.trace.q)  # they are quantised


def test_passive_scores_align_each_estimate_with_the_psi_of_the_period_just_ended(
    scara_stream: suite_mod.Stream,
) -> None:
    """The ESO's analytic ``Psi^/Psi`` fed with the recorded ``Psi`` (ZOH) predicts the driven
    estimate row for row, and the score is the one of that alignment.

    The prediction at ``t_k`` has seen ``Psi_0 .. Psi_(k-1)``: it meets the driven row ``k - 1``
    to 0.05 % (relative RMS after 0.2 s); shifted by one sample it misses by over 30 times more.
    """
    s = scara_stream
    ob = suite_mod.make_observer("eso", s, "poles")
    psi_hat, qd_hat = suite_mod.drive(ob, s)
    t, psi, qd = suite_mod.aligned_truth(s)
    assert psi_hat.shape == psi.shape == qd.shape == (s.trace.steps - 1, 2)
    np.testing.assert_array_equal(psi, s.trace.perturbation[:-1])
    np.testing.assert_array_equal(t, s.trace.time[1:])
    mask = t >= 0.2
    for j in range(2):
        _, pred, _ = scipy.signal.lsim(
            analysis.transfer_function("eso", float(ob.omega[j])),
            s.trace.perturbation[:, j],
            s.trace.time,
            interp=False,
        )
        aligned = pred[1:]  # the prediction at t_k, k >= 1
        err = np.sqrt(np.mean((psi_hat[mask, j] - aligned[mask]) ** 2))
        scale = np.sqrt(np.mean(aligned[mask] ** 2))
        shifted = np.sqrt(np.mean((psi_hat[mask, j][1:] - aligned[mask][:-1]) ** 2))
        assert err < 5e-4 * scale, (j, err / scale)
        assert shifted > 30 * err
    scores = suite_mod.score(psi_hat, qd_hat, s, window_start=0.2)
    expected = np.sqrt(np.mean((psi_hat[mask] - psi[mask]) ** 2, axis=0)) / np.sqrt(
        np.mean(psi[mask] ** 2, axis=0)
    )
    np.testing.assert_allclose(scores["psi_rel_rms"], expected, rtol=1e-12)
    np.testing.assert_allclose(
        scores["qd_rms"], np.sqrt(np.mean((qd_hat[mask] - qd[mask]) ** 2, axis=0)), rtol=1e-12
    )


def test_the_eso_at_the_spos_lambda_d_scores_as_the_spo_where_the_spo_does_not_saturate(
    scara_stream: suite_mod.Stream,
) -> None:
    """On SCARA the SPO stays in its boundary layer: both score alike (eq. (45) for both)."""
    scores = suite_mod.passive_scores(
        scara_stream, 0.2, names=("spo", "eso", "so"), tunings=("poles",), noise_steps=1000
    )["poles"]
    for key in ("psi_rel_rms", "qd_rms", "reversal_peak", "startup_peak", "bandwidth_3db"):
        np.testing.assert_allclose(scores["spo"][key], scores["eso"][key], rtol=1e-6, err_msg=key)
    assert scores["spo"]["noise_gain"] == pytest.approx(scores["eso"]["noise_gain"], rel=1e-6)
    # The SO has no Psi^: its Psi~ is -Psi exactly.
    np.testing.assert_allclose(scores["so"]["psi_rel_rms"], 1.0, rtol=1e-12)


def test_the_bandwidth_rule_equalises_the_bandwidths_the_table_reports(
    scara_stream: suite_mod.Stream,
) -> None:
    rows = suite_mod.passive_scores(
        scara_stream, 0.2, names=("eso", "dob", "kalman", "tde"), noise_steps=1000
    )
    target = rows["poles"]["eso"]["bandwidth_3db"]
    np.testing.assert_allclose(target, 0.510 * scara_stream.lambda_d, rtol=2e-3)
    for name in ("dob", "kalman", "tde"):
        np.testing.assert_allclose(rows["bandwidth"][name]["bandwidth_3db"], target, rtol=1e-3)
        assert not np.allclose(rows["poles"][name]["bandwidth_3db"], target, rtol=1e-2)


@pytest.mark.parametrize("name", ("eso", "dob", "kalman", "tde"))
def test_the_sinusoidal_drive_measures_the_analytic_psi_tilde_response(name: str) -> None:
    """The figure's measured ``Psi~/Psi`` (exact samples of ``q'' = A sin wt``) is the analytic
    one to 0.5 % from 0.1 to 2 lambda_d, at PUMA's 600 Hz."""

    class Unit:
        n_joints = 1

        def inertia(self, q: Any) -> np.ndarray:
            return np.eye(1)

    dt, lam = 1.0 / 600.0, 50.0
    for w in (5.0, 25.0, 50.0, 100.0):
        ob = observers.make(name, Unit(), dt, lam)
        measured = suite_mod.sine_response(ob, w)[0]
        analytic = analysis.frequency_response(name, lam, [w], "psi_tilde", dt=dt)[0]
        assert abs(measured - analytic) < 5e-3 * abs(analytic), (w, measured, analytic)


# ---------------------------------------------------------------------------- agent names
def test_laws_on_observers_are_agent_names_that_need_positions_only() -> None:
    for text in ("smc:eso", "ctm:dob", "adrc", "smc:levant", "ctm:kalman"):
        spec = parse_agent(text)
        assert spec.classical and not spec.needs_velocity and spec.label == text
    with pytest.raises(ValueError, match="unknown observer 'foo'.*'eso'"):
        parse_agent("smc:foo")


def test_adrc_in_smcspo_eval_is_ctm_on_the_eso_and_the_kalman_filter_gets_the_resolution() -> None:
    ev = evaluate(
        ["PUMA560-v0"],
        ["adrc", "ctm:kalman"],
        options={"episode_seconds": 0.3},
        nominals=["paper"],
        window_start=0.1,
        claims=False,
    )
    run = ev.find("PUMA560-v0", "adrc")
    assert run is not None and ev.runner.sensing(run) == "encoder"
    env = gym.make("PUMA560-v0", episode_seconds=0.3)
    try:
        own = run_episode(env, CTM.from_env(env, observer="eso"), 0)
        np.testing.assert_array_equal(ev.traces(run)[0].torque, own.torque)
        resolution = env.unwrapped.encoder.resolution
        kalman = ev.runner.prepare(ev.find("PUMA560-v0", "ctm:kalman"))[1].observer
        np.testing.assert_allclose(kalman.covariances["R"], resolution**2 / 12.0)
    finally:
        env.close()


# ---------------------------------------------------------------------------- bring your own
def test_a_factory_agent_runs_and_a_plain_predict_gives_the_builtin_torques() -> None:
    ev = evaluate(
        ["PUMA560-v0"],
        ["adrc", f"{BYO}:plain_ctm", f"{BYO}:sb3_adrc"],
        options={"episode_seconds": 0.3},
        nominals=["paper"],
        window_start=0.1,
        claims=False,
    )
    reference = ev.traces(ev.find("PUMA560-v0", "adrc"))[0]
    for name in ("plain_ctm", "sb3_adrc"):
        run = ev.find("PUMA560-v0", f"{BYO}:{name}")
        assert run is not None and run.agent.label == f"{BYO}:{name}"
        trace = ev.traces(run)[0]
        np.testing.assert_array_equal(trace.torque, reference.torque)
        np.testing.assert_array_equal(trace.qd_hat, reference.qd_hat)  # estimate recorded


def test_the_factory_adapter_calls_reset_and_passes_a_plain_action_with_the_state() -> None:
    env = gym.make("PUMA560-v0", episode_seconds=0.1)
    try:
        agent = build_agent(f"{BYO}:plain_ctm", env)
        assert isinstance(agent, FactoryAgent)
        trace = run_episode(env, agent, 0)
        assert agent.agent.resets == 1 and trace.steps == 60
        action, state = agent.predict(np.zeros(12), state="s")
        assert state == "s" and np.shape(action) == (3,)
    finally:
        env.close()


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nosuchmodule_xyz:make", "cannot import module 'nosuchmodule_xyz'"),
        (f"{BYO}:missing", f"module '{BYO}' has no attribute 'missing'"),
        (f"{BYO}:NOT_CALLABLE", "is a int, not a callable factory"),
    ],
)
def test_a_bad_factory_path_is_an_error_naming_it(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=f"agent '{spec}'.*{message}"):
        parse_agent(spec)
    with pytest.raises(ValueError, match=message):
        resolve_factory(spec)


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("raises", "the factory raised RuntimeError: no agent for this env"),
        ("no_predict", "returned object .* no callable predict"),
    ],
)
def test_a_factory_that_raises_or_returns_no_agent_fails_before_any_episode(
    name: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = f"{BYO}:{name}"
    with pytest.raises(ValueError, match=message):
        evaluate(["PUMA560-v0"], [spec], options={"episode_seconds": 0.3}, window_start=0.1)
    out = tmp_path / "out"
    code = cli.main(
        ["--agents", spec, "--env", "PUMA560-v0", "--set", "episode_seconds=0.3"]
        + ["--window-start", "0.1", "--out", str(out), "--quiet", "--no-claims"]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert f"agent '{spec}'" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
