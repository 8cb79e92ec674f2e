"""Issue 25 item 15: the metrics are one table, and one name is one quantity in every file."""

from __future__ import annotations

import csv
import io

import gymnasium as gym
import numpy as np
import pytest

from agents import SMCSPO
from smcspo_gym.episodes import METRICS, metric, run_episode, summarise
from smcspo_gym.evaluation import evaluate
from smcspo_gym.evaluation.report import to_csv, to_json

SHORT = {"episode_seconds": 0.2}
PER_JOINT = [m.name for m in METRICS if m.per_joint]
NORMS = [m.name for m in METRICS if not m.per_joint]


@pytest.fixture(scope="module")
def short_eval():
    return evaluate(
        ["SCARA-v0"], ["smcspo", "smc"], options=SHORT, seeds=[0], window_start=0.0, claims=False
    )


def test_summary_gives_every_metric_of_the_table_under_its_name():
    env = gym.make("SCARA-v0", **SHORT)
    try:
        s = summarise([run_episode(env, SMCSPO.from_env(env), 0)], 0.0)
    finally:
        env.close()
    assert list(s.norms()) == NORMS and list(s.per_joint()) == PER_JOINT
    assert s.norms()["torque_step_norm_rms"] == s.torque_step_norm_rms
    assert s.per_joint()["rms_torque_step"] == s.rms_torque_step.tolist()
    joints = s.joints(["a", "b"])
    assert joints["b"]["rms_torque_step"] == s.rms_torque_step[1]
    columns = s.columns(["rms_error", "error_norm_rms"])
    assert columns == {
        "rms_error_j1": s.rms_error[0],
        "rms_error_j2": s.rms_error[1],
        "error_norm_rms": s.error_norm_rms,
    }
    with pytest.raises(ValueError, match="unknown metric 'rms_jerk'"):
        metric("rms_jerk")


def test_results_json_and_csv_take_their_metric_keys_from_the_table(short_eval):
    doc = to_json(short_eval)
    assert set(doc["units"]) == {m.name for m in METRICS}
    agent = doc["envs"]["SCARA-v0"]["agents"]["smc"]
    assert set(NORMS) <= set(agent)
    for values in agent["joints"].values():
        assert list(values) == PER_JOINT
    header = next(csv.reader(io.StringIO(to_csv(short_eval))))
    assert {m.column for m in METRICS} <= set(header)
    assert metric("rms_torque_step").column == "rms_torque_step_Nm"


def test_the_sweep_and_the_frontier_name_their_metrics_from_the_table():
    from smcspo_gym.evaluation.frontier.catalogue import ROW_METRICS
    from smcspo_gym.sweep.cells import METRICS as SWEEP

    for column, field, each in SWEEP:
        assert column == field and metric(field).per_joint is each
    assert all(metric(name) for name in ROW_METRICS)


def test_evaluation_json_writes_the_norms_under_their_one_names_and_keeps_the_old_keys():
    from smcspo_gym.rl import evaluate as rl

    options = dict(SHORT)
    start = rl.start_pose("PUMA560-v0", options)
    ref = rl.robot_reference("PUMA560-v0", 3)
    m = rl.policy_metrics("PUMA560-v0", options, ref, start, 0)
    env = gym.make("PUMA560-v0", **options)
    try:
        s = summarise([run_episode(env, SMCSPO.from_env(env), 0)], 0.0, samples="after")
    finally:
        env.close()
    assert m["torque_step_norm_rms"] == s.torque_step_norm_rms == m["rms_torque_step"]
    assert m["error_norm_rms"] == s.error_norm_rms == m["rms_error"]
    assert m["torque_norm_rms"] == s.torque_norm_rms == m["rms_torque"]
    assert m["rms_torque_step_per_joint"] == s.rms_torque_step.tolist()
    pooled = rl._pooled([m, dict(m)])
    for old, new in rl.LEGACY_NORMS.items():
        assert pooled[new] == pooled[old]
    np.testing.assert_array_equal(
        pooled["rms_torque_step_per_joint"], m["rms_torque_step_per_joint"]
    )
