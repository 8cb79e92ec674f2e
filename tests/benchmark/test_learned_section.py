"""smcspo-score table's learned section, on small synthetic entries of the --quick subset."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import trim_mean

from smcspo_gym.benchmark import QUICK
from smcspo_gym.benchmark.entry import append_row, write_manifest
from smcspo_gym.benchmark.table import leaderboard, markdown

ARM = "PUMA560-v0"
CELLS = [(ARM, r.name, c.name) for r in QUICK.references for c in QUICK.conditions]


def _entry(
    root: Path,
    name: str,
    agent: str,
    errors: tuple[float, float],
    activity: float,
    kind: str = "classical",
    failed_seed: int | None = None,
) -> Path:
    folder = root / name
    folder.mkdir()
    manifest = {
        "schema": 1,
        "protocol": QUICK.version,
        "base_protocol": QUICK.base_version,
        "quick": True,
        "comparable": False,
        "agent": agent,
        "agent_kind": kind,
        "information": "position-only",
        "arms": [ARM],
        "hyperparameters": {},
        "training": None,
        "package": {"version": "0", "git_commit": "unknown"},
        "machine": {},
        "episodes_planned": len(CELLS) * len(QUICK.seeds),
        "episodes_done": len(CELLS) * len(QUICK.seeds),
        "complete": True,
        "wall_seconds": 0.0,
        "cpu_seconds": 0.0,
    }
    write_manifest(folder, manifest)
    for arm, ref, cond in CELLS:
        for seed, error in zip(QUICK.seeds, errors):
            metrics = {
                "error_norm_rms": error,
                "max_error": error,
                "rms_error": [error],
                "max_error_joints": [error],
                "torque_norm_rms": 1.0,
                "torque_step_norm_rms": activity,
                "activity": activity,
                "saturation_share": 0.0,
                "steps": 10,
                "samples": 10,
            }
            append_row(
                folder,
                {
                    "key": f"{arm}/{ref}/{cond}/{seed}",
                    "arm": arm,
                    "reference": ref,
                    "condition": cond,
                    "seed": seed,
                    "failure": "diverged: synthetic" if seed == failed_seed else None,
                    "metrics": metrics,
                    "wall_seconds": 0.0,
                    "cpu_seconds": 0.0,
                },
            )
    return folder


def _score(error: float) -> float:
    """The score with e_low = 1 (pd-fd) and e_ref = 0.1 (smcspo): -100 log10(e)."""
    return 100.0 * math.log(1.0 / error) / math.log(1.0 / 0.1)


@pytest.fixture
def board(tmp_path: Path) -> dict:
    folders = [
        _entry(tmp_path, "pd-fd", "pd-fd", (1.0, 1.0), 0.001),
        _entry(tmp_path, "smcspo", "smcspo", (0.1, 0.1), 0.01),
        _entry(tmp_path, "smcspo-ff", "smcspo-ff", (0.05, 0.05), 0.02),
        # beyond: far better than smcspo-ff, the best classical entry at no more activity
        _entry(tmp_path, "res-a", "residual:a", (0.01, 0.011), 0.03, kind="residual"),
        # not beyond: noisier than smcspo-ff and worse; one failed episode per cell
        _entry(tmp_path, "res-b", "residual:b", (0.08, 0.09), 0.05, "residual", failed_seed=1),
        # quieter than every classical entry, better than the quietest (pd-fd): beyond
        _entry(tmp_path, "res-c", "residual:c", (0.5, 0.55), 0.0001, kind="residual"),
    ]
    return leaderboard(folders)


def test_learned_entries_get_their_iqm_interval_and_probabilities(board: dict) -> None:
    rows = {r["name"]: r for r in board["learned"]}
    assert set(rows) == {"res-a", "res-b", "res-c"}
    a = rows["res-a"]
    scores_a = [_score(e) for _ in CELLS for e in (0.01, 0.011)]
    assert a["iqm"] == pytest.approx(trim_mean(scores_a, 0.25), rel=1e-12)
    assert a["iqm_low"] <= a["iqm"] <= a["iqm_high"]
    assert a["poi_smcspo"][0] == 1.0 and a["poi_smcspo-ff"][0] == 1.0
    b = rows["res-b"]
    scores_b = [s for _ in CELLS for s in (_score(0.08), 0.0)]  # a failed episode: min(s, 0)
    assert b["iqm"] == pytest.approx(trim_mean(scores_b, 0.25), rel=1e-12)
    assert b["failure_rate"] == 0.5
    # b's passed episodes beat smcspo and its failed ones lose: half, in every cell
    assert b["poi_smcspo"][0] == pytest.approx(0.5)
    assert b["poi_smcspo-ff"][0] == pytest.approx(0.0)
    assert a["activity"] == 0.03 and b["activity"] == 0.05


def test_beyond_the_classical_front_is_against_the_best_classical_entry_at_no_more_activity(
    board: dict,
) -> None:
    rows = {r["name"]: r for r in board["learned"]}
    assert rows["res-a"]["front_entry"] == "smcspo-ff" and rows["res-a"]["beyond_front"]
    assert rows["res-b"]["front_entry"] == "smcspo-ff" and not rows["res-b"]["beyond_front"]
    # quieter than every classical entry: compared with the quietest, pd-fd (score 0)
    assert rows["res-c"]["front_entry"] == "pd-fd" and rows["res-c"]["beyond_front"]
    assert rows["res-c"]["front_iqm"] == pytest.approx(0.0, abs=1e-12)


def test_the_markdown_has_the_learned_section_only_with_learned_entries(
    board: dict, tmp_path: Path
) -> None:
    text = markdown(board)
    assert "Learned entries" in text
    line = next(x for x in text.splitlines() if x.startswith(f"| res-a | {ARM} |"))
    assert "| yes (vs smcspo-ff" in line
    classical = leaderboard([tmp_path / n for n in ("pd-fd", "smcspo", "smcspo-ff")])
    assert classical["learned"] == []
    assert "Learned entries" not in markdown(classical)


def test_the_learned_section_regenerates_bit_identically(board: dict, tmp_path: Path) -> None:
    again = leaderboard(
        [tmp_path / n for n in ("pd-fd", "smcspo", "smcspo-ff", "res-a", "res-b", "res-c")]
    )
    assert np.array_equal(
        [r["iqm_low"] for r in board["learned"]], [r["iqm_low"] for r in again["learned"]]
    )
    assert markdown(board) == markdown(again)
