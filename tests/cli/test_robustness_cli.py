"""Files: the eval and train CLIs on damaged model files, and atomic result writes.

``tests/cli/test_eval_cli.py`` already covers smcspo-eval's missing model, a model that is not a
zip at all, and its atomic ``results.json``; ``tests/rl/test_training.py`` covers
``load_trained`` on missing and unreadable files. This file adds what those leave out:

- a model file cut short (an interrupted copy or download) beside a valid ``config.json``;
- smcspo-train's ``--resume`` from a damaged checkpoint, and ``--pure-rl`` naming no model;
- smcspo-train's atomic writes of ``config.json`` / ``evaluation.json`` and ``model.zip``.

Each bad input must give exactly one line on stderr and a non-zero exit status.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from collections.abc import Callable
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

from smcspo_gym.cli.evaluate import main as eval_main  # noqa: E402
from smcspo_gym.cli.train import main as train_main  # noqa: E402
from smcspo_gym.rl import train as training  # noqa: E402

pytestmark = pytest.mark.rl

FRACTIONS = (0.02, 0.25, 0.5, 0.75, 0.98)


def run(main: Callable[[list[str]], int], argv: list[str]) -> tuple[int, str]:
    """Run a CLI in-process; ``(exit status, stderr)``."""
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, err.getvalue()


def assert_one_line_error(code: int, stderr: str, prog: str) -> None:
    lines = stderr.strip().splitlines()
    assert code != 0
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: error: "), stderr


@pytest.fixture(scope="module")
def saved_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real (untrained) pure-RL SAC model of PUMA560-v0 with the config.json that describes it."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    folder = tmp_path_factory.mktemp("model")
    env = gym.make("PUMA560-v0")
    try:
        SAC("MlpPolicy", env, buffer_size=10, device="cpu", seed=0).save(folder / "model.zip")
    finally:
        env.close()
    config = {"algo": "sac", "residual": None, "env_id": "PUMA560-v0", "env_kwargs": {}}
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def _truncated_copy(saved: Path, folder: Path, fraction: float) -> Path:
    folder.mkdir()
    data = (saved / "model.zip").read_bytes()
    (folder / "model.zip").write_bytes(data[: int(len(data) * fraction)])
    (folder / "config.json").write_bytes((saved / "config.json").read_bytes())
    return folder


EVAL_TINY = [
    "--env",
    "PUMA560-v0",
    "--set",
    "episode_seconds=0.05",
    "--window-start",
    "0.01",
    "--no-claims",
    "--no-figures",
    "--quiet",
]


def test_eval_runs_the_intact_model(saved_model: Path, tmp_path: Path) -> None:
    """The fixture's model is loadable, so the damaged copies below fail for their damage."""
    out = tmp_path / "results"
    code, stderr = run(eval_main, [*EVAL_TINY, "--agents", f"rl:{saved_model}", "--out", str(out)])
    assert code == 0, stderr
    assert (out / "results.json").is_file()


def test_eval_on_a_truncated_model_is_a_one_line_error(saved_model: Path, tmp_path: Path) -> None:
    for fraction in FRACTIONS:
        damaged = _truncated_copy(saved_model, tmp_path / f"cut{fraction}", fraction)
        out = tmp_path / f"results{fraction}"
        code, stderr = run(eval_main, [*EVAL_TINY, "--agents", f"rl:{damaged}", "--out", str(out)])
        assert_one_line_error(code, stderr, "smcspo-eval")
        assert not out.exists()


def test_eval_on_a_model_without_its_config_is_a_one_line_error(
    saved_model: Path, tmp_path: Path
) -> None:
    lonely = tmp_path / "lonely"
    lonely.mkdir()
    (lonely / "model.zip").write_bytes((saved_model / "model.zip").read_bytes())
    code, stderr = run(
        eval_main, [*EVAL_TINY, "--agents", f"rl:{lonely}", "--out", str(tmp_path / "out")]
    )
    assert_one_line_error(code, stderr, "smcspo-eval")
    assert "config.json" in stderr


TRAIN_TINY = ["--set", "episode_seconds=0.25", "--eval-freq", "0", "--quiet"]


def _run_with_checkpoint(tmp_path: Path, content: bytes) -> Path:
    out = tmp_path / "run"
    (out / training.CHECKPOINT_DIR).mkdir(parents=True)
    (out / training.CHECKPOINT_DIR / "model_100_steps.zip").write_bytes(content)
    return out


def test_resume_from_a_garbage_checkpoint_is_a_one_line_error(tmp_path: Path) -> None:
    out = _run_with_checkpoint(tmp_path, b"this is not a model")
    code, stderr = run(
        train_main, ["--out", str(out), "--resume", "--timesteps", "200", *TRAIN_TINY]
    )
    assert_one_line_error(code, stderr, "smcspo-train")
    assert not (out / "model.zip").exists()


def test_resume_from_a_truncated_checkpoint_is_a_one_line_error(
    saved_model: Path, tmp_path: Path
) -> None:
    data = (saved_model / "model.zip").read_bytes()
    for fraction in FRACTIONS:
        out = _run_with_checkpoint(tmp_path / str(fraction), data[: int(len(data) * fraction)])
        code, stderr = run(
            train_main, ["--out", str(out), "--resume", "--timesteps", "200", *TRAIN_TINY]
        )
        assert_one_line_error(code, stderr, "smcspo-train")


def test_pure_rl_naming_no_model_fails_before_training(tmp_path: Path) -> None:
    out = tmp_path / "run"
    code, stderr = run(
        train_main,
        [
            "--out",
            str(out),
            "--timesteps",
            "100",
            "--pure-rl",
            str(tmp_path / "no-such-run"),
            *TRAIN_TINY,
        ],
    )
    assert_one_line_error(code, stderr, "smcspo-train")
    assert not (out / "model.zip").exists()


# ---------------------------------------------------------------------------- atomic writes
def test_train_write_json_keeps_the_old_file_when_writing_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "evaluation.json"
    training.write_json(str(target), {"old": 1})
    assert json.loads(target.read_text()) == {"old": 1}

    def interrupted_fsync(fd: int) -> None:
        raise KeyboardInterrupt  # an interrupted run: the new text is written, not yet synced

    monkeypatch.setattr(os, "fsync", interrupted_fsync)
    with pytest.raises(KeyboardInterrupt):
        training.write_json(str(target), {"new": 2})
    assert json.loads(target.read_text()) == {"old": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evaluation.json"]


def test_train_save_model_keeps_the_old_model_when_saving_fails(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    target.write_bytes(b"old model")

    class Interrupted:
        def save(self, path: str) -> None:
            Path(path).write_bytes(b"half of a ")
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        training.save_model(Interrupted(), str(target))
    assert target.read_bytes() == b"old model"

    class Fine:
        def save(self, path: str) -> None:
            Path(path).write_bytes(b"new model")

    training.save_model(Fine(), str(target))
    assert target.read_bytes() == b"new model"
    assert os.path.exists(target)
