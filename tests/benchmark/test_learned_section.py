"""smcspo-score table's learned section, on small synthetic entries of the --quick subset."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import trim_mean

from smcspo_gym.benchmark import QUICK
from smcspo_gym.benchmark.entry import append_row, write_manifest
from smcspo_gym.benchmark.learned import approach_name
from smcspo_gym.benchmark.learned_plot import plot_approach_curves
from smcspo_gym.benchmark.table import leaderboard, learned_figure_path, markdown, plot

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
    # a learned entry is a row of the learned section only, not of the main or breakdown tables
    lines = text.splitlines()
    assert not any("`residual:a`" in x for x in lines)  # the main table names agents
    assert any("`smcspo-ff`" in x for x in lines)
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


@pytest.fixture
def seeds_board(tmp_path: Path) -> dict:
    folders = [
        _entry(tmp_path, "pd-fd", "pd-fd", (1.0, 1.0), 0.001),
        _entry(tmp_path, "smcspo", "smcspo", (0.1, 0.1), 0.01),
        _entry(tmp_path, "smcspo-ff", "smcspo-ff", (0.05, 0.05), 0.02),
        _entry(tmp_path, "app-s0", "residual:s0", (0.01, 0.02), 0.03, kind="residual"),
        _entry(tmp_path, "app-s1", "residual:s1", (0.04, 0.08), 0.05, kind="residual"),
        _entry(tmp_path, "other-s0", "residual:o", (0.2, 0.2), 0.02, kind="residual"),
    ]
    for name, wall in (("app-s0", 60.0), ("app-s1", 120.0)):
        path = tmp_path / name / "manifest.json"
        manifest = json.loads(path.read_text())
        manifest["training"] = {
            "seed": int(name[-1]),
            "budget": {
                "timesteps": 100,
                "timesteps_trained": 100,
                "wall_seconds": wall,
                "cpu_seconds": wall / 2,
            },
        }
        path.write_text(json.dumps(manifest))
    return leaderboard(folders)


def test_approach_names_drop_the_training_seed() -> None:
    assert approach_name("residual-ff-PUMA560-v0-s3") == "residual-ff-PUMA560-v0"
    assert approach_name("sac-residual-s12") == "sac-residual"
    assert approach_name("smcspo-ff") == "smcspo-ff"


def test_an_approach_pools_its_seeds_episodes_cell_by_cell(seeds_board: dict) -> None:
    rows = {r["name"]: r for r in seeds_board["learned_approaches"]}
    assert set(rows) == {"app", "other"}
    app = rows["app"]
    assert app["seeds"] == ["app-s0", "app-s1"]
    pooled = [_score(e) for _ in CELLS for e in (0.01, 0.02, 0.04, 0.08)]
    assert app["iqm"] == pytest.approx(trim_mean(pooled, 0.25), rel=1e-12)
    assert app["iqm_low"] <= app["iqm"] <= app["iqm_high"]
    own = [
        trim_mean([_score(e) for _ in CELLS for e in pair], 0.25)
        for pair in ((0.01, 0.02), (0.04, 0.08))
    ]
    assert app["seed_iqms"] == pytest.approx(own, rel=1e-12)
    assert app["activity"] == pytest.approx(0.04)  # the median over both seeds' episodes
    assert app["wall_seconds"] == 90.0 and app["cpu_seconds"] == 45.0
    assert app["timesteps"] == 100
    assert math.isnan(rows["other"]["wall_seconds"])  # no budget recorded
    assert rows["other"]["front_entry"] == "smcspo-ff" and not rows["other"]["beyond_front"]
    # judged against smcspo-ff (error 0.05): "other" (0.2) loses every pair; of "app"'s errors
    # 0.01, 0.02, 0.04 and 0.08, three in four are below 0.05
    assert rows["other"]["poi_front"][0] == 0.0
    assert rows["app"]["front_entry"] == "smcspo-ff"
    assert rows["app"]["poi_front"][0] == pytest.approx(0.75)


def test_the_markdown_and_the_learned_figure_show_the_approaches(
    seeds_board: dict, tmp_path: Path
) -> None:
    text = markdown(seeds_board, "board-learned.png")
    line = next(x for x in text.splitlines() if x.startswith(f"| app | {ARM} | 2 |"))
    assert "100, 1.5, 0.8 |" in line
    assert "![Learned approaches against the classical front](board-learned.png)" in text
    assert list(seeds_board["learned_classical"]) == [ARM]
    assert set(seeds_board["learned_classical"][ARM]) == {"pd-fd", "smcspo", "smcspo-ff"}
    path = tmp_path / "board.png"
    plot(seeds_board, path)
    learned = learned_figure_path(path)
    assert learned.name == "board-learned.png"
    assert learned.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    first = learned.read_bytes()
    plot(seeds_board, path)
    assert learned.read_bytes() == first  # regenerates byte for byte


def test_training_curves_are_drawn_per_approach(tmp_path: Path) -> None:
    models = tmp_path / "models"
    for name in ("app-PUMA560-v0-s0", "app-PUMA560-v0-s1", "lone-s0"):
        run = models / name
        run.mkdir(parents=True)
        (run / "curve.csv").write_text(
            "timesteps,wall_s,rms_error,rms_torque,completed\n0,0.1,0.002,1.0,True\n"
            "100,1.0,0.0015,1.0,True\n"
        )
        (run / "config.json").write_text(json.dumps({"algo": "sac", "seed": int(name[-1])}))
    written = plot_approach_curves(models, tmp_path / "curves")
    assert set(written) == {"app-PUMA560-v0", "lone"}
    for path in written.values():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_learned_rows_activity_and_failures_are_over_its_scored_cells_only(
    tmp_path: Path,
) -> None:
    """As the classical entries it is compared with: a cell the anchors leave out is left out."""
    folders = [
        _entry(tmp_path, "pd-fd", "pd-fd", (1.0, 1.0), 0.001),
        _entry(tmp_path, "smcspo", "smcspo", (0.1, 0.1), 0.01),
        _entry(tmp_path, "res-s0", "residual:r", (0.01, 0.01), 0.03, kind="residual"),
    ]
    left_out = "/".join(CELLS[0])

    def rewrite(name: str, change: Callable[[dict], None]) -> None:
        path = tmp_path / name / "episodes.jsonl"
        rows = [json.loads(line) for line in path.read_text().splitlines()]
        for row in rows:
            if row["key"].startswith(left_out + "/"):
                change(row)
        path.write_text("".join(json.dumps(r) + "\n" for r in rows))

    def as_smcspo(row: dict) -> None:  # pd-fd as good as SMCSPO there: a degenerate cell
        row["metrics"]["error_norm_rms"] = 0.1

    def loud_failure(row: dict) -> None:  # the learned entry fails there, very loudly
        row["failure"] = "diverged: synthetic"
        row["metrics"]["activity"] = 100.0

    rewrite("pd-fd", as_smcspo)
    rewrite("res-s0", loud_failure)
    board = leaderboard(folders)
    assert left_out in board["degenerate_cells"]
    for row in (board["learned"][0], board["learned_approaches"][0]):
        assert row["failure_rate"] == 0.0
        assert row["activity"] == 0.03
