"""`.ci/run` sets CI mode itself, and in CI mode a skipped test fails.

`.ci/run` itself is not run here (it builds a fresh venv and runs the whole suite); what it does
before pytest is read from the script, and the hook of ``tests/conftest.py`` is run for real on
a test that skips.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / ".ci" / "run"


def _commands(path: Path) -> list[str]:
    """The script's lines without comments and blank lines, stripped."""
    lines = (line.split("#", 1)[0].strip() for line in path.read_text().splitlines())
    return [line for line in lines if line]


def test_ci_run_exports_ci_true_before_it_runs_pytest() -> None:
    commands = _commands(SCRIPT)
    exports = [i for i, line in enumerate(commands) if line == "export CI=true"]
    pytest_runs = [i for i, line in enumerate(commands) if line.split()[:1] == ["pytest"]]
    assert exports, ".ci/run does not export CI=true"
    assert pytest_runs, ".ci/run runs no pytest"
    assert exports[0] < pytest_runs[0]
    # Nothing between the export and pytest takes it back.
    between = commands[exports[0] + 1 : pytest_runs[0]]
    assert not [line for line in between if "CI=" in line.replace("CI_VENV", "")]


def _run_skipping_test(tmp_path: Path, ci: str | None) -> subprocess.CompletedProcess[str]:
    test = tmp_path / "test_skips.py"
    test.write_text("import pytest\n\n\ndef test_it_skips():\n    pytest.skip('no extra')\n")
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    if ci is not None:
        env["CI"] = ci
    env["PYTHONPATH"] = str(ROOT / "tests")
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "conftest"]
        + ["--rootdir", str(tmp_path), "-c", os.devnull, str(test)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_in_ci_mode_the_conftest_hook_turns_a_skip_into_a_failure(tmp_path: Path) -> None:
    ci = _run_skipping_test(tmp_path, "true")
    assert ci.returncode == 1, ci.stdout
    assert "skipped in CI, where nothing may be skipped" in ci.stdout
    local = _run_skipping_test(tmp_path, None)
    assert local.returncode == 0, local.stdout
    assert "1 skipped" in local.stdout


def test_ci_false_is_not_ci_mode(tmp_path: Path) -> None:
    """``CI=false`` (as some runners and users export outside CI) keeps a skip a skip."""
    run = _run_skipping_test(tmp_path, "false")
    assert run.returncode == 0, run.stdout
    assert "1 skipped" in run.stdout


def test_ci_mode_is_a_true_value_of_ci_only() -> None:
    from conftest import ci_mode

    for value in ("true", "TRUE", "True", "1", "yes", "Yes", " true "):
        assert ci_mode({"CI": value}), value
    for value in ("false", "FALSE", "0", "no", "off", "", "  "):
        assert not ci_mode({"CI": value}), value
    assert not ci_mode({})
