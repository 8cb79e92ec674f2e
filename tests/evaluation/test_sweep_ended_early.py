"""Issue 25 item 4 in smcspo-sweep: an episode that ended early is flagged and is no ratio."""

from __future__ import annotations

import csv
import math

from smcspo_gym.cli.sweep import main
from smcspo_gym.sweep.report import ratio_grid, summary_columns, summary_rows

STOP = "joint3 speed 9.1 rad/s exceeds the velocity limit 8 rad/s"


def _row(agent: str, x: str, value: float, termination: str = "") -> dict[str, str]:
    return {
        "env": "E",
        "agent": agent,
        "status": "ok",
        "termination": termination,
        "x": x,
        "y": "0",
        "error_norm_rms": repr(value),
    }


def test_the_summary_counts_the_episodes_that_ended_early_per_condition():
    rows = [_row("a", "0", 1.0), _row("a", "0", 0.1, STOP), _row("a", "1", 1.0)]
    entries = summary_rows(rows, ["env", "agent", "x"], ["error_norm_rms"])
    assert "ended_early" in summary_columns(["env"], ["error_norm_rms"])
    assert [(e["x"], e["episodes"], e["ended_early"]) for e in entries] == [
        ("0", 2, 1),
        ("1", 1, 0),
    ]


def test_the_heatmap_gives_no_ratio_where_the_agent_or_the_baseline_ended_early():
    rows = [
        _row("base", "0", 1.0),
        _row("other", "0", 0.4, STOP),  # a "win" of 0.4 that is a failure
        _row("base", "1", 1.0, STOP),  # a failed baseline
        _row("other", "1", 2.0),
        _row("base", "2", 1.0),
        _row("other", "2", 2.0),
    ]
    grid = ratio_grid(rows, "E", "other", "base", "x", "y", ["0", "1", "2"], ["0"], [])
    assert math.isinf(grid[0, 0]) and math.isinf(grid[0, 1])
    assert grid[0, 2] == 2.0


def test_a_one_agent_sweep_writes_no_blank_heatmap_but_a_note(tmp_path, capsys):
    out = tmp_path / "s"
    argv = [
        "--env", "PUMA560-v0", "--agents", "smcspo", "--set", "episode_seconds=0.05",
        "--window-start", "0", "--seeds", "0", "--grid", "payload_kg=0,1",
        "coulomb_friction=false,true", "--workers", "1", "--out", str(out),
    ]  # fmt: skip
    assert main(argv) == 0
    assert not (out / "heatmap.png").exists()
    assert "no heatmap: " in capsys.readouterr().err
    with open(out / "summary.csv", newline="") as handle:
        summary = list(csv.DictReader(handle))
    assert len(summary) == 4 and all(e["ended_early"] == "0" for e in summary)
