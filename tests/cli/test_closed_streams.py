"""The command lines with a closed stderr (``2>&-``, the progress bars' stream) or stdout.

Python leaves ``sys.stderr`` ``None`` when descriptor 2 is closed at start-up, and the next file
the process opens gets descriptor 2, so C code's prints (PyBullet's) would land in it. Each
command must run to the end, write its files, and keep its files clean of such prints.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TESTS = ROOT / "tests"


def _run_closed(module: str, argv: list[str], cwd: Path, fds: tuple[int, ...] = (2,)) -> int:
    """Run ``python -m module argv`` with the descriptors ``fds`` closed; its exit status."""

    def close() -> None:  # in the child, before it runs Python
        for fd in fds:
            os.close(fd)

    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    run = subprocess.run(
        [sys.executable, "-m", module, *argv],
        cwd=cwd,
        env=env,
        preexec_fn=close,
        stdout=None if 1 in fds else subprocess.DEVNULL,
        stderr=None if 2 in fds else subprocess.DEVNULL,
        timeout=600,
    )
    return run.returncode


@pytest.mark.parametrize("fds", [(2,), (1, 2)])
def test_smcspo_sweep_with_stderr_closed_runs_and_writes_clean_rows(tmp_path, fds) -> None:
    out = tmp_path / "sweep"
    argv = ["--env", "SCARA-v0", "--agents", "smcspo", "--set", "episode_seconds=0.05"]
    argv += ["--window-start", "0", "--seeds", "0", "1", "--workers", "1", "--out", str(out)]
    assert _run_closed("smcspo_gym.cli.sweep", [*argv, "--no-figures"], tmp_path, fds) == 0
    with open(out / "episodes.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert "pybullet" not in (out / "episodes.csv").read_text()


def test_smcspo_eval_with_stderr_closed_runs_and_writes_its_results(tmp_path) -> None:
    out = tmp_path / "eval"
    argv = ["--env", "SCARA-v0", "--agents", "smcspo", "--set", "episode_seconds=0.2"]
    argv += ["--window-start", "0", "--no-claims", "--no-figures", "--out", str(out)]
    assert _run_closed("smcspo_gym.cli.evaluate", argv, tmp_path) == 0
    results = json.loads((out / "results.json").read_text())
    assert results


@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs the [rl] extra"
)
def test_smcspo_train_with_stderr_closed_runs_with_its_progress_bar(tmp_path) -> None:
    out = tmp_path / "run"
    argv = ["--env", "SCARA-v0", "--timesteps", "60", "--hold-steps", "2", "--out", str(out)]
    argv += ["--set", "episode_seconds=0.1", "--eval-freq", "0", "--base", "smcspo"]
    assert _run_closed("smcspo_gym.cli.train", argv, tmp_path) == 0
    assert (out / "model.zip").is_file() and (out / "evaluation.json").is_file()
