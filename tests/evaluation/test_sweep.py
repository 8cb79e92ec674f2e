"""smcspo-sweep: grid validation, rows and summary, both backends, resume after SIGKILL, faults.

Episodes are tiny (``episode_seconds=0.05``, 30 PUMA control steps, metrics window from 0 s)
except in the kill test, which needs a sweep that is still running when it is killed. The agent
factories live in ``tests/sweep_agents.py``.
"""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents import SMC, SMCSPO
from smcspo_gym import __version__
from smcspo_gym.cli.sweep import main
from smcspo_gym.episodes import run_episode, summarise
from smcspo_gym.sweep import SweepSpec, run_sweep
from smcspo_gym.sweep.backends import LocalBackend, RayBackend, make_backend
from smcspo_gym.sweep.cells import cell_key
from smcspo_gym.sweep.grid import parse_axis, split_values
from smcspo_gym.sweep.report import ratio_grid, summary_rows

TESTS = Path(__file__).parents[1]  # where sweep_agents.py lives
TINY = ["--set", "episode_seconds=0.05", "--window-start", "0"]
ENV = "PUMA560-v0"


def read_rows(folder: Path) -> list[dict[str, str]]:
    with open(folder / "episodes.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def by_key(rows: list[dict[str, str]], drop: tuple[str, ...] = ("wall_seconds",)) -> dict:
    return {r["key"]: {k: v for k, v in r.items() if k not in drop} for r in rows}


def tiny_spec(agents=("smcspo", "smc"), grid=None, seeds=(0, 1)) -> SweepSpec:
    return SweepSpec.build(
        envs=[ENV],
        agents=list(agents),
        grid=grid if grid is not None else {"payload_kg": [0, 2], "coulomb_friction": [False]},
        fixed={"episode_seconds": 0.05},
        seeds=list(seeds),
        window_start=0.0,
    )


# ---------------------------------------------------------------------------------- the grid
def test_grid_values_split_at_commas_outside_brackets_and_parse_as_on_the_command_line():
    assert split_values("false,[1, 2.5, 3],(4,5),'a,b'") == [
        "false",
        "[1, 2.5, 3]",
        "(4,5)",
        "'a,b'",
    ]
    assert parse_axis("coulomb_friction=false,true,[1,2,3]") == (
        "coulomb_friction",
        [False, True, [1, 2, 3]],
    )
    assert parse_axis("payload_kg = 0, 1.5") == ("payload_kg", [0, 1.5])
    with pytest.raises(ValueError, match="name=value1"):
        parse_axis("payload_kg")
    with pytest.raises(ValueError, match="empty value"):
        parse_axis("payload_kg=0,,1")


def test_the_grid_is_envs_times_agents_times_conditions_times_seeds():
    spec = tiny_spec(grid={"payload_kg": [0, 1, 2], "coulomb_friction": [False, True]})
    cells = spec.cells()
    assert len(cells) == 1 * 2 * 3 * 2 * 2
    assert len({c.key for c in cells}) == len(cells)
    combos = {
        (c.agent, c.columns["payload_kg"], c.columns["coulomb_friction"], c.seed) for c in cells
    }
    assert len(combos) == len(cells)
    assert all(c.columns["episode_seconds"] == "0.05" for c in cells)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--grid", "payload=0,1"], "unknown env option 'payload'"),
        (["--grid", "velocity_sensor=true"], "unknown env option 'velocity_sensor'"),
        (["--grid", "payload_kg=0,heavy"], "payload_kg must be a number"),
        (["--grid", "payload_kg=0,-1"], "payload_kg must be a finite number >= 0"),
        (["--grid", "payload_kg=0,0"], "has a value twice"),
        (["--grid", "payload_kg=0", "payload_kg=1"], "twice"),
        (["--grid", "payload_kg=0,0.0"], "are the same episode"),
        (["--grid", "control_hz=600,700"], "whole multiple of control_hz"),
        (["--grid", "coulomb_friction=[1,2]"], "3 numbers"),
        (["--agents", "smcspo", "pid"], "unknown agent 'pid'"),
        (["--agents", "no_such_module_xyz:make"], "cannot import module 'no_such_module_xyz'"),
        (["--agents", "sweep_agents:missing"], "has no attribute 'missing'"),
        (["--agents", "sweep_agents:NOT_CALLABLE"], "not a callable factory"),
        (["--agents", "residual:/no/such/model.zip"], "model file not found"),
        (["--env", "Pendulum-v1"], "unknown env 'Pendulum-v1'"),
        (["--nominal", "exact"], "no nominal model 'exact'"),
        (["--seeds", "0", "0"], "a seed is given twice"),
        (["--window-start", "0.05"], "after the last control step"),
        (["--grid", "payload_kg=0,1", "--heatmap", "payload_kg,gravity"], "not a grid axis"),
        (["--baseline", "ctm"], "--baseline 'ctm' is not one of the agents"),
        (["--backend", "local", "--address", "auto"], "--address is for --backend ray"),
    ],
)
def test_a_bad_value_anywhere_exits_2_before_any_work(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    base = ["--env", ENV, "--agents", "smcspo", "smc", *TINY, "--out", str(out), "--quiet"]
    status = main(base + args)  # a later --window-start overrides TINY's
    assert status == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.startswith("smcspo-sweep: error:") and err.count("\n") == 1
    assert not out.exists()  # no folder, no file: nothing ran


def test_a_bad_argument_type_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--seeds", "-1"])
    assert exit_info.value.code == 2
    assert "non-negative integer" in capsys.readouterr().err


def test_any_option_of_the_options_table_is_a_grid_axis_and_validated_by_env_options():
    from smcspo_gym.envs.options import env_option_names

    spec = tiny_spec(grid={"tachometer_ripple": [0.0, 0.1]})
    assert "tachometer_ripple" in env_option_names()
    assert {c.columns["tachometer_ripple"] for c in spec.cells()} == {"0.0", "0.1"}
    with pytest.raises(ValueError, match="tachometer_ripple must be a finite number >= 0"):
        tiny_spec(grid={"tachometer_ripple": [0.0, -0.1]}).cells()


def test_a_cell_key_hashes_the_full_resolved_spec():
    a = tiny_spec(grid={"payload_kg": [0]}, seeds=(0,)).cells()
    b = tiny_spec(grid={"payload_kg": [0.0]}, seeds=(0,)).cells()
    assert [c.key for c in a] == [c.key for c in b]  # 0 and 0.0 resolve to the same episode
    options = {"payload_kg": 0.0}
    key = cell_key(__version__, ENV, options, "smcspo", "paper", 0, 0.0)
    assert key != cell_key("9.9.9", ENV, options, "smcspo", "paper", 0, 0.0)
    assert key != cell_key(__version__, ENV, {"payload_kg": 1.0}, "smcspo", "paper", 0, 0.0)
    assert key != cell_key(__version__, ENV, options, "smc", "paper", 0, 0.0)
    assert key != cell_key(__version__, ENV, options, "smcspo", "paper", 1, 0.0)
    assert key != cell_key(__version__, ENV, options, "smcspo", "paper", 0, 1.0)


def test_a_trained_agents_cell_key_hashes_the_model_files_content_not_its_path(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_bytes(b"the first model")
    (run / "config.json").write_text('{"algo": "sac", "residual": {"scale": 1.0}}')

    def keys(agent: str) -> list[str]:
        return [c.key for c in tiny_spec(agents=(agent,), grid={"payload_kg": [0]}).cells()]

    first = keys(f"residual:{run / 'model.zip'}")
    assert keys(f"residual:{run / 'model.zip'}") == first  # same content, same cells
    (run / "model.zip").write_bytes(b"a model retrained at the same path")
    retrained = keys(f"residual:{run / 'model.zip'}")
    assert set(retrained).isdisjoint(first)  # new cells: the rerun runs them
    (run / "config.json").write_text('{"algo": "sac", "residual": {"scale": 0.5}}')
    assert set(keys(f"residual:{run / 'model.zip'}")).isdisjoint(retrained)
    (run / "model.zip").write_bytes(b"the first model")
    (run / "config.json").write_text('{"algo": "sac", "residual": {"scale": 1.0}}')
    assert keys(f"residual:{run / 'model.zip'}") == first
    # A run folder names the same files as its model.zip: the same content hash.
    from smcspo_gym.sweep.agent_specs import model_digest

    assert model_digest(str(run)) == model_digest(str(run / "model.zip"))


# ---------------------------------------------------------------------------------- rows
@pytest.fixture(scope="module")
def local_run(tmp_path_factory) -> tuple[Path, Any]:
    out = tmp_path_factory.mktemp("local")
    spec = tiny_spec(agents=("smcspo", "smc", "sweep_agents:smcspo"))
    result = run_sweep(spec, out, backend=LocalBackend(2), heatmap=None)
    return out, result


def _direct(agent_cls, velocity_sensor: bool, payload: float, seed: int):
    env = gym.make(
        ENV,
        payload_kg=payload,
        coulomb_friction=False,
        episode_seconds=0.05,
        velocity_sensor=velocity_sensor,
    )
    try:
        trace = run_episode(env, agent_cls.from_env(env, nominal="paper"), seed)
    finally:
        env.close()
    return trace, summarise([trace], 0.0)


def test_each_row_is_one_episode_measured_by_the_one_metrics_definition(local_run):
    out, result = local_run
    rows = read_rows(out)
    assert len(rows) == result.new == 3 * 2 * 2 and result.skipped == 0
    assert len({r["key"] for r in rows}) == len(rows)
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows)
    for agent, cls, tachometer in (("smcspo", SMCSPO, False), ("smc", SMC, True)):
        row = next(
            r for r in rows if r["agent"] == agent and r["payload_kg"] == "2" and r["seed"] == "1"
        )
        trace, summary = _direct(cls, tachometer, 2.0, 1)
        assert int(row["steps"]) == trace.steps == 30
        assert float(row["error_norm_rms"]) == summary.error_norm_rms
        assert float(row["torque_norm_rms"]) == summary.torque_norm_rms
        assert float(row["torque_step_norm_rms"]) == summary.torque_step_norm_rms > 0
        for j in range(3):
            assert float(row[f"rms_error_j{j + 1}"]) == summary.rms_error[j]
            assert float(row[f"max_error_j{j + 1}"]) == summary.max_error[j]
            assert float(row[f"rms_torque_j{j + 1}"]) == summary.rms_torque[j]
            assert float(row[f"rms_torque_step_j{j + 1}"]) == summary.rms_torque_step[j]
        assert row["env"] == ENV and row["nominal"] == "paper"
        assert row["coulomb_friction"] == "false" and row["episode_seconds"] == "0.05"
        assert float(row["wall_seconds"]) > 0


def test_a_row_has_the_numbers_smcspo_eval_reports_for_the_same_agent_condition_and_seed(
    local_run,
):
    from smcspo_gym.evaluation import evaluate

    out, _ = local_run
    options = {"payload_kg": 2, "coulomb_friction": False, "episode_seconds": 0.05}
    ev = evaluate(
        [ENV], ["smcspo", "smc"], options=options, seeds=[1], nominals=["paper"],
        window_start=0.0, claims=False,
    )  # fmt: skip
    rows = read_rows(out)
    for agent in ("smcspo", "smc"):
        summary = ev.summary(ev.find(ENV, agent))
        row = next(r for r in rows if (r["agent"], r["payload_kg"], r["seed"]) == (agent, "2", "1"))
        assert float(row["error_norm_rms"]) == summary.error_norm_rms
        assert [float(row[f"max_error_j{j}"]) for j in (1, 2, 3)] == list(summary.max_error)


def test_smc_gets_the_tachometer_as_in_smcspo_eval(local_run):
    out, _ = local_run
    row = next(r for r in read_rows(out) if r["agent"] == "smc" and r["payload_kg"] == "0")
    _, with_tachometer = _direct(SMC, True, 0.0, int(row["seed"]))
    assert float(row["error_norm_rms"]) == with_tachometer.error_norm_rms


def test_a_factory_agent_runs_like_the_named_agent_it_builds(local_run):
    out, _ = local_run
    rows = read_rows(out)
    metrics = ("error_norm_rms", "rms_torque_j2", "rms_torque_step_j3", "max_error_j1")
    for row in (r for r in rows if r["agent"] == "smcspo"):
        twin = next(
            r
            for r in rows
            if r["agent"] == "sweep_agents:smcspo"
            and (r["payload_kg"], r["seed"]) == (row["payload_kg"], row["seed"])
        )
        assert twin["nominal"] == "" and twin["key"] != row["key"]
        assert [twin[m] for m in metrics] == [row[m] for m in metrics]


def test_the_summary_groups_seeds_with_mean_sample_std_min_and_max(local_run):
    out, _ = local_run
    rows = read_rows(out)
    with open(out / "summary.csv", newline="") as handle:
        summary = list(csv.DictReader(handle))
    assert len(summary) == 3 * 2  # agents x conditions
    for entry in summary:
        members = [
            float(r["error_norm_rms"])
            for r in rows
            if (r["agent"], r["payload_kg"]) == (entry["agent"], entry["payload_kg"])
        ]
        assert int(entry["episodes"]) == len(members) == 2 and entry["failed"] == "0"
        assert float(entry["error_norm_rms_mean"]) == pytest.approx(np.mean(members), rel=1e-15)
        assert float(entry["error_norm_rms_std"]) == pytest.approx(
            np.std(members, ddof=1), rel=1e-12
        )
        assert float(entry["error_norm_rms_min"]) == min(members)
        assert float(entry["error_norm_rms_max"]) == max(members)


def test_the_summary_counts_failures_apart_and_leaves_the_spread_of_one_episode_empty():
    rows = [
        {"env": "E", "agent": "a", "status": "ok", "m": "2.0"},
        {"env": "E", "agent": "a", "status": "failed", "m": ""},
    ]
    (entry,) = summary_rows(rows, ["env", "agent"], ["m"])
    assert (entry["episodes"], entry["failed"]) == (1, 1)
    assert entry["m_mean"] == entry["m_min"] == entry["m_max"] == 2.0
    assert entry["m_std"] == ""


def test_the_heatmap_ratio_is_agent_over_baseline_per_condition_averaged_over_other_axes():
    rows = []
    for x in ("0", "1"):
        for z in ("a", "b"):
            for noise in (0.9, 1.1):  # two seeds
                base = 1.0 + int(x)
                factor = {"a": 2.0, "b": 4.0}[z]
                for agent, value in (("base", base * noise), ("other", factor * base * noise)):
                    rows.append(
                        {"env": "E", "agent": agent, "status": "ok", "x": x, "y": "0", "z": z}
                        | {"error_norm_rms": repr(value)}
                    )
    grid = ratio_grid(rows, "E", "other", "base", "x", "y", ["0", "1"], ["0", "1"], ["z"])
    np.testing.assert_allclose(grid[0], [3.0, 3.0], rtol=1e-14)  # mean of 2 and 4
    assert np.isnan(grid[1]).all()  # no episode at y=1
    same = ratio_grid(rows, "E", "base", "base", "x", "y", ["0", "1"], ["0"], ["z"])
    assert (same == 1.0).all()


def test_the_cli_writes_a_heatmap_and_exits_0_when_all_ran(tmp_path, capsys):
    out = tmp_path / "s"
    argv = [
        "--env", ENV, "--agents", "smcspo", "ctm", *TINY, "--seeds", "0",
        "--grid", "payload_kg=0,1", "coulomb_friction=false,true",
        "--heatmap", "payload_kg,coulomb_friction", "--workers", "2", "--out", str(out), "--quiet",
    ]  # fmt: skip
    assert main(argv) == 0
    assert (out / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    stored = json.loads((out / "sweep.json").read_text())
    assert stored["version"] == __version__
    assert stored["grid"] == [["payload_kg", [0, 1]], ["coulomb_friction", [False, True]]]
    assert "8 cells: 8 run now, 0 already recorded, 0 failed" in capsys.readouterr().out
    assert len(read_rows(out)) == 8


def test_a_toml_spec_defines_the_sweep_and_the_command_line_overrides_it(tmp_path):
    spec = tmp_path / "sweep.toml"
    out = tmp_path / "from-toml"
    spec.write_text(
        f'env = "{ENV}"\nagents = ["smcspo"]\nseeds = [0, 1]\nwindow_start = 0.0\n'
        f'out = "{out}"\nworkers = 1\n[grid]\npayload_kg = [0, 1.5]\n'
        "[set]\nepisode_seconds = 0.05\n"
    )
    assert main(["--spec", str(spec), "--seeds", "3", "--quiet", "--no-figures"]) == 0
    rows = read_rows(out)
    assert sorted((r["payload_kg"], r["seed"]) for r in rows) == [("0", "3"), ("1.5", "3")]
    bad = tmp_path / "bad.toml"
    bad.write_text('agents = ["smcspo"]\ngird = {payload_kg = [0]}\n')
    assert main(["--spec", str(bad), "--quiet"]) == 2
    bad.write_text("agents = [\n")
    assert main(["--spec", str(bad), "--quiet"]) == 2


# ---------------------------------------------------------------------------------- resume
def test_a_rerun_computes_only_the_missing_cells_and_drops_a_line_cut_short(tmp_path):
    out = tmp_path / "resume"
    spec = tiny_spec()
    first = run_sweep(spec, out, backend=LocalBackend(2))
    assert first.new == 8
    reference = by_key(read_rows(out))
    lines = (out / "episodes.csv").read_text().splitlines(keepends=True)
    cut = lines[:-3] + [lines[-3][:25]]  # 2 rows lost and one cut mid-line, as a crash may do
    (out / "episodes.csv").write_text("".join(cut))
    again = run_sweep(spec, out, backend=LocalBackend(2))
    assert (again.new, again.skipped) == (3, 5)
    rows = read_rows(out)
    assert len(rows) == 8 and by_key(rows) == reference
    assert run_sweep(spec, out, backend=LocalBackend(1)).new == 0
    assert len(read_rows(out)) == 8


def test_a_rerun_with_another_spec_is_refused_with_what_differs(tmp_path, capsys):
    out = tmp_path / "spec"
    base = ["--env", ENV, "--agents", "smcspo", *TINY, "--out", str(out), "--quiet"]
    assert main([*base, "--seeds", "0", "--no-figures"]) == 0
    before = (out / "episodes.csv").read_text()
    assert main([*base, "--seeds", "0", "1", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "holds another sweep" in err and "seeds" in err
    assert (out / "episodes.csv").read_text() == before


def _sweep_command(out: Path) -> list[str]:
    return [
        sys.executable, "-m", "smcspo_gym.cli.sweep", "--env", ENV, "--agents", "smcspo", "smc",
        "--grid", "payload_kg=0,1,2,3", "--seeds", "0", "1", "--set", "episode_seconds=2",
        "--workers", "2", "--no-figures", "--quiet", "--out", str(out),
    ]  # fmt: skip


@pytest.mark.slow  # about 10 s; CI runs it (pytest runs every test there)
def test_a_sweep_killed_with_sigkill_resumes_each_cell_exactly_once_with_the_same_values(
    tmp_path,
):
    out = tmp_path / "killed"
    process = subprocess.Popen(
        _sweep_command(out),
        start_new_session=True,  # its own process group: the workers die with it
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    log = out / "episodes.csv"
    while time.monotonic() < deadline:
        if log.exists() and len(log.read_text().splitlines()) >= 1 + 3:
            break
        assert process.poll() is None, "the sweep ended before it could be killed"
        time.sleep(0.01)
    os.killpg(process.pid, signal.SIGKILL)
    assert process.wait(timeout=30) == -signal.SIGKILL
    written = log.read_text()
    assert 1 + 3 <= len(written.splitlines()) < 1 + 16, "the kill did not land mid-run"
    time.sleep(1.0)
    assert log.read_text() == written  # no process of the killed sweep writes afterwards
    first = read_rows(out)
    resumed = subprocess.run(_sweep_command(out), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{16 - len(first)} run now, {len(first)} already recorded" in resumed.stdout
    rows = read_rows(out)
    assert len(rows) == 16 and len({r["key"] for r in rows}) == 16
    assert by_key(rows[: len(first)]) == by_key(first)
    whole = tmp_path / "whole"
    done = subprocess.run(_sweep_command(whole), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert by_key(rows) == by_key(read_rows(whole))


# ---------------------------------------------------------------------------------- faults
FAULTY = ("smcspo", "sweep_agents:raises", "sweep_agents:dies", "sweep_agents:not_an_agent")


def _check_faults(rows: list[dict[str, str]], died: str) -> None:
    status = {(r["agent"], r["seed"]): (r["status"], r["error"]) for r in rows}
    assert len(status) == len(rows) == 4 * 2
    for seed in ("0", "1"):
        assert status[("smcspo", seed)] == ("ok", "")
        assert status[("sweep_agents:raises", seed)] == ("failed", "RuntimeError: boom at step 4")
        assert status[("sweep_agents:dies", seed)][0] == "failed"
        assert died in status[("sweep_agents:dies", seed)][1]
        assert status[("sweep_agents:not_an_agent", seed)][0] == "failed"
        assert (
            "returned int 42, which has no callable predict"
            in status[("sweep_agents:not_an_agent", seed)][1]
        )
    failed = [r for r in rows if r["status"] == "failed"]
    assert all(r["error_norm_rms"] == "" for r in failed)


def test_an_episode_that_raises_or_kills_its_worker_is_a_failed_row_and_the_sweep_goes_on(
    tmp_path, capsys
):
    out = tmp_path / "faults"
    argv = [
        "--env", ENV, "--agents", *FAULTY, *TINY, "--seeds", "0", "1", "--workers", "2",
        "--out", str(out), "--quiet", "--no-figures",
    ]  # fmt: skip
    assert main(argv) == 1  # something failed
    rows = read_rows(out)
    _check_faults(rows, "worker process died (exit code 3)")
    assert "6 failed" in capsys.readouterr().out
    assert main(argv) == 1  # a rerun runs nothing again and still reports the failures
    assert len(read_rows(out)) == 8


def test_a_hung_episode_times_out_as_a_failed_row_and_the_sweep_goes_on(tmp_path, capsys):
    out = tmp_path / "hung"
    argv = [
        "--env", ENV, "--agents", "sweep_agents:hangs", "smcspo", *TINY, "--workers", "1",
        "--episode-timeout", "20", "--out", str(out), "--quiet", "--no-figures",
    ]  # fmt: skip
    start = time.perf_counter()
    assert main(argv) == 1
    assert time.perf_counter() - start < 120  # not hung for ever
    status = {r["agent"]: r for r in read_rows(out)}
    hung = status["sweep_agents:hangs"]
    assert hung["status"] == "failed"
    assert "timed out: the episode ran longer than 20 s" in hung["error"]
    assert float(hung["wall_seconds"]) >= 20.0
    assert status["smcspo"]["status"] == "ok"  # the next cell ran on a fresh worker
    assert "1 failed" in capsys.readouterr().out


def test_ctrl_c_on_a_local_sweep_prints_one_tidy_line_and_no_worker_tracebacks(tmp_path):
    out = tmp_path / "interrupted"
    path = os.pathsep.join([str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])])
    proc = subprocess.Popen(
        [sys.executable, "-m", "smcspo_gym.cli.sweep", "--env", ENV, "--agents"]
        + ["sweep_agents:hangs", *TINY, "--seeds", "0", "1", "--workers", "2"]
        + ["--out", str(out), "--quiet", "--no-figures"],
        env={**os.environ, "PYTHONPATH": path},
        cwd=tmp_path,  # not the checkout: `-m` would import its smcspo_gym, shadowing the install
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's job
    )
    try:
        deadline = time.monotonic() + 300
        while not (out / "sweep.json").exists():
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        time.sleep(3.0)  # the workers are started (or starting) and hold their cells
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole group
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines() == [
        "smcspo-sweep: error: interrupted; the rows written so far are kept, rerun to resume"
    ]


def test_the_default_episode_timeout_grows_with_the_episode_and_bad_timeouts_are_refused(capsys):
    from smcspo_gym.sweep.backends import TIMEOUT_BASE, TIMEOUT_PER_SECOND, episode_timeout

    (cell,) = tiny_spec(agents=("smcspo",), grid={"payload_kg": [0]}, seeds=(0,)).cells()
    assert cell.episode_seconds == 0.05
    assert episode_timeout(cell, None) == TIMEOUT_BASE + TIMEOUT_PER_SECOND * 0.05
    (default,) = SweepSpec.build(envs=[ENV], agents=["smcspo"]).cells()
    assert episode_timeout(default, None) == 220.0  # 8 s episodes
    assert episode_timeout(default, 0.0) is None and episode_timeout(default, 3) == 3.0
    for bad in (-1.0, float("nan"), "5", True):
        with pytest.raises(ValueError, match="episode timeout"):
            LocalBackend(1, episode_timeout=bad)
    with pytest.raises(SystemExit):
        main(["--episode-timeout", "-1"])
    assert "--episode-timeout" in capsys.readouterr().err


@pytest.mark.slow  # about 10 s; CI runs it (pytest runs every test there)
def test_the_ray_backend_gives_the_local_backends_rows_and_survives_a_dead_worker(
    tmp_path, monkeypatch
):
    # Ray's workers are started by its raylet, which inherits this environment.
    path = os.pathsep.join([str(TESTS), *filter(None, [os.environ.get("PYTHONPATH")])])
    monkeypatch.setenv("PYTHONPATH", path)
    spec = tiny_spec(agents=FAULTY, grid={"payload_kg": [0]})
    local, ray_out = tmp_path / "local", tmp_path / "ray"
    run_sweep(spec, local, backend=LocalBackend(2))
    backend = make_backend("ray", workers=2)
    assert isinstance(backend, RayBackend) and backend.address is None
    result = run_sweep(spec, ray_out, backend=backend)
    assert result.new == 8
    rows = read_rows(ray_out)
    _check_faults(rows, "Ray task failed")
    drop = ("wall_seconds", "error")
    assert by_key(rows, drop) == by_key(read_rows(local), drop)
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) == 2 and all(math.isfinite(float(r["error_norm_rms"])) for r in ok)


def test_the_ray_backend_without_ray_names_the_extra_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install '\.\[sweep\]'"):
        make_backend("ray")


def test_the_bench_sweep_grid_has_the_asked_episodes_and_its_config_refuses_nonsense():
    from smcspo_gym import bench

    cells = bench.sweep_cells(16, 8.0)
    assert len(cells) == len({c.key for c in cells}) == 16
    assert {c.columns["payload_kg"] for c in cells} == {"0", "1", "2", "3"}
    assert {c.seed for c in cells} == {0, 1, 2, 3}
    with pytest.raises(ValueError, match="sweep_episodes"):
        bench.BenchConfig(sweep_episodes=-1)
    with pytest.raises(ValueError, match="sweep_seconds"):
        bench.BenchConfig(sweep_seconds=float("nan"))


def test_the_progress_bar_shows_done_failed_and_left_on_stderr_and_quiet_silences_it(
    tmp_path, capsys
):
    argv = ["--env", ENV, "--agents", "smcspo", "sweep_agents:raises", *TINY, "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path / "loud")]) == 1
    err = capsys.readouterr().err
    assert "smcspo-sweep" in err and "done=2" in err and "failed=1" in err and "left=0" in err
    assert main([*argv, "--out", str(tmp_path / "quiet"), "--quiet"]) == 1
    assert capsys.readouterr().err == ""
