"""The speed benchmark at a tiny size, so that it cannot rot.

These tests check the structure of the table and the JSON and that every figure is a positive
finite number; they never assert a speed (timings on a shared machine are noise).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from agents import SMCSPO, observers
from smcspo_gym import bench
from smcspo_gym.bench import report as bench_report
from smcspo_gym.cli import bench as cli
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.sim.simulator import native_available

ROOT = Path(__file__).resolve().parents[2]
KEYS = [
    "raw_pybullet",
    "env_step_default",
    "env_step_extras_off",
    "smcspo_predict_mean",
    "smcspo_predict_p99",
    "smc_predict_mean",
    "smc_predict_p99",
    "ctm_predict_mean",
    "ctm_predict_p99",
    "closed_loop_smcspo",
    "closed_loop_smcspo_rtf",
    "async_vector_1",
    "async_vector_2",
    "processes_1",
    "processes_2",
]
SECTIONS = dict(zip(KEYS, [1, 2, 2, 3, 3, 3, 3, 3, 3, 4, 4, 5, 5, 5, 5], strict=True))
#: Issue 13: one row per observer, its update against SMCSPO.predict (section 3).
OBSERVER_KEYS = [f"observer_{name}_update" for name in observers.NAMES]
KEYS += OBSERVER_KEYS
SECTIONS.update(dict.fromkeys(OBSERVER_KEYS, 3))
#: Issue 24: the evaluation loop (run_episode with SMCSPO) and predict/update as it calls them.
LOOP_UPDATE_KEYS = [f"eval_loop_update_{name}" for name in observers.NAMES]
LOOP_KEYS = [
    "eval_loop_smcspo",
    "eval_loop_smcspo_rtf",
    "eval_loop_predict_mean",
    "eval_loop_predict_p99",
    *LOOP_UPDATE_KEYS,
]
KEYS += LOOP_KEYS
SECTIONS.update(dict.fromkeys(LOOP_KEYS, 4))
#: The MuJoCo floor (section 1) is measured where the [bench] extra is installed.
if bench.mujoco_available():
    KEYS.append("mujoco")
    SECTIONS["mujoco"] = 1
RATIO_TO = {
    "mujoco": "raw loop",
    "eval_loop_smcspo": "raw loop",
    **dict.fromkeys(LOOP_UPDATE_KEYS, "SMCSPO.predict"),
    "raw_pybullet": "raw loop",
    "env_step_default": "raw loop",
    "env_step_extras_off": "raw loop",
    "closed_loop_smcspo": "raw loop",
    "async_vector_1": "1 worker",
    "async_vector_2": "1 worker",
    "processes_1": "1 process",
    "processes_2": "1 process",
    **dict.fromkeys(OBSERVER_KEYS, "SMCSPO.predict"),
}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, str, dict[str, Any], Path]:
    """One ``smcspo-bench --quick --json PATH`` run, shared by the structure tests."""
    folder = tmp_path_factory.mktemp("bench")
    path = folder / "bench.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["--quick", "--json", str(path)])
    return code, out.getvalue(), json.loads(path.read_text()), folder


def _rows(data: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    return {(row["env"], row["key"]): row for row in data["rows"]}


def test_quick_run_exits_zero_and_leaves_no_temp_file(quick_run: Any) -> None:
    code, _, _, folder = quick_run
    assert code == 0
    assert sorted(p.name for p in folder.iterdir()) == ["bench.json"]


def test_json_has_every_row_with_positive_finite_figures(quick_run: Any) -> None:
    _, _, data, _ = quick_run
    assert data["schema"] == bench.SCHEMA
    assert data["settings"]["steps"] == cli.QUICK_STEPS
    assert data["settings"]["repeats"] == cli.QUICK_REPEATS
    rows = _rows(data)
    assert len(rows) == len(data["rows"])  # no duplicate (env, key)
    assert set(rows) == {(env, key) for env in bench.ENV_ROBOTS for key in KEYS}
    for (_env, key), row in rows.items():
        assert row["section"] == SECTIONS[key], key
        assert isinstance(row["value"], float) and math.isfinite(row["value"]), key
        assert row["value"] > 0, key
        assert row["unit"] and row["label"]
        if key in RATIO_TO:
            assert row["ratio_to"] == RATIO_TO[key]
            assert math.isfinite(row["ratio"]) and row["ratio"] > 0
        else:
            assert row["ratio"] is None and row["ratio_to"] == ""
    assert [row["section"] for row in data["rows"]] == sorted(r["section"] for r in data["rows"])


def test_ratios_and_real_time_factor_are_consistent(quick_run: Any) -> None:
    _, _, data, _ = quick_run
    rows = _rows(data)
    dt = {"PUMA560-v0": 1 / 600, "SCARA-v0": 1 / 1000, "Panda-v0": 1 / 1000}
    for env in bench.ENV_ROBOTS:
        # The reference rows' own ratio (1 by construction) tells nothing; what can go wrong is
        # the reference the others are divided by (checked with known figures below, too).
        raw = rows[env, "raw_pybullet"]["value"]
        for key in ("env_step_default", "env_step_extras_off", "closed_loop_smcspo"):
            assert rows[env, key]["ratio"] == pytest.approx(rows[env, key]["value"] / raw)
        loop = rows[env, "closed_loop_smcspo"]["value"]
        assert rows[env, "closed_loop_smcspo_rtf"]["value"] == pytest.approx(loop * dt[env])
        predict = rows[env, "smcspo_predict_mean"]["value"]
        for key in OBSERVER_KEYS:
            assert rows[env, key]["ratio"] == pytest.approx(rows[env, key]["value"] / predict)
        loop = rows[env, "eval_loop_smcspo"]["value"]
        assert rows[env, "eval_loop_smcspo"]["ratio"] == pytest.approx(loop / raw)
        assert rows[env, "eval_loop_smcspo_rtf"]["value"] == pytest.approx(loop * dt[env])
        predict = rows[env, "eval_loop_predict_mean"]["value"]
        assert rows[env, "eval_loop_predict_p99"]["value"] >= predict * 0  # a time, >= 0
        for key in LOOP_UPDATE_KEYS:
            assert rows[env, key]["ratio"] == pytest.approx(rows[env, key]["value"] / predict)
        for prefix in ("async_vector", "processes"):
            one = rows[env, f"{prefix}_1"]["value"]
            assert rows[env, f"{prefix}_2"]["ratio"] == pytest.approx(
                rows[env, f"{prefix}_2"]["value"] / one
            )


#: Known figures for every measurement, told apart by their arguments (fakes of bench's timers).
RAW, REPLAY_DEFAULT, REPLAY_OFF, CLOSED_LOOP = 1000.0, 500.0, 800.0, 250.0
VECTOR = {1: 300.0, 2: 540.0}
PROCESSES = {1: 350.0, 2: 700.0}
PREDICT = {"SMCSPO": (12.0, 30.0), "SMC": (5.0, 9.0), "CTM": (7.0, 11.0)}
UPDATE = {name: 2.0 + i for i, name in enumerate(observers.NAMES)}
MUJOCO, EVAL_LOOP = 4000.0, 200.0
LOOP_PREDICT = [3.0, 4.0, 5.0, 9.0]
LOOP_UPDATE = {name: 1.5 + i for i, name in enumerate(observers.NAMES)}


def test_each_ratio_is_its_value_over_the_named_reference_with_known_figures(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Every timer replaced by a fake with a known figure: each row's value and ratio is exact."""
    steps, dt = 40, 1 / 600

    def closed_loop(env_id: str, cls: Any, n: int, repeats: int, **kwargs: Any) -> Any:
        actions = [np.zeros(3)] * n
        return bench.Recording(actions, [np.zeros(6)] * n, n / CLOSED_LOOP, n, dt)

    def raw_rate(spec: Any, actions: Any, n: int, repeats: int) -> tuple[float, Any]:
        return RAW, None

    def replay(env_id: str, actions: Any, n: int, repeats: int, **kwargs: Any) -> float:
        return REPLAY_OFF if kwargs == bench.EXTRAS_OFF else REPLAY_DEFAULT

    def timing(make_agent: Any, observations: Any, repeats: int) -> tuple[float, float]:
        return PREDICT[type(make_agent()).__name__]

    monkeypatch.setattr(bench, "closed_loop", closed_loop)
    monkeypatch.setattr(bench, "raw_pybullet_rate", raw_rate)
    monkeypatch.setattr(bench, "replay_rate", replay)

    def update(make_observer: Any, positions: Any, torques: Any, repeats: int) -> float:
        return UPDATE[make_observer.args[0]]

    monkeypatch.setattr(bench, "predict_timing", timing)
    monkeypatch.setattr(bench, "update_timing", update)

    def eval_loop(env_id: str, make_agent: Any, n: int, repeats: int) -> Any:
        return bench.EvalLoop(n / EVAL_LOOP, n, dt, np.array(LOOP_PREDICT))

    def in_loop(env_id: str, make_agent: Any, n: int, repeats: int) -> float:
        return LOOP_UPDATE[make_agent.args[0]]

    monkeypatch.setattr(bench, "eval_loop", eval_loop)
    monkeypatch.setattr(bench, "observer_in_loop", in_loop)
    monkeypatch.setattr(bench, "mujoco_rate", lambda spec, actions, n, repeats: MUJOCO)
    monkeypatch.setattr(bench, "vector_rate", lambda env_id, w, *_: VECTOR[w])
    monkeypatch.setattr(bench, "process_rate", lambda env_id, w, *_: PROCESSES[w])
    config = bench.BenchConfig(steps=steps, repeats=1, env_ids=("PUMA560-v0",))
    rows = {row.key: row for row in bench._env_rows("PUMA560-v0", config, lambda _: None)}
    expected = {
        "raw_pybullet": (RAW, 1.0),
        "env_step_default": (REPLAY_DEFAULT, 0.5),
        "env_step_extras_off": (REPLAY_OFF, 0.8),
        "closed_loop_smcspo": (CLOSED_LOOP, 0.25),
        "closed_loop_smcspo_rtf": (CLOSED_LOOP * dt, None),
        "mujoco": (MUJOCO, MUJOCO / RAW),
        "eval_loop_smcspo": (EVAL_LOOP, EVAL_LOOP / RAW),
        "eval_loop_smcspo_rtf": (EVAL_LOOP * dt, None),
        "eval_loop_predict_mean": (np.mean(LOOP_PREDICT), None),
        "eval_loop_predict_p99": (np.percentile(LOOP_PREDICT, 99), None),
        "async_vector_1": (VECTOR[1], 1.0),
        "async_vector_2": (VECTOR[2], 1.8),
        "processes_1": (PROCESSES[1], 1.0),
        "processes_2": (PROCESSES[2], 2.0),
    }
    for name, (mean, p99) in PREDICT.items():
        expected[f"{name.lower()}_predict_mean"] = (mean, None)
        expected[f"{name.lower()}_predict_p99"] = (p99, None)
    for name, mean in UPDATE.items():
        expected[f"observer_{name}_update"] = (mean, mean / PREDICT["SMCSPO"][0])
    for name, mean in LOOP_UPDATE.items():
        expected[f"eval_loop_update_{name}"] = (mean, mean / np.mean(LOOP_PREDICT))
    assert set(rows) == set(KEYS) | {"mujoco"} == set(expected)
    for key, (value, ratio) in expected.items():
        assert rows[key].value == pytest.approx(value, rel=1e-12), key
        if ratio is None:
            assert rows[key].ratio is None and rows[key].ratio_to == "", key
        else:
            assert rows[key].ratio == pytest.approx(ratio, rel=1e-12), key
            assert rows[key].ratio_to == RATIO_TO[key], key


def test_machine_lines_come_above_one_table_of_the_same_figures(quick_run: Any) -> None:
    _, out, data, _ = quick_run
    lines = out.splitlines()
    machine = data["machine"]
    # A --quick table says first and last that it measured nothing.
    assert lines[0] == lines[-1] == "QUICK RUN (--quick): " + bench.report.QUICK_NOTE
    assert data["settings"]["quick"] is True
    lines = lines[2:]
    assert lines[0].startswith(f"CPU: {bench.cpu_model()}")
    assert f"Python {platform.python_version()}" in lines[1]
    assert f"pybullet {machine['pybullet']}" in lines[1] and machine["pybullet"] != "unknown"
    assert f"numpy {np.__version__}" in lines[1]
    assert lines[2].endswith(f"physics substeps in {machine['physics_loop']}")
    assert machine["physics_loop"] == (
        "C extension" if native_available() else "Python (extension not built)"
    )
    headers = [i for i, line in enumerate(lines) if line.startswith("# | measurement")]
    assert len(headers) == 1 and headers[0] > 1
    table = [line for line in lines[headers[0] + 1 :] if line[:1].isdigit() and " | " in line]
    assert len(table) == len(data["rows"])
    for line, row in zip(table, data["rows"], strict=True):
        cells = [cell.strip() for cell in line.split(" | ")]
        assert cells[:5] == [
            str(row["section"]),
            row["label"],
            row["env"],
            bench_report._format_value(row["value"]),
            row["unit"],
        ]


def test_steps_and_env_options_override_quick(tmp_path: Path, capsys: Any) -> None:
    path = tmp_path / "out.json"
    assert cli.main(["--quick", "--steps", "3", "--env", "SCARA-v0", "--json", str(path)]) == 0
    data = json.loads(path.read_text())
    assert data["settings"]["steps"] == 3 and data["settings"]["env_ids"] == ["SCARA-v0"]
    assert {row["env"] for row in data["rows"]} == {"SCARA-v0"}
    assert "SCARA-v0" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv", [["--steps", "0"], ["--steps", "x"], ["--repeats", "-1"], ["--env", "Nope-v0"]]
)
def test_bad_arguments_exit_with_usage_error(argv: list[str], capsys: Any) -> None:
    with pytest.raises(SystemExit) as excinfo:
        cli.main(argv)
    assert excinfo.value.code == 2
    assert "smcspo-bench" in capsys.readouterr().err


def test_unwritable_json_is_a_one_line_error(tmp_path: Path, capsys: Any) -> None:
    afile = tmp_path / "afile"
    afile.write_text("")
    target = afile / "bench.json"  # a parent that is a file: not "no such directory"
    assert (
        cli.main(["--steps", "2", "--repeats", "1", "--env", "SCARA-v0", "--json", str(target)])
        == 1
    )
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("smcspo-bench: cannot write")
    assert f"{afile} is a file, not a folder" in err[0]
    assert captured.out == ""  # refused before the run, not after it


def test_a_missing_json_folder_is_created_as_eval_and_train_do(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "folder" / "bench.json"
    argv = ["--steps", "2", "--repeats", "1", "--env", "SCARA-v0", "--json", str(target)]
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(argv) == 0
    assert json.loads(target.read_text())["rows"]


def test_a_full_size_table_is_not_marked_quick() -> None:
    result = bench.BenchResult(bench.machine_info(), bench.BenchConfig())
    assert "QUICK RUN" not in bench.format_table(result)
    assert bench.to_json(result)["settings"]["quick"] is False


def test_the_eval_section_times_smcspo_eval_on_one_and_on_every_core(tmp_path: Path) -> None:
    from smcspo_gym.evaluation.pool import available_cores

    path = tmp_path / "bench.json"
    argv = ["--quick", "--eval", "--steps", "2", "--env", "SCARA-v0", "--json", str(path)]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(argv) == 0
    rows = {r["key"]: r for r in json.loads(path.read_text())["rows"] if r["section"] == 7}
    counts = list(dict.fromkeys((1, available_cores())))
    for count in counts:
        wall, cpu = rows[f"eval_wall_{count}"], rows[f"eval_cpu_{count}"]
        assert wall["unit"] == cpu["unit"] == "s" and wall["ratio_to"] == "1 worker"
        assert math.isfinite(wall["value"]) and wall["value"] > 0 and cpu["value"] > 0
        assert rows[f"eval_load_{count}"]["value"] >= 0
    assert rows["eval_wall_1"]["ratio"] == 1.0
    assert "smcspo-eval --quick stand-in, 1 worker" in out.getvalue()


def test_bench_has_a_version(capsys: Any) -> None:
    from smcspo_gym import __version__

    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"smcspo-bench {__version__}"


def test_config_rejects_nonsense() -> None:
    for kwargs in (
        {"steps": 0},
        {"repeats": 0},
        {"env_ids": ("CartPole-v1",)},
        {"env_ids": ()},
        {"workers": (0,)},
    ):
        with pytest.raises(ValueError):
            bench.BenchConfig(**kwargs)


def test_scripts_bench_is_the_same_entry_point(tmp_path: Path) -> None:
    path = tmp_path / "script.json"
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "bench.py"),
            "--steps",
            "2",
            "--repeats",
            "1",
            "--env",
            "SCARA-v0",
            "--json",
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "# | measurement" in done.stdout
    assert {row["key"] for row in json.loads(path.read_text())["rows"]} == set(KEYS)


@pytest.mark.parametrize("env_id", list(bench.ENV_ROBOTS))
def test_raw_loop_replays_exactly_the_motion_of_the_env_with_extras_off(env_id: str) -> None:
    """The floor runs the env's own physics: the same torques give the same final state."""
    loop = bench.closed_loop(env_id, SMCSPO, 120, 1, **bench.EXTRAS_OFF)
    spec = ROBOTS[bench.ENV_ROBOTS[env_id]]
    rate, (q, qd) = bench.raw_pybullet_rate(spec, loop.actions, 120, 1)
    assert math.isfinite(rate) and rate > 0
    env = gym.make(env_id, **bench.EXTRAS_OFF)
    try:
        env.reset(seed=0)
        for action in loop.actions:
            _, _, _, _, info = env.step(action)
        assert info["q"].tolist() == q and info["qd"].tolist() == qd
        assert max(abs(a - b) for a, b in zip(q, env.unwrapped.trajectory(0.0)[0])) > 1e-3
    finally:
        env.close()


PIPE_SCRIPT = """
import sys
from smcspo_gym import bench
from smcspo_gym.cli import bench as cli

def fake_rows(env_id, config, log):  # the table's shape without the minutes of measuring
    return [bench.Row(1, f"r{i}", f"row {i}", env_id, i + 1.0, "steps/s") for i in range(500)]

bench._env_rows = fake_rows
sys.exit(cli.main(sys.argv[1:]))
"""


def test_a_reader_closing_stdout_early_ends_quietly_and_the_json_is_written(
    tmp_path: Path,
) -> None:
    """``smcspo-bench | head``: the reader is gone before the table is printed."""
    path = tmp_path / "bench.json"
    proc = subprocess.Popen(
        [sys.executable, "-c", PIPE_SCRIPT, "--env", "SCARA-v0", "--json", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `head` does once it has its lines
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, stderr
    assert stderr == ""  # no BrokenPipeError traceback, no "Exception ignored" note
    assert len(json.loads(path.read_text())["rows"]) == 500


def test_every_row_prints_its_target_beside_it(quick_run: Any) -> None:
    _, out, data, _ = quick_run
    targets = {row["key"]: row["target"] for row in data["rows"]}
    for row in data["rows"]:
        assert row["target"] == bench.TARGETS.get(row["key"], ""), row["key"]
    # the targets are there, for every env
    for key in ("env_step_default", "eval_loop_smcspo", "eval_loop_smcspo_rtf"):
        assert targets[key]
    assert all(targets[f"eval_loop_update_{name}"] for name in observers.NAMES)
    lines = [line for line in out.splitlines() if line[:1].isdigit() and " | " in line]
    for line, row in zip(lines, data["rows"], strict=True):
        cells = [cell.strip() for cell in (line + " ").split(" | ")]  # an empty last cell too
        assert len(cells) == 8 and cells[-1] == row["target"]
    assert "load average at the end" in out and len(data["load_average_at_end"]) == 3


class _Spy:
    """A predictor that records how ``predict`` is called: positional args and kwargs' types."""

    lambda_d = None

    def __init__(self, n: int) -> None:
        self.n, self.calls = n, []

    def predict(self, *args: Any, **kwargs: Any) -> tuple[np.ndarray, Any]:
        start = kwargs.get("episode_start")
        self.calls.append(
            (
                len(args),
                {k: type(v).__name__ for k, v in kwargs.items()},
                None if start is None else (start.shape, start.dtype.name, bool(start[0])),
                kwargs.get("deterministic"),
            )
        )
        return np.zeros(self.n), kwargs.get("state")


def test_the_bench_calls_predict_as_the_evaluation_loop_does() -> None:
    """Issue 24 item 4: the same call (episode_start at every step, deterministic, the state)."""
    from smcspo_gym.episodes import run_episode

    with contextlib.redirect_stdout(io.StringIO()):
        env = gym.make("SCARA-v0", episode_seconds=0.005)
    try:
        loop = _Spy(2)
        run_episode(env, loop, 0)
        observations = [env.reset(seed=0)[0]] * len(loop.calls)
    finally:
        env.close()
    timed = _Spy(2)
    bench.predict_timing(lambda: timed, observations, 1)
    assert len(loop.calls) == len(timed.calls) == 5
    assert loop.calls == timed.calls
    assert loop.calls[0][2] == ((1,), "bool", True) and loop.calls[1][2][2] is False
    # the in-loop timer wraps the agent's own predict: run_episode's call passes through as is
    inner = _Spy(2)
    with contextlib.redirect_stdout(io.StringIO()):
        env = gym.make("SCARA-v0", episode_seconds=0.005)
    try:
        samples = bench.time_calls(inner, ("predict",), lambda: run_episode(env, inner, 0))
    finally:
        env.close()
    assert inner.calls == loop.calls and len(samples) == 5 and np.all(samples >= 0)
    assert "predict" not in vars(inner)  # the wrapper is taken off again


def test_a_run_without_mujoco_says_so_under_the_table(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench, "_env_rows", lambda env_id, config, log: [])
    monkeypatch.setattr(bench, "mujoco_available", lambda: False)
    result = bench.run(bench.BenchConfig(env_ids=("SCARA-v0",)))
    assert result.notes == [bench.NO_MUJOCO]
    assert bench.NO_MUJOCO in bench.format_table(result)
    assert bench.to_json(result)["notes"] == [bench.NO_MUJOCO]


@pytest.mark.parametrize("env_id", list(bench.ENV_ROBOTS))
def test_mujoco_steps_the_arms_urdf_with_its_joints_or_is_reported_missing(env_id: str) -> None:
    spec = ROBOTS[bench.ENV_ROBOTS[env_id]]
    actions = [np.zeros(spec.n_joints)] * 3
    rate = bench.mujoco_rate(spec, actions, 3, 1)
    if not bench.mujoco_available():
        assert rate is None
        return
    from smcspo_gym.bench.mujoco_floor import mujoco_model

    model, qadr, vadr = mujoco_model(spec)
    assert len(qadr) == len(vadr) == spec.n_joints == len(set(qadr))
    assert model.opt.timestep == pytest.approx(1.0 / spec.physics_hz, rel=1e-15)
    assert rate is not None and math.isfinite(rate) and rate > 0
