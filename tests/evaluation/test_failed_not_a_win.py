"""Issue 25 item 4: an episode that ended early has no ratio and is never the ratios' baseline."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from smcspo_gym.episodes import Summary, Trace
from smcspo_gym.evaluation.records import AgentSpec, Condition, Evaluation, Run, Table
from smcspo_gym.evaluation.report import markdown_tables, to_csv, to_json

FAILURE = "joint7 speed -2.626 rad/s exceeds the velocity limit 2.61 rad/s"


def _summary(error: float, failures: tuple[str, ...] = ()) -> Summary:
    one = np.array([error, error])
    return Summary(one, one, one, one, one, error, None, 10, failures, 1.0, 0.5)


def _trace(failure: str | None) -> Trace:
    z = np.zeros((3, 2))
    t = np.arange(3) * 0.01
    return Trace(t, z, z, z, z, z, z, None, None, None, 0, failure)


@dataclass
class _Runner:
    traces: dict = field(default_factory=dict)
    summaries: dict = field(default_factory=dict)

    def sensing(self, run: Run) -> str:
        return "encoder"


def _evaluation(smcspo_fails: bool, smc_fails: bool) -> Evaluation:
    condition = Condition.of("SCARA-v0")
    runner = _Runner()
    runs = []
    for kind, error, fails in (("smcspo", 1.0, smcspo_fails), ("smc", 0.5, smc_fails)):
        run = Run(condition, AgentSpec(kind), "paper")
        failures = (FAILURE,) if fails else ()
        runner.summaries[run] = _summary(error, failures)
        runner.traces[run] = [_trace(FAILURE if fails else None)]
        runs.append(run)
    info = {"joint_names": ["a", "b"], "episode_seconds": 8.0, "control_hz": 100.0}
    return Evaluation(
        [Table(condition, "paper", runs)], [], runner, {"SCARA-v0": info}, [0], 1.0, []
    )


def _ratio_cells(text: str) -> dict[str, str]:
    """The error-ratio cell (the last) of each agent's row of the Markdown table."""
    rows = [line.split("|") for line in text.splitlines() if line.startswith("| smc")]
    return {cells[1].strip(): cells[-2].strip() for cells in rows}


def test_a_failed_reference_is_never_the_baseline_of_the_ratios():
    ev = _evaluation(smcspo_fails=True, smc_fails=False)
    table = ev.tables[0]
    assert all(ev.ratio(run, table) is None for run in table.runs)
    agents = to_json(ev)["envs"]["SCARA-v0"]["agents"]
    assert agents["smcspo"]["ratio_vs_smcspo"] is None
    assert agents["smc"]["ratio_vs_smcspo"] is None
    assert "ended early" in agents["smc"]["ratio_note"]
    text = markdown_tables(ev)
    assert _ratio_cells(text) == {"smcspo": f"failed: {FAILURE}", "smc": "-"}
    assert "no ratio: smcspo ended early" in text


def test_a_failed_episode_has_no_ratio_but_failed_with_its_reason():
    ev = _evaluation(smcspo_fails=False, smc_fails=True)
    table = ev.tables[0]
    smcspo, smc = table.runs
    assert ev.ratio(smcspo, table) == 1.0
    assert ev.ratio(smc, table) is None
    assert _ratio_cells(markdown_tables(ev)) == {"smcspo": "1.00", "smc": f"failed: {FAILURE}"}
    csv_rows = [line for line in to_csv(ev).splitlines() if ",smc," in line]
    assert csv_rows and all(",failed," in line for line in csv_rows)


def test_a_table_without_failures_keeps_its_ratios():
    ev = _evaluation(smcspo_fails=False, smc_fails=False)
    table = ev.tables[0]
    assert [ev.ratio(r, table) for r in table.runs] == [1.0, 0.5]
    assert not math.isnan(to_json(ev)["envs"]["SCARA-v0"]["agents"]["smc"]["ratio_vs_smcspo"])


def _metrics(error: float, completed: bool) -> dict:
    return {
        "rms_error": error,
        "rms_torque": 2.0,
        "rms_torque_step": 0.1,
        "completed": completed,
        "failures": [] if completed else [FAILURE],
    }


def test_smcspo_train_shows_no_error_change_for_a_residual_that_ended_early():
    from smcspo_gym.rl.evaluate import summary_table

    evaluation = {
        "sets": {"paper": {"smcspo": _metrics(1e-3, True), "residual": _metrics(0.44e-3, False)}}
    }
    line = next(x for x in summary_table(evaluation).splitlines() if "residual" in x)
    assert "%" not in line and "-56" not in line
    assert "failed" in line and FAILURE in line


def test_smcspo_train_measures_nothing_against_an_smcspo_that_ended_early():
    from smcspo_gym.rl.evaluate import summary_table

    evaluation = {
        "sets": {"paper": {"smcspo": _metrics(1e-3, False), "residual": _metrics(0.44e-3, True)}}
    }
    line = next(x for x in summary_table(evaluation).splitlines() if "residual" in x)
    assert "%" not in line and "no ratio: smcspo ended early" in line
