"""The one registry of agent names (smcspo_gym.agent_names) and the CLIs that read it (issue 19,
items 13 and 23): every help text lists every name, ``smcspo-train --base`` accepts what makes a
base and says why it refuses the rest, a factory asking for the tachometer gets it in the eval as
in the sweep, and ``residual:`` / ``rl:`` each refuse the other's model.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

import smcspo_gym.rl.policies  # noqa: F401 - registers the residual:/rl: loaders
from smcspo_gym import agent_names
from smcspo_gym.agent_names import AGENT_NAMES, agent_names_markdown, base_names, lookup
from smcspo_gym.evaluation.records import Condition, Run
from smcspo_gym.evaluation.run import Runner, build_agent, evaluate, parse_agent

#: The names the issue found missing from smcspo-sweep --help.
MISSING_FROM_SWEEP_HELP = ("adrc", "smcspo-ff", "LAW:OBSERVER")


def _help(module: str) -> str:
    import importlib

    parser = importlib.import_module(f"smcspo_gym.cli.{module}").build_parser()
    return " ".join(parser.format_help().split())  # argparse wraps lines


@pytest.mark.parametrize("cli", ["evaluate", "sweep"])
def test_every_agent_cli_help_lists_every_registered_name(cli: str) -> None:
    text = _help(cli)
    for name in (*MISSING_FROM_SWEEP_HELP, *(e.name for e in AGENT_NAMES)):
        assert name in text, (cli, name)


def test_train_base_help_lists_the_bases_and_the_refused_names() -> None:
    text = _help("train")
    assert {"smcspo", "smcspo-so", "smcspo-ff", "smc", "ctm", "adrc"} <= set(base_names())
    for name in base_names():
        assert name in text
    assert "Not a base: smcspo-ff-oracle, residual:PATH, rl:PATH" in text


def test_the_markdown_table_has_one_row_per_name_and_the_needs() -> None:
    rows = agent_names_markdown().strip().splitlines()
    assert len(rows) == 2 + len(AGENT_NAMES)
    by_name = {r.split("|")[1].strip(" `"): r for r in rows[2:]}
    assert set(by_name) == {e.name for e in AGENT_NAMES}
    cells = [c.strip() for c in by_name["smc"].split("|")]
    assert cells[3] == "yes"  # the tachometer, eq. (53)
    assert by_name["smcspo-ff"].split("|")[4].strip() == "yes"  # a calibration episode
    assert by_name["rl:PATH"].split("|")[5].strip() == "yes"  # loads a file
    assert "velocity_sensor" in by_name["MODULE:FACTORY"]


def test_each_name_parses_to_its_entry() -> None:
    assert lookup("smcspo")[0].name == "smcspo"
    assert lookup("smc:eso") == (lookup("ctm:dob")[0], "smc:eso")
    assert lookup("adrc")[0].kind == "observer"
    assert lookup("tests.byo_agents:plain_ctm")[0].name == "MODULE:FACTORY"
    with pytest.raises(ValueError, match="agents are: smcspo, smcspo-so, smc, ctm, LAW:OBSERVER"):
        lookup("pid")


# ---------------------------------------------------------------------------- smcspo-train --base
def _train(argv: list[str]) -> tuple[int, str]:
    from smcspo_gym.cli.train import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


def test_smcspo_so_is_a_base_and_is_built_on_the_sliding_observer() -> None:
    import gymnasium as gym

    from smcspo_gym.rl.bases import build_base, check_base
    from smcspo_gym.rl.config import TrainConfig

    assert check_base("smcspo-so") == "smcspo-so"
    assert TrainConfig(base="smcspo-so").base == "smcspo-so"
    env = gym.make("SCARA-v0")
    try:
        base = build_base("smcspo-so", env)
        # the sliding observer of eq. (15), as smcspo-eval's smcspo-so (not its SPO subclass)
        assert type(base.observer).__name__ == "SlidingObserver"
    finally:
        env.close()


@pytest.mark.parametrize(
    ("base", "why"),
    [
        ("smcspo-ff-oracle", "an oracle reads the plant's true friction levels"),
        ("residual:runs/x/model.zip", "a trained policy is not a base"),
        ("rl:runs/x", "a trained policy is not a base"),
    ],
)
def test_a_base_that_makes_no_sense_is_refused_saying_why(
    tmp_path: Path, base: str, why: str
) -> None:
    out = tmp_path / "run"
    code, err = _train(["--base", base, "--out", str(out), "--timesteps", "10", "--quiet"])
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert f"base {base!r} cannot carry a residual" in err and why in err
    assert not out.exists()
    assert why in (agent_names.base_refusal(base) if ":" not in base else why)


# ---------------------------------------------------------------------------- the tachometer
FACTORY = "tests.byo_agents:smc_on_tachometer"


def test_a_factory_asking_for_the_tachometer_gets_it_in_the_eval_as_in_the_sweep() -> None:
    from smcspo_gym.sweep.agent_specs import resolve_agent

    spec = parse_agent(FACTORY)
    assert spec.needs_velocity and resolve_agent(FACTORY).velocity_sensor
    condition = Condition.of("SCARA-v0", {"episode_seconds": 0.2})
    env, _ = build_agent(Run(condition, spec, None))
    try:
        assert env.unwrapped.velocity_sensor
    finally:
        env.close()
    runner = Runner([0], 0.0)
    try:
        env, _ = runner.prepare(Run(condition, spec, None))
        assert env.unwrapped.velocity_sensor
        assert runner.sensing(Run(condition, spec, None)) == "ideal position+tachometer"
    finally:
        runner.close()


def test_smc_as_a_tachometer_factory_tracks_exactly_as_the_built_in_smc() -> None:
    """The factory builds SMC on nominal 'paper' and asks for the tachometer: the same plant,
    sensing and law as the built-in ``smc``, so the same RMS errors to the last bit."""
    result = evaluate(
        ["SCARA-v0"],
        ["smc", FACTORY],
        options={"episode_seconds": 0.5},
        nominals=["paper"],
        window_start=0.1,
        claims=False,
    )
    (table,) = result.tables
    by_label = {run.agent.label: result.runner.summaries[run] for run in table.runs}
    builtin, factory = by_label["smc"], by_label[FACTORY]
    assert factory.rms_error.tolist() == builtin.rms_error.tolist()
    assert factory.rms_error.max() > 0


# ---------------------------------------------------------------------------- residual: vs rl:
def _fake_run(folder: Path, residual: dict | None) -> Path:
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"not read by the check")
    config = {"algo": "sac", "residual": residual, "residual_policy": residual is not None}
    (folder / "config.json").write_text(json.dumps(config))
    return folder / "model.zip"


def test_residual_refuses_a_pure_rl_model_and_rl_a_residual_one(tmp_path: Path) -> None:
    pure = _fake_run(tmp_path / "pure", None)
    residual = _fake_run(tmp_path / "res", {"base": "smcspo-ff", "scale": [1.0]})
    with pytest.raises(ValueError, match=r"is a pure-RL policy .*residual: null.*name it rl:"):
        parse_agent(f"residual:{pure}")
    with pytest.raises(ValueError, match=r"is a residual policy on the base smcspo-ff.*name it"):
        parse_agent(f"rl:{residual}")
    with pytest.raises(ValueError, match="residual policy"):
        parse_agent(f"rl:{residual.parent}")  # the run folder too
    assert parse_agent(f"rl:{pure}").label == f"rl:{pure}"
    assert parse_agent(f"residual:{residual}").label == f"residual:{residual}"


def test_smcspo_eval_refuses_the_mislabelled_model_in_one_line(tmp_path: Path) -> None:
    from smcspo_gym.cli.evaluate import main

    pure = _fake_run(tmp_path / "pure", None)
    out = tmp_path / "results"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["--agents", f"residual:{pure}", "--quiet", "--out", str(out)])
    assert code == 2
    assert len(err.getvalue().strip().splitlines()) == 1 and "name it rl:" in err.getvalue()
    assert not out.exists()


def test_the_sweep_refuses_the_mislabelled_model_before_any_cell(tmp_path: Path) -> None:
    from smcspo_gym.cli.sweep import main

    residual = _fake_run(tmp_path / "res", {"base": "smcspo"})
    out = tmp_path / "sweep"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["--env", "SCARA-v0", "--agents", f"rl:{residual}", "--out", str(out)])
    assert code == 2 and "name it residual:" in err.getvalue()
    assert not (out / "episodes.csv").exists()


def test_a_trained_name_without_a_registered_loader_says_what_to_import(monkeypatch) -> None:
    monkeypatch.setattr(agent_names, "_LOADERS", {})
    with pytest.raises(ValueError, match="import smcspo_gym.rl.policies"):
        agent_names.loader("residual")


def test_a_trained_spec_carries_its_loader_into_a_fresh_process(tmp_path: Path) -> None:
    """A spawned worker (a pool of smcspo-eval, a Ray task) that unpickles a trained spec gets
    its loader's module imported by the unpickling: no registration is needed there first."""
    import pickle
    import subprocess
    import sys

    pure = _fake_run(tmp_path / "pure", None)
    spec = parse_agent(f"rl:{pure}")
    assert pickle.loads(pickle.dumps(spec)) == spec
    code = (
        "import pickle, sys\n"
        "from smcspo_gym import agent_names\n"
        "spec = pickle.loads(sys.stdin.buffer.read())\n"
        "assert type(spec.loader).__module__ == 'smcspo_gym.rl.policies'\n"
        "assert set(agent_names._LOADERS) == {'residual', 'rl'}\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], input=pickle.dumps(spec), capture_output=True, check=False
    )
    assert done.returncode == 0 and done.stdout.strip() == b"ok", done.stderr.decode()
