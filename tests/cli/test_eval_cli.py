"""smcspo-eval: results.json schema, results.csv, the figures, bad-input exits, atomic writes.

One short default run (both envs, every classical agent, claims and figures, 0.6 s episodes) is
shared by the schema, CSV and figure tests; the bad-input tests fail before any episode runs.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from smcspo_gym import ENV_IDS, __version__
from smcspo_gym import io as writer
from smcspo_gym.cli.evaluate import main
from smcspo_gym.evaluation import report
from smcspo_gym.evaluation import run as evaluation

SHORT = ["--set", "episode_seconds=0.6", "--window-start", "0.2"]
FIGURES = (
    "fig3_observer_magnitude.png",
    "fig4_sliding_magnitude.png",
    "fig6_perturbations.png",
    "fig7_velocity_error.png",
    "fig8_sliding_function.png",
    "fig11_ctm.png",
    "fig12_smc.png",
    "fig13_smcspo.png",
    "eq47_lambda_delay.png",
)
REPO = Path(__file__).resolve().parents[2]


def run_cli(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("eval") / "results"
    code, stdout, stderr = run_cli([*SHORT, "--quiet", "--out", str(out)])
    assert code == 0, stderr
    return {
        "out": out,
        "stdout": stdout,
        "stderr": stderr,
        "json": json.loads((out / "results.json").read_text()),
    }


# ---------------------------------------------------------------------------- results.json
def test_json_top_level(default_run: dict[str, Any]) -> None:
    doc = default_run["json"]
    assert doc["package"] == "smcspo-gym"
    assert doc["version"] == __version__
    assert doc["seeds"] == [0]
    assert doc["window"]["start_s"] == pytest.approx(0.2)
    assert doc["agents"] == ["smcspo", "smcspo-so", "smc", "ctm"]
    assert set(doc["envs"]) == set(ENV_IDS)
    assert doc["command"][0] == "smcspo-eval"
    assert doc["wall_seconds"] > 0


def test_json_env_entries(default_run: dict[str, Any]) -> None:
    doc = default_run["json"]
    for env_id, entry in doc["envs"].items():
        assert entry["options"]["episode_seconds"] == pytest.approx(0.6)
        assert "coulomb_friction" in entry["options"]
        assert entry["control_hz"] > 0 and entry["episode_seconds"] == pytest.approx(0.6)
        names = entry["joint_names"]
        assert len(names) == (3 if env_id == "PUMA560-v0" else 2)
        keys = {"smcspo", "smcspo-so", "smc", "ctm"}
        if env_id == "PUMA560-v0":  # both nominal models are reported for PUMA
            keys |= {f"{k}[paper+motor]" for k in keys}
        assert set(entry["agents"]) == keys
        position = "encoder" if env_id == "PUMA560-v0" else "ideal position"  # SCARA: none
        for key, agent in entry["agents"].items():
            assert agent["sensing"] == (
                f"{position}+tachometer" if agent["agent"] in ("smc", "ctm") else position
            )
            assert agent["nominal"] == ("paper+motor" if key.endswith("]") else "paper")
            assert agent["episodes"] == [
                {"seed": 0, "steps": agent["episodes"][0]["steps"], "failure": None}
            ]
            assert set(agent["joints"]) == set(names)
            for metrics in agent["joints"].values():
                assert set(metrics) >= {"rms_error", "max_error", "rms_torque", "mean_error"}
                assert all(math.isfinite(v) for v in metrics.values())
                assert 0 < metrics["rms_error"] <= metrics["max_error"]
                assert abs(metrics["mean_error"]) <= metrics["rms_error"] + 1e-15
                assert metrics["rms_torque"] > 0
            norm = math.sqrt(sum(m["rms_error"] ** 2 for m in agent["joints"].values()))
            assert agent["error_norm_rms"] == pytest.approx(norm, rel=1e-9)
        for key, agent in entry["agents"].items():
            ref = entry["agents"]["smcspo" + key[len(agent["agent"]) :]]
            assert agent["ratio_vs_smcspo"] == pytest.approx(
                agent["error_norm_rms"] / ref["error_norm_rms"]
            )


def test_json_claims(default_run: dict[str, Any]) -> None:
    claims = default_run["json"]["claims"]
    ids = [c["id"] for c in claims]
    assert len(ids) == len(set(ids))
    for level in ("no_coulomb", "coulomb_3Nm", "coulomb_corke"):
        claim = next(c for c in claims if c["id"] == f"order_of_magnitude/{level}/paper")
        assert claim["values"]["ratio_vs_smc"] > 0
    # Measured three ways on the first nominal model only, to keep the default run short.
    assert not [c for c in ids if c.startswith("order_of_magnitude/") and c.endswith("+motor")]
    expected = {
        "smc_equals_ctm",
        "dc_offset/smc_ctm",
        "dc_offset/smcspo",
        "spo_vs_so/analytic",
        "smcspo_vs_smc/analytic",
        "spo_vs_so/SCARA-v0",
        "spo_vs_so/PUMA560-v0",
        "eq45_prediction",
        "eq48_prediction",
        "eq47_lambda_delay/SCARA-v0",
        "eq47_lambda_delay/PUMA560-v0",
    }
    assert expected <= set(ids)
    for claim in claims:
        assert set(claim) == {
            "id",
            "section",
            "statement",
            "condition",
            "paper",
            "measured",
            "reproduced",
            "values",
        }
        assert claim["reproduced"] in (True, False, None)
        assert claim["measured"]


# ---------------------------------------------------------------------------- csv, stdout
def test_csv_matches_json(default_run: dict[str, Any]) -> None:
    rows = list(csv.DictReader((default_run["out"] / "results.csv").open()))
    assert tuple(rows[0]) == report.CSV_FIELDS
    doc = default_run["json"]
    expected = sum(len(e["agents"]) * len(e["joint_names"]) for e in doc["envs"].values())
    assert len(rows) == expected
    for row in rows:
        agents = doc["envs"][row["env"]]["agents"]
        key = row["agent"] if row["nominal"] == "paper" else f"{row['agent']}[{row['nominal']}]"
        joint = agents[key]["joints"][row["joint"]]
        assert float(row["rms_error_rad"]) == pytest.approx(joint["rms_error"], rel=1e-5)
        assert float(row["max_error_rad"]) == pytest.approx(joint["max_error"], rel=1e-5)
        assert float(row["rms_torque_Nm"]) == pytest.approx(joint["rms_torque"], rel=1e-5)
        assert row["sensing"] == agents[key]["sensing"]


def test_stdout_has_tables_and_claims(default_run: dict[str, Any]) -> None:
    text = default_run["stdout"]
    for heading in (
        "### SCARA-v0, nominal model 'paper'",
        "### PUMA560-v0, nominal model 'paper'",
        "### PUMA560-v0, nominal model 'paper+motor'",
        "### Paper vs measured",
    ):
        assert heading in text
    assert "RMS e j3 (mrad)" in text and "error ratio vs SMCSPO" in text
    assert "wrote" in text
    assert default_run["stderr"] == ""  # --quiet: no progress bar


def test_progress_bar_on_stderr(tmp_path: Path) -> None:
    code, _, stderr = run_cli(
        [
            "--env",
            "SCARA-v0",
            "--agents",
            "smcspo",
            "--set",
            "episode_seconds=0.05",
            "--window-start",
            "0.01",
            "--no-claims",
            "--no-figures",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    assert "episode" in stderr and "1/1" in stderr


# ---------------------------------------------------------------------------- figures
def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("name", FIGURES)
def test_figure_is_a_real_png(default_run: dict[str, Any], name: str) -> None:
    from matplotlib.image import imread

    path = default_run["out"] / name
    width, height = png_size(path)
    assert width >= 500 and height >= 400
    rgb = imread(path)[..., :3]
    ink = np.any(rgb < 0.9, axis=-1).mean()  # axes, curves, labels and legend
    colours = len(np.unique((rgb * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert 0.02 < ink < 0.6 and colours > 20


def test_figures_skipped_without_their_runs(tmp_path: Path) -> None:
    code, _, stderr = run_cli(
        [
            "--env",
            "SCARA-v0",
            "--agents",
            "smc",
            "--set",
            "episode_seconds=0.05",
            "--window-start",
            "0.01",
            "--no-claims",
            "--quiet",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    assert "skipped figs. 6-8" in stderr
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "fig3_observer_magnitude.png",
        "fig4_sliding_magnitude.png",
    ]


# ---------------------------------------------------------------------------- bad input
BAD_INPUT = {
    "unknown env": ["--env", "Nope-v0"],
    "unknown agent": ["--agents", "pid"],
    "unknown option": ["--set", "no_such_option=1"],
    "option without value": ["--set", "payload_kg"],
    "bad option value": ["--set", "payload_kg=-1"],
    "unknown nominal": ["--env", "SCARA-v0", "--nominal", "paper+motor"],
    "missing model": ["--agents", "smcspo", "residual:does/not/exist/model.zip"],
    "window after the end": ["--set", "episode_seconds=0.5"],
    "window after the last sample": [
        *("--env", "SCARA-v0", "--set", "episode_seconds=0.05", "--window-start", "0.0495"),
    ],
}


@pytest.mark.parametrize("args", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_one_line_error_and_no_results(tmp_path: Path, args: list[str]) -> None:
    out = tmp_path / "results"
    code, _, stderr = run_cli([*args, "--quiet", "--out", str(out)])
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smcspo-eval: error: "), stderr
    assert not out.exists()


BAD_NUMBERS = {
    "negative seed": ["--seed", "-1"],
    "window start not a number": ["--window-start", "nan"],
    "infinite window start": ["--window-start", "inf"],
    "negative window start": ["--window-start", "-1"],
    "zero episodes": ["--episodes", "0"],
    "negative episodes": ["--episodes", "-3"],
}


@pytest.mark.parametrize("args", BAD_NUMBERS.values(), ids=BAD_NUMBERS.keys())
def test_a_bad_number_is_an_argparse_error_before_any_episode(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
) -> None:
    def no_episode(*_: Any, **__: Any) -> None:
        raise AssertionError("an episode ran despite the bad number")

    monkeypatch.setattr(evaluation, "run_episode", no_episode)
    out = tmp_path / "results"
    with pytest.raises(SystemExit) as exc:
        main([*TINY, *args, "--out", str(out)])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    flag = args[0]
    assert len(lines) == 1 and lines[0].startswith(f"smcspo-eval: error: argument {flag}: ")
    assert repr(args[1]) in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seeds": [0, -1]}, "seeds must be integers >= 0, got -1"),
        ({"seeds": [0.5]}, "seeds must be integers >= 0"),
        ({"window_start": math.nan}, "must be a finite number, got nan"),
        ({"window_start": -0.01}, "must be >= 0 s, got -0.01"),
    ],
)
def test_evaluate_refuses_a_negative_seed_or_window_before_any_episode(
    monkeypatch: pytest.MonkeyPatch, kwargs: dict[str, Any], match: str
) -> None:
    def no_episode(*_: Any, **__: Any) -> None:
        raise AssertionError("an episode ran despite the bad input")

    monkeypatch.setattr(evaluation, "run_episode", no_episode)
    with pytest.raises(ValueError, match=match):
        evaluation.evaluate(
            ["SCARA-v0"], ["smcspo"], options={"episode_seconds": 0.05}, claims=False, **kwargs
        )


def test_argparse_error_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--seed", "x"])
    assert exc.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("smcspo-eval: error: ")


def test_corrupt_model_file(tmp_path: Path) -> None:
    model = tmp_path / "model.zip"
    model.write_bytes(b"not a zip file")
    out = tmp_path / "results"
    code, _, stderr = run_cli(["--agents", f"rl:{model}", "--quiet", "--out", str(out)])
    assert code == 2
    assert len(stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_script_entry_point() -> None:
    proc = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "evaluate.py"), "--env", "Nope-v0"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "smcspo-eval: error: unknown env 'Nope-v0'; envs are: SCARA-v0, PUMA560-v0, Panda-v0"
    )


# ---------------------------------------------------------------------------- atomic writes
TINY = [
    "--env",
    "SCARA-v0",
    "--agents",
    "smcspo",
    "--set",
    "episode_seconds=0.05",
    "--window-start",
    "0.01",
    "--no-claims",
    "--no-figures",
    "--quiet",
]


def test_interrupted_run_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "results.json").write_text('{"old": true}')

    def interrupted(*_: Any, **__: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluation, "run_episode", interrupted)
    # --workers 1: the episodes run in this process, where the patch is (a spawned worker would
    # import the real run_episode)
    code, _, stderr = run_cli([*TINY, "--workers", "1", "--out", str(tmp_path)])
    assert code == 130 and "interrupted" in stderr
    assert json.loads((tmp_path / "results.json").read_text()) == {"old": True}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]


def test_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "results.json").write_text('{"old": true}')
    real_replace = os.replace

    def failing_replace(src: str, dst: str | os.PathLike[str]) -> None:
        if str(dst).endswith("results.json"):
            raise OSError("disk full")
        real_replace(src, dst)

    monkeypatch.setattr(writer.os, "replace", failing_replace)
    code, _, stderr = run_cli([*TINY, "--out", str(tmp_path)])
    assert code == 1 and "disk full" in stderr
    assert json.loads((tmp_path / "results.json").read_text()) == {"old": True}
    assert not list(tmp_path.glob(".*.tmp"))


def _unwritable_folders(tmp_path: Path) -> list[Path]:
    (tmp_path / "a-file").write_text("")
    folders = [tmp_path / "a-file" / "results"]  # a folder inside a regular file
    if Path("/proc/self").is_dir():  # Linux: nothing can be made in /proc, not even by root
        folders.append(Path("/proc/smcspo-eval-test/results"))
    return folders


def test_an_unwritable_out_folder_fails_before_any_episode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_episode(*_: Any, **__: Any) -> None:
        raise AssertionError("an episode ran although --out cannot be written")

    monkeypatch.setattr(evaluation, "run_episode", no_episode)
    for out in _unwritable_folders(tmp_path):
        code, stdout, stderr = run_cli([*TINY, "--out", str(out)])
        assert code == 2, stderr
        lines = stderr.strip().splitlines()
        assert lines == [lines[0]] and lines[0].startswith(f"smcspo-eval: error: --out {out} ")
        assert "cannot be created or written" in lines[0]
        assert stdout == ""


def test_a_failed_run_takes_back_the_out_folders_it_made(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "results"
    code, _, _ = run_cli(["--env", "Nope-v0", "--quiet", "--out", str(out)])
    assert code == 2
    assert list(tmp_path.iterdir()) == []  # neither results/ nor a/ nor a/b/ is left


def test_a_reader_closing_stdout_early_ends_quietly_and_results_are_written(
    tmp_path: Path,
) -> None:
    """``smcspo-eval ... | head``: the reader is gone before the first table is printed."""
    out = tmp_path / "results"
    code = "import sys; from smcspo_gym.cli.evaluate import main; sys.exit(main())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *TINY, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=tmp_path,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # as `head` does once it has its lines
    stderr = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 0, stderr
    assert stderr == ""  # no BrokenPipeError traceback, no "Exception ignored" note
    assert json.loads((out / "results.json").read_text())["agents"] == ["smcspo"]


# ---------------------------------------------------------------------------- trained policies
class ZeroPolicy:
    """An SB3-style predictor whose residual is always zero."""

    def predict(
        self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[np.ndarray, Any]:
        return np.zeros(2), state


def test_trained_spec_records_every_control_step(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    wrappers = pytest.importorskip("smcspo_gym.envs.wrappers")
    import gymnasium as gym

    model = tmp_path / "model.zip"
    model.write_bytes(b"stub")
    # the residual: loader reads config.json first (a pure-RL model is refused as residual:)
    (tmp_path / "config.json").write_text(json.dumps({"algo": "sac", "residual": {}}))

    def fake_load(spec: Any, env_id: str, env_kwargs: dict[str, Any]) -> tuple[Any, Any]:
        assert spec.path == str(model) and env_id == "SCARA-v0"
        env = wrappers.ResidualAction(gym.make(env_id, **env_kwargs), scale=1.0, hold_steps=7)
        return env, ZeroPolicy()

    monkeypatch.setattr(evaluation, "load_trained_agent", fake_load)
    out = tmp_path / "out"
    args = [
        "--env",
        "SCARA-v0",
        "--agents",
        "smcspo",
        f"residual:{model}",
        "--set",
        "episode_seconds=0.1",
        "--window-start",
        "0.01",
        "--no-claims",
        "--no-figures",
        "--workers",
        "1",  # the fake loader is patched in this process; a spawned worker would not see it
    ]
    code, _, stderr = run_cli([*args, "--quiet", "--out", str(out)])
    assert code == 0, stderr
    agents = json.loads((out / "results.json").read_text())["envs"]["SCARA-v0"]["agents"]
    base, residual = agents["smcspo"], agents[f"residual:{model}"]
    assert residual["nominal"] is None and residual["sensing"] == "ideal position"
    # 100 control steps although the policy acted only every 7th step
    assert residual["episodes"][0]["steps"] == base["episodes"][0]["steps"] == 100
    for joint, metrics in base["joints"].items():  # a zero residual is the base controller
        assert residual["joints"][joint] == pytest.approx(metrics, rel=1e-12)
    assert residual["ratio_vs_smcspo"] == pytest.approx(1.0)
