"""docs/residual-rl.md says which files a run writes and when, and how to load a model: check both.

The README of 0.1 promised `curve.csv`, `episodes.csv` and `training_curve.png` from every run,
which a `--eval-freq 0` run does not write; the page's table now says when each file is written,
and this test holds it to what `smcspo-train` does. The page's loading example runs as written.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from smcspo_gym.rl.train import TrainConfig, train  # noqa: E402

pytestmark = [pytest.mark.rl, pytest.mark.slow]  # two short training runs with evaluation

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "residual-rl.md"
sys.path.insert(0, str(ROOT / "tests"))
from test_docs import fenced_blocks  # noqa: E402


def _table() -> dict[str, str]:
    """The page's "What a run writes" table: file name -> when."""
    text = PAGE.read_text()
    table = text[text.index("| file | when |") :].split("\n\n", 1)[0]
    rows = {}
    for row in table.splitlines()[2:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        rows[re.fullmatch(r"`([^`]+)`", cells[0]).group(1)] = cells[1]
    return rows


def _run(out: Path, eval_freq: int) -> None:
    train(
        TrainConfig(
            out=str(out),
            timesteps=150,
            hold_steps=2,
            env_kwargs={"episode_seconds": 0.25},  # 75 agent steps an episode
            checkpoint_freq=100,
            eval_freq=eval_freq,
            base="smcspo",  # no calibration episode: the files are the same for every base
            progress_bar=False,
            verbose=False,
            hyperparameters={"learning_starts": 50, "batch_size": 16, "buffer_size": 1_000},
        )
    )


def test_the_run_folder_table_and_the_loading_example(tmp_path, monkeypatch) -> None:
    rows = _table()
    always = [name for name, when in rows.items() if when.startswith("always")]
    assert {"model.zip", "config.json", "evaluation.json", "checkpoints/"} <= set(always)
    assert rows["curve.csv"].startswith("only with `--eval-freq N > 0`")
    assert rows["training_curve.png"].startswith("only where `curve.csv` is written")
    assert rows["episodes.csv"].startswith("once a training episode has ended")

    no_curve = tmp_path / "no-curve"
    _run(no_curve, eval_freq=0)
    for name in always:
        assert (no_curve / name).exists(), name
    assert not (no_curve / "curve.csv").exists()
    assert not (no_curve / "training_curve.png").exists()
    assert (no_curve / "episodes.csv").exists()  # two 75-step episodes ended

    curve = tmp_path / "runs" / "sac-residual"
    _run(curve, eval_freq=100)
    for name in (*always, "curve.csv", "training_curve.png", "episodes.csv"):
        assert (curve / name).exists(), name

    # The page's loading example, as written, on that run folder.
    text = PAGE.read_text()
    section = text[text.index("## Loading a trained model") :].split("\n## ", 1)[0]
    (code,) = [c for lang, c, _ in fenced_blocks(section) if lang == "python"]
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(code, "residual-rl.md[loading]", "exec"), namespace)
    assert namespace["done"] is True
    assert os.path.exists(tmp_path / "runs" / "sac-residual" / "model.zip")
