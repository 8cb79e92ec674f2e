"""Bad command lines that were accepted, hung or wrote files (issue 19): one line, exit 2."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

TINY = ["--set", "episode_seconds=0.05", "--window-start", "0"]


def _closed_port() -> int:
    """A local TCP port with nothing listening on it (bound once, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("address", ["127.0.0.1:1", "ray://127.0.0.1:{port}", "127.0.0.1:{port}"])
def test_a_ray_address_where_nothing_listens_is_one_line_and_exit_2_before_any_file(
    tmp_path: Path, address: str
) -> None:
    pytest.importorskip("ray")
    out = tmp_path / "sweep"
    address = address.format(port=_closed_port())
    command = [
        sys.executable,
        "-m",
        "smcspo_gym.cli.sweep",
        "--backend",
        "ray",
        "--address",
        address,
        "--agents",
        "smcspo",
        "--out",
        str(out),
        "--quiet",
        *TINY,
    ]
    env = {**os.environ, "RAY_ADDRESS": ""}
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 2, done.stderr
    err = done.stderr.strip()
    assert err.startswith("smcspo-sweep: error:") and "\n" not in err, err
    assert address.removeprefix("ray://") in err and "Ray" in err
    assert not out.exists()  # no sweep.json, no episodes.csv, no folder


def _status(main, argv: list[str]) -> int:
    """A CLI's exit status, whether it returns it or argparse exits with it."""
    try:
        return int(main(argv))
    except SystemExit as exc:
        return int(exc.code or 0)


def _one_line_error(err: str, prog: str) -> str:
    err = err.strip()
    assert err.startswith(f"{prog}: error:") and "\n" not in err, err
    return err


@pytest.mark.parametrize("prog", ["smcspo-eval", "smcspo-sweep", "smcspo-train"])
def test_an_empty_out_is_refused_and_nothing_lands_in_the_current_folder(
    prog: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    from smcspo_gym.cli import evaluate, sweep, train

    main = {"smcspo-eval": evaluate, "smcspo-sweep": sweep, "smcspo-train": train}[prog].main
    monkeypatch.chdir(tmp_path)
    short = ["--timesteps", "10", "--set", "episode_seconds=0.05", "--eval-freq", "0"]
    argv = ["--out", "", "--quiet", *(short if prog == "smcspo-train" else [*TINY, "--no-claims"])]
    if prog == "smcspo-sweep":
        argv.remove("--no-claims")
    assert _status(main, argv) == 2
    assert "--out" in _one_line_error(capsys.readouterr().err, prog)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("prog", ["smcspo-eval", "smcspo-sweep", "smcspo-train"])
def test_an_env_option_set_twice_is_refused_everywhere(prog: str, tmp_path: Path, capsys) -> None:
    from smcspo_gym.cli import evaluate, sweep, train

    main = {"smcspo-eval": evaluate, "smcspo-sweep": sweep, "smcspo-train": train}[prog].main
    out = tmp_path / "out"
    argv = ["--set", "payload_kg=1", "--set", "payload_kg=2", "--out", str(out), "--quiet"]
    short = ["--timesteps", "10", "--eval-freq", "0"] if prog == "smcspo-train" else TINY
    assert _status(main, [*argv, *short]) == 2
    err = _one_line_error(capsys.readouterr().err, prog)
    assert "payload_kg" in err and "twice" in err
    assert not out.exists()


def test_set_options_given_twice_are_refused_by_the_one_parser() -> None:
    from smcspo_gym.cli.set_options import parse_set_options

    with pytest.raises(ValueError, match=r"--set gives 'payload_kg' twice"):
        parse_set_options(["payload_kg=1", "coulomb_friction=false", "payload_kg=2"])
    assert parse_set_options(["payload_kg=1", "coulomb_friction=false"]) == {
        "payload_kg": 1,
        "coulomb_friction": False,
    }


def test_a_base_for_a_pure_rl_run_is_refused(tmp_path: Path, capsys) -> None:
    from smcspo_gym.cli.train import main

    out = tmp_path / "run"
    argv = ["--no-residual", "--base", "adrc", "--out", str(out), "--quiet", "--timesteps", "10"]
    assert main([*argv, "--set", "episode_seconds=0.05", "--eval-freq", "0"]) == 2
    err = _one_line_error(capsys.readouterr().err, "smcspo-train")
    assert "--base" in err and "--no-residual" in err
    assert not out.exists()


def test_a_one_axis_sweep_says_why_it_draws_no_heatmap(tmp_path: Path, capsys) -> None:
    pytest.importorskip("matplotlib")
    from smcspo_gym.cli.sweep import main

    out = tmp_path / "sweep"
    argv = ["--agents", "smcspo", "--grid", "payload_kg=0,1", "--out", str(out), "--workers", "1"]
    assert main([*argv, *TINY]) == 0
    captured = capsys.readouterr()
    assert "no heatmap" in captured.err and "two grid axes" in captured.err
    assert "payload_kg" in captured.err
    assert not (out / "heatmap.png").exists() and (out / "summary.csv").exists()
    # --quiet silences the note with the progress bar: nothing on stderr.
    assert main([*argv, "--quiet", *TINY, "--out", str(tmp_path / "quiet")]) == 0
    assert capsys.readouterr().err == ""
