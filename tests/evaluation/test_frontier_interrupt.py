"""Issue 25 item 7: Ctrl-C and kill -9 on ``smcspo-eval --suite frontier``, and ``--resume``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import psutil
import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from smcspo_gym.evaluation import frontier as F

SHORT = F.FrontierCondition(
    "PUMA short",
    "PUMA560-v0",
    {"coulomb_friction": True, "episode_seconds": 0.2},
    window_start=0.05,
)
AGENTS = [
    F.FrontierAgent("smcspo", "spo", None, 1.0),
    F.FrontierAgent("smc", None, None, 1.0),
    F.FrontierAgent("ctm", None, None, 1.0),
    F.FrontierAgent("smc", "so", "bandwidth", 1.0),  # the same as "poles": a TuningWarning
    F.FrontierAgent("ctm", "hgo", "bandwidth", 0.5),  # the same as "poles": a TuningWarning
    F.FrontierAgent("smcspo", "so", None, 2.0),
]
#: Sixteen agents x conditions, four tasks of four agents per condition on two workers.
LABELS = [
    "smcspo x1", "smcspo-so x1", "smc x1", "ctm x1",
    "smcspo x0.5", "smc x0.5", "ctm x0.5", "smcspo x2",
]  # fmt: skip


def _command(out: Path, *more: str) -> list[str]:
    return [
        sys.executable, "-m", "smcspo_gym.cli.evaluate", "--suite", "frontier", "--workers", "2",
        "--classical", *LABELS, "--set", "episode_seconds=3", "--window-start", "0.5",
        "--quiet", "--no-figures", "--out", str(out), *more,
    ]  # fmt: skip


def _start(out: Path, tmp_path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        _command(out),
        cwd=tmp_path,  # not the checkout: `-m` would import its smcspo_gym, shadowing the install
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's job
    )


def _rows(out: Path) -> list[str]:
    path = out / F.ROWS_FILE
    return path.read_text().splitlines()[1:] if path.exists() else []


def _wait_for_rows(proc: subprocess.Popen, out: Path, count: int) -> None:
    deadline = time.monotonic() + 300
    while len(_rows(out)) < count:
        assert proc.poll() is None, "the suite ended before it could be interrupted"
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_the_suite_lists_both_rules_without_warning_about_itself():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a TuningWarning fails the test
        result = F.run_frontier([SHORT], AGENTS, seeds=[0])
    assert [r["agent"] for r in result.rows] == [a.label for a in AGENTS]


def test_a_resumed_run_keeps_the_kept_rows_and_gives_the_same_result(tmp_path):
    path = tmp_path / F.ROWS_FILE
    whole = F.run_frontier([SHORT], AGENTS, seeds=[0], rows_file=path)
    lines = path.read_text().splitlines()
    assert len(lines) == 1 + len(AGENTS)
    # What an interruption leaves: the header, the first task's rows and a line cut short.
    kept = lines[: 1 + F.runner.AGENTS_PER_TASK]
    path.write_text("\n".join(kept) + "\n" + lines[-1][:17])
    resumed = F.run_frontier([SHORT], AGENTS, seeds=[0], rows_file=path, resume=True)
    assert resumed.rows == whole.rows  # bit-identical numbers, same order
    assert path.read_text().splitlines()[: len(kept)] == kept
    assert len(path.read_text().splitlines()) == 1 + len(AGENTS)
    with pytest.raises(ValueError, match="another frontier run.*seeds"):
        F.run_frontier([SHORT], AGENTS, seeds=[1], rows_file=path, resume=True)


@pytest.mark.slow
@pytest.mark.parametrize("target", ["main", "group"])
def test_ctrl_c_exits_within_2_s_with_one_line_keeps_the_rows_and_resumes(tmp_path, target):
    out = tmp_path / "frontier"
    proc = _start(out, tmp_path)
    try:
        _wait_for_rows(proc, out, 1)
        sent = time.monotonic()
        if target == "main":
            os.kill(proc.pid, signal.SIGINT)
        else:
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C in a terminal reaches the whole group
        _, err = proc.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130
    assert took < 2.0, f"took {took:.2f} s to exit after SIGINT"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and "--resume" in lines[0], err
    kept = _rows(out)
    assert 1 <= len(kept) < 16
    done = subprocess.run(
        _command(out, "--resume"), cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr
    assert _rows(out)[: len(kept)] == kept and len(_rows(out)) == 16
    doc = json.loads((out / "frontier.json").read_text())
    assert len(doc["rows"]) == 16
    by_agent = {(r["condition"], r["agent"]): r for r in map(json.loads, kept)}
    for row in doc["rows"]:
        if (row["condition"], row["agent"]) in by_agent:
            assert (
                row["error_norm_rms"]
                == by_agent[(row["condition"], row["agent"])]["error_norm_rms"]
            )


@pytest.mark.slow
def test_the_workers_of_a_suite_killed_with_sigkill_exit_within_5_s(tmp_path):
    out = tmp_path / "killed"
    proc = _start(out, tmp_path)
    try:
        deadline = time.monotonic() + 300
        workers: list[psutil.Process] = []
        while len(workers) < 2:
            assert proc.poll() is None and time.monotonic() < deadline
            workers = [
                p
                for p in psutil.Process(proc.pid).children(recursive=True)
                if "spawn_main" in " ".join(p.cmdline())
            ]
            time.sleep(0.1)
        time.sleep(1.0)  # the workers hold their episodes
        everyone = psutil.Process(proc.pid).children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)  # the main process only, as a CI timeout may
        proc.wait(timeout=30)
        _, alive = psutil.wait_procs(everyone, timeout=5)
        left = [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]
        for p in left:  # do not leave them running if the test fails
            p.kill()
        assert not left, [" ".join(p.cmdline()) for p in left]
    finally:
        for p in psutil.Process().children(recursive=True):
            p.kill()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


@pytest.mark.slow
def test_tasks_that_finish_out_of_order_give_the_rows_in_order(tmp_path):
    one = F.run_frontier([SHORT], AGENTS, seeds=[0])
    two = F.run_frontier([SHORT], AGENTS, seeds=[0], workers=2, rows_file=tmp_path / "rows")
    assert len(AGENTS) > F.runner.AGENTS_PER_TASK  # two tasks, on two workers
    assert two.rows == one.rows


def test_resume_is_refused_without_the_frontier_suite(capsys):
    from smcspo_gym.cli.evaluate import main

    with pytest.raises(SystemExit) as exit_:
        main(["--resume", "--quiet"])
    assert exit_.value.code == 2
    assert "--resume is for --suite frontier" in capsys.readouterr().err
