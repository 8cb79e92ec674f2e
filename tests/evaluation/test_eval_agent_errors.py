"""An agent that fails mid-evaluation (issue 19, item 6): named, and the finished rows kept.

``smcspo-eval`` stopped with "action for joint1 (index 0) is nan", which named neither the
agent nor the env, and wrote nothing of the agents that had finished. Now the failed agent is
named with its env and seed, the other agents' results are written (with an ``errors`` list in
results.json, as the sweep keeps a failed row), and the exit status is 1.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from smcspo_gym.cli.evaluate import main

TESTS = Path(__file__).parents[1]


@pytest.mark.parametrize(
    ("factory", "message"),
    [("nan_torques", r"is nan"), ("wrong_shape", r"shape|joint|action")],
)
def test_a_failing_factory_is_named_and_the_finished_agents_are_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch, factory: str, message: str
) -> None:
    monkeypatch.syspath_prepend(str(TESTS))
    spec = f"byo_agents:{factory}"
    out = tmp_path / "results"
    argv = ["--env", "SCARA-v0", "--agents", "smcspo", spec, "smc", "--out", str(out)]
    argv += ["--set", "episode_seconds=0.2", "--window-start", "0", "--no-claims"]
    code = main([*argv, "--no-figures", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 1, err
    assert err.startswith("smcspo-eval: error:") and "\n" not in err, err
    assert spec in err and "SCARA-v0" in err and "seed 0" in err
    doc = json.loads((out / "results.json").read_text())
    agents = {a["agent"] for a in doc["envs"]["SCARA-v0"]["agents"].values()}
    assert agents == {"smcspo", "smc"}  # the finished ones, before and after the failure
    (error,) = doc["errors"]
    assert error["agent"] == spec and error["env"] == "SCARA-v0" and error["seed"] == 0
    import re

    assert re.search(message, error["error"]), error["error"]
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 2  # two agents, two joints
