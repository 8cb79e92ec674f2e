"""scripts/train_protocol_grid.py and smcspo_gym.benchmark.grid: seeds on local workers, resumed."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from smcspo_gym.benchmark.grid import APPROACHES, jobs, run_grid  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: The runs' final evaluation on 0.5 s episodes (training episodes are the protocol's).
SHORT = {"episode_seconds": 0.5}
pytestmark = pytest.mark.filterwarnings("ignore:SAC takes its first gradient step")


def _script(argv: list[str]) -> int:
    """Run scripts/train_protocol_grid.py with ``argv`` as a user would; its exit status."""
    import sys

    script = str(ROOT / "scripts" / "train_protocol_grid.py")
    old = sys.argv
    sys.argv = [script, *argv]
    try:
        with pytest.raises(SystemExit) as stop:
            runpy.run_path(script, run_name="__main__")
    finally:
        sys.argv = old
    return stop.value.code


def test_two_tiny_seeds_train_on_two_local_workers_and_a_rerun_skips_them(
    tmp_path: Path,
) -> None:
    todo = jobs([APPROACHES["base-2x"]], [0, 1], "SCARA-v0", str(tmp_path), 24, env_kwargs=SHORT)
    rows: list[dict] = []
    run_grid(todo, rows.append, workers=2)
    assert sorted(r["key"] for r in rows) == ["base-2x-SCARA-v0-s0", "base-2x-SCARA-v0-s1"]
    assert {r["status"] for r in rows} == {"done"}, rows
    for job in todo:  # each seed its own run folder, with its protocol, approach and budget
        config = json.loads((Path(job.out) / "config.json").read_text())
        assert config["protocol"] == "track-v1" and config["seed"] == job.seed
        assert config["residual"]["lambda_scale"] == 2.0
        budget = json.loads((Path(job.out) / "budget.json").read_text())
        assert budget["timesteps"] == 24 and len(budget["sessions"]) == 1
    again: list[dict] = []
    run_grid(todo, again.append, workers=0)
    assert {r["status"] for r in again} == {"done already"}


def test_a_job_asked_for_more_steps_resumes_from_its_checkpoint(tmp_path: Path) -> None:
    (job,) = jobs([APPROACHES["residual-ff"]], [3], "SCARA-v0", str(tmp_path), 16, env_kwargs=SHORT)
    rows: list[dict] = []
    run_grid([job], rows.append, workers=0)
    longer = jobs([APPROACHES["residual-ff"]], [3], "SCARA-v0", str(tmp_path), 32, env_kwargs=SHORT)
    run_grid(longer, rows.append, workers=0)  # a model of 16 steps: not done, resumed
    assert [r["status"] for r in rows] == ["done", "done"]
    budget = json.loads((Path(job.out) / "budget.json").read_text())
    assert [(s["start_timesteps"], s["end_timesteps"]) for s in budget["sessions"]] == [
        (0, 16),
        (16, 32),
    ]


def test_the_script_lists_one_command_per_approach_and_seed(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert _script(["--list", "--seeds", "0", "1", "--penalty", "30", "--root", "R"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 * (len(APPROACHES) + 1)
    assert (
        "smcspo-train --protocol track-v1 --env PUMA560-v0 --seed 1 --timesteps 30000 "
        "--torque-change-penalty 30 --out R/penalty-30-PUMA560-v0-s1" in lines
    )


def test_the_front_penalty_approach_reads_its_weight_off_the_committed_entries(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from smcspo_gym.benchmark.front_penalty import front_penalty
    from smcspo_gym.benchmark.grid import front_approach

    folders = sorted(p for p in (ROOT / "leaderboard" / "track-v1").iterdir() if p.is_dir())
    approach, made = front_approach(folders, "PUMA560-v0", "smcspo")
    exact = front_penalty(folders, "PUMA560-v0", "smcspo")["weight"]
    assert made["rounded"] == float(f"{exact:.3g}") and made["at"] == "smcspo"
    assert approach.name == "penalty-front-smcspo"
    train_env = approach.fields["train_env_kwargs"]
    assert train_env["torque_change_penalty"] == made["rounded"]
    assert train_env["reward_error_scale"] == 0.03  # the training defaults kept
    assert approach.flags == ("--torque-change-penalty", f"{made['rounded']:g}")
    entries = str(ROOT / "leaderboard" / "track-v1")
    argv = ["--list", "--approaches", "--penalty-from-front", "smcspo", "--entries", entries]
    assert _script([*argv, "--seeds", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("# penalty-front-smcspo: the torque-change penalty")
    assert lines[1].endswith("--out runs/track-v1/penalty-front-smcspo-PUMA560-v0-s2")
    assert f"--torque-change-penalty {made['rounded']:g} " in lines[1]


def test_the_small_residual_approach_scales_the_arms_default_authority() -> None:
    from smcspo_gym.benchmark.grid import small_residual_approach
    from smcspo_gym.rl.config import TrainConfig, robot_defaults

    approach = small_residual_approach("PUMA560-v0", 0.1)
    assert approach.name == "base-2x-scale-0.1"
    assert approach.fields["scale"] == pytest.approx(
        [0.1 * s for s in robot_defaults("PUMA560-v0")["scale"]], rel=1e-6
    )
    assert approach.fields["base_lambda_scale"] == 2.0
    assert approach.flags == ("--base-lambda-scale", "2", "--scale", "3,1.5,0.8")
    config = TrainConfig(env_id="PUMA560-v0", **approach.fields)  # a valid config
    assert config.scale == (3.0, 1.5, 0.8)


@pytest.mark.slow  # a local Ray instance and two tiny trainings; CI runs it
def test_two_tiny_seeds_train_on_ray_workers(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    approach = APPROACHES["residual-ff"]
    todo = jobs([approach], [0, 1], "SCARA-v0", str(tmp_path), 16, env_kwargs=SHORT)
    rows: list[dict] = []
    run_grid(todo, rows.append, workers=2, backend="ray")
    assert sorted(r["key"] for r in rows) == ["residual-ff-SCARA-v0-s0", "residual-ff-SCARA-v0-s1"]
    assert {r["status"] for r in rows} == {"done"}, rows
    for job in todo:
        budget = json.loads((Path(job.out) / "budget.json").read_text())
        assert budget["timesteps"] == 16
        assert (Path(job.out) / "model.zip").is_file()
