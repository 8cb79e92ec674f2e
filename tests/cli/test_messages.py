"""One-line messages that name the problem: a bad ``--set`` value, an option ``--set`` does not
take, ``--version`` everywhere, and ``smcspo-train --quiet`` keeping its results table."""

from __future__ import annotations

import importlib.util

import pytest

from smcspo_gym import __version__
from smcspo_gym.cli.evaluate import main as eval_main
from smcspo_gym.cli.set_options import parse_set_options

EVAL = ["--env", "PUMA560-v0", "--agents", "smcspo", "--no-claims", "--no-figures", "--quiet"]


def test_a_bad_set_value_is_named_without_gymnasiums_wrapper_text(tmp_path, capsys) -> None:
    assert eval_main([*EVAL, "--set", "mass_scale=abc", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "smcspo-eval: error: PUMA560-v0: mass_scale must be a number, got 'abc' (str)"
    assert "environment creator" not in err and "kwargs" not in err


def test_a_documented_option_that_set_does_not_take_says_why(tmp_path, capsys) -> None:
    assert eval_main([*EVAL, "--set", "velocity_sensor=true", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "unknown" not in err
    assert "env option 'velocity_sensor' cannot be set with --set: the agent decides it" in err
    with pytest.raises(ValueError, match="unknown env option 'nope'"):
        parse_set_options(["nope=1"])
    with pytest.raises(ValueError, match="'render_mode' cannot be set with --set"):
        parse_set_options(["render_mode=human"])


needs_rl = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs the [rl] extra"
)


@needs_rl
def test_smcspo_train_has_a_version(capsys) -> None:
    from smcspo_gym.cli.train import main

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.strip() == f"smcspo-train {__version__}"


@needs_rl
@pytest.mark.rl
def test_smcspo_train_quiet_still_prints_the_results_table(tmp_path, capsys) -> None:
    from smcspo_gym.cli.train import main

    argv = ["--env", "SCARA-v0", "--timesteps", "60", "--hold-steps", "2", "--quiet"]
    argv += ["--set", "episode_seconds=0.1", "--eval-freq", "0", "--base", "smcspo"]
    assert main([*argv, "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "RMS error (mrad)" in out and "held_out" in out  # the table
    assert "wrote " not in out  # the progress lines stay quiet
