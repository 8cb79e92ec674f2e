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
