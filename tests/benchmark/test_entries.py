"""smcspo-score run / table / check on the --quick subset: resume, schemas, BYO agent, refusals."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from smcspo_gym.benchmark import QUICK
from smcspo_gym.benchmark.entry import information_class, read_entry, read_episodes
from smcspo_gym.benchmark.runner import check_entry, run_entry
from smcspo_gym.benchmark.table import BEGIN, END, leaderboard, markdown, write_markdown
from smcspo_gym.cli.score import main

TIMING = ("wall_seconds", "cpu_seconds")
BYO = """
from agents import CTM


def make(env):
    return CTM.from_env(env, observer="eso")


make.information = "position-only"  # what it uses: the default, said out loud
make.hyperparameters = {"law": "ctm", "observer": "eso"}  # recorded in the manifest
"""


def _rows(folder: Path) -> dict[str, dict]:
    return {
        r["key"]: {k: v for k, v in r.items() if k not in TIMING} for r in read_episodes(folder)
    }


def _cli(args: list[str], cwd: Path, extra_path: Path | None = None) -> subprocess.Popen:
    path = os.pathsep.join(filter(None, [str(extra_path or ""), os.environ.get("PYTHONPATH")]))
    return subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from smcspo_gym.cli.score import main; sys.exit(main())",
            *args,
        ],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": path},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> Path:
    """The two anchors' quick entries, run in this process."""
    root = tmp_path_factory.mktemp("quick")
    for agent in ("pd-fd", "smcspo"):
        run_entry(agent, root / agent, quick=True, workers=0)
    return root


def test_a_quick_entry_is_labelled_not_comparable_and_validates(quick, capsys):
    manifest, rows = read_entry(quick / "smcspo")
    assert manifest["quick"] is True and manifest["comparable"] is False
    assert manifest["protocol"] == "track-v1-quick" and "not comparable" in manifest["note"]
    assert manifest["complete"] and len(rows) == manifest["episodes_planned"] == len(
        QUICK.cells()
    ) * len(QUICK.seeds)
    assert manifest["information"] == "position-only"
    assert main(["table", str(quick / "pd-fd"), str(quick / "smcspo")]) == 0
    assert "--quick: not comparable" in capsys.readouterr().out


def test_the_anchors_score_0_and_100_and_the_table_is_bit_reproducible(quick, tmp_path):
    board = leaderboard([quick / "pd-fd", quick / "smcspo"])
    by = {e["agent"]: e for e in board["entries"]}
    assert board["cells"] == len(QUICK.cells()) and board["degenerate_cells"] == []
    # per episode around the cell's mean: the IQM of the anchors is near 0 and 100
    assert by["pd-fd"]["iqm"] == pytest.approx(0.0, abs=3.0)
    assert by["smcspo"]["iqm"] == pytest.approx(100.0, abs=3.0)
    assert by["smcspo"]["poi"] == pytest.approx(0.5) and by["pd-fd"]["poi"] == 0.0
    assert by["smcspo"]["ranked"] and by["pd-fd"]["failure_rate"] == 0.0
    page = tmp_path / "page.md"
    page.write_text(f"# Board\n\n{BEGIN}\nold\n{END}\n\ntail\n")
    write_markdown(board, page)
    first = page.read_text()
    assert first.startswith("# Board") and first.endswith("tail\n") and "old" not in first
    write_markdown(leaderboard([quick / "pd-fd", quick / "smcspo"]), page)
    assert page.read_text() == first
    assert markdown(board) in first


def test_check_reproduces_an_entry_and_names_a_metric_that_differs(quick, tmp_path):
    assert check_entry(quick / "smcspo", sample=2, seed=0) == []
    bad = tmp_path / "bad"
    shutil.copytree(quick / "smcspo", bad)
    lines = (bad / "episodes.jsonl").read_text().splitlines()
    rows = [json.loads(x) for x in lines]
    for row in rows:
        row["metrics"]["error_norm_rms"] *= 1 + 1e-6
    (bad / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    problems = check_entry(bad, sample=1, seed=0)
    assert problems and "error_norm_rms" in problems[0]
    assert main(["check", str(bad), "--sample", "1"]) == 1


def test_a_file_that_does_not_validate_is_refused_naming_the_field(quick, tmp_path, capsys):
    entry = tmp_path / "e"
    shutil.copytree(quick / "smcspo", entry)
    manifest = json.loads((entry / "manifest.json").read_text())
    manifest["information"] = "clairvoyant"
    (entry / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="field 'information'"):
        read_entry(entry)
    del manifest["information"]
    (entry / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="field 'information'"):
        read_entry(entry)
    shutil.copy(quick / "smcspo" / "manifest.json", entry / "manifest.json")
    row = json.loads((entry / "episodes.jsonl").read_text().splitlines()[0])
    row["metrics"]["error_norm_rms"] = "small"
    (entry / "episodes.jsonl").write_text(json.dumps(row) + "\n")
    with pytest.raises(ValueError, match=r"line 1: field 'metrics.error_norm_rms'"):
        read_entry(entry)
    assert main(["table", str(entry)]) == 2
    assert "metrics.error_norm_rms" in capsys.readouterr().err


def test_a_table_of_mixed_protocol_versions_is_refused(quick, tmp_path, capsys):
    other = tmp_path / "v2"
    shutil.copytree(quick / "smcspo", other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest.update(protocol="track-v2", base_protocol="track-v2")
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match="different protocol versions.*track-v1-quick.*track-v2"):
        leaderboard([quick / "pd-fd", quick / "smcspo", other])
    assert main(["table", str(quick / "pd-fd"), str(other)]) == 2
    assert "different protocol versions" in capsys.readouterr().err


def test_the_information_rule_comes_from_the_agent_registry(tmp_path, monkeypatch):
    assert information_class("smcspo") == "position-only"
    assert information_class("pd-fd") == "position-only"
    assert information_class("smc:eso") == "position-only"
    assert information_class("ctm") == "velocity"
    assert information_class("smcspo-ff-oracle") == "oracle"
    (tmp_path / "declared.py").write_text(
        "from agents import CTM\n\ndef make(env):\n    return CTM.from_env(env)\n"
        "make.velocity_sensor = True\n\ndef plain(env):\n    return None\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert information_class("declared:make") == "velocity"
    assert information_class("declared:plain") == "position-only"
    assert information_class("declared:plain", "oracle") == "oracle"
    with pytest.raises(ValueError, match="for MODULE:FACTORY"):
        information_class("smcspo", "oracle")


def test_resume_after_sigint_gives_the_rows_of_an_uninterrupted_run(quick, tmp_path):
    out = tmp_path / "resumed"
    proc = _cli(
        ["run", "smcspo", "--quick", "--workers", "1", "--quiet", "--out", str(out)], tmp_path
    )
    log = out / "episodes.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if log.exists() and log.read_text().count("\n") >= 1:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "resume" in err
    manifest, rows = read_entry(out)
    assert not manifest["complete"] and 1 <= len(rows) < manifest["episodes_planned"]
    with open(log, "a") as handle:  # a torn last line, as a kill -9 mid-write leaves
        handle.write('{"key": "PUMA560-v0/paper/noise/1", "arm": "PUM')
    again = _cli(
        ["run", "smcspo", "--quick", "--workers", "1", "--quiet", "--out", str(out)], tmp_path
    )
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert read_entry(out)[0]["complete"]
    assert _rows(out) == _rows(quick / "smcspo")


def test_a_bring_your_own_agent_runs_through_the_protocol_and_shows_in_the_table(quick, tmp_path):
    (tmp_path / "my_agent.py").write_text(BYO)
    out = tmp_path / "mine"
    proc = _cli(
        ["run", "my_agent:make", "--quick", "--workers", "1", "--out", str(out)],
        tmp_path,
        extra_path=tmp_path,
    )
    stdout, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "not comparable" in stdout
    manifest, rows = read_entry(out)
    assert manifest["agent_kind"] == "factory" and manifest["information"] == "position-only"
    assert manifest["hyperparameters"] == {"law": "ctm", "observer": "eso"}
    assert all(r["metrics"] is not None for r in rows)
    board = leaderboard([quick / "pd-fd", quick / "smcspo", out])
    mine = [e for e in board["entries"] if e["name"] == "mine"]
    assert mine and mine[0]["ranked"] and "| mine |" in markdown(board)


def test_an_episode_whose_worker_dies_is_no_row_and_a_resume_runs_it(tmp_path):
    (tmp_path / "dying.py").write_text(
        "import os\nfrom agents import SMCSPO\n\n\ndef make(env):\n"
        "    if env.unwrapped.options.encoder_noise > 0 and not os.path.exists('died'):\n"
        "        open('died', 'w').close()\n"
        "        os._exit(3)  # the worker dies, once, in a noise cell\n"
        "    return SMCSPO.from_env(env)\n"
    )
    out = tmp_path / "dying-entry"
    args = ["run", "dying:make", "--quick", "--workers", "1", "--quiet", "--out", str(out)]
    proc = _cli(args, tmp_path, extra_path=tmp_path)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1 and "not run (rerun to resume)" in err
    manifest, rows = read_entry(out)
    assert not manifest["complete"] and len(rows) == manifest["episodes_planned"] - 1
    assert all(r["failure"] is None for r in rows)  # the lost episode is no failed row
    again = _cli(args, tmp_path, extra_path=tmp_path)
    _, err = again.communicate(timeout=300)
    assert again.returncode == 0, err
    assert read_entry(out)[0]["complete"]
