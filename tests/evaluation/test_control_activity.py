"""Control activity (RMS torque change per step) in every evaluation's output (issue 21).

Every output reads :class:`smcspo_gym.episodes.Summary` (the one definition, tested by hand in
``test_episodes.py``); these tests check that each output has it, equal to the definition applied
to the same episodes.
"""

from __future__ import annotations

import csv
import io
import math

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym  # noqa: F401 - registers the envs
from agents import SMCSPO
from smcspo_gym import evaluation
from smcspo_gym.episodes import norm_rms, run_episode, summarise, torque_steps
from smcspo_gym.evaluation import report

SHORT = {"episode_seconds": 0.1}


def test_results_json_and_csv_carry_the_control_activity() -> None:
    ev = evaluation.evaluate(
        ["PUMA560-v0"], ["smcspo", "ctm"], options=SHORT, window_start=0.05, claims=False
    )
    doc = report.to_json(ev)
    rows = list(csv.DictReader(io.StringIO(report.to_csv(ev))))
    assert doc["units"]["rms_torque_step"].startswith("N*m")
    for agent in ("smcspo", "ctm"):
        run = ev.find("PUMA560-v0", agent)
        assert run is not None
        trace = ev.traces(run)[0]
        mask = trace.time >= 0.05 - 1e-9
        steps = torque_steps(trace.torque)[mask]
        entry = doc["envs"]["PUMA560-v0"]["agents"][agent]
        assert entry["torque_step_norm_rms"] == norm_rms(steps) > 0
        mine = [r for r in rows if r["agent"] == agent]
        for j, name in enumerate(("joint1", "joint2", "joint3")):
            expected = math.sqrt(np.mean(steps[:, j] ** 2))
            assert entry["joints"][name]["rms_torque_step"] == pytest.approx(expected, rel=1e-14)
            row = next(r for r in mine if r["joint"] == name)
            assert float(row["rms_torque_step_Nm"]) == pytest.approx(expected, rel=1e-6)
            assert float(row["torque_step_norm_rms_Nm"]) == pytest.approx(norm_rms(steps), rel=1e-6)


def test_rl_evaluation_reports_the_control_activity_and_pools_it_by_steps() -> None:
    pytest.importorskip("stable_baselines3")
    from smcspo_gym.rl import evaluate as rl_evaluation

    start = rl_evaluation.start_pose("PUMA560-v0", SHORT)
    ref = rl_evaluation.robot_reference("PUMA560-v0", 3)
    m = rl_evaluation.policy_metrics("PUMA560-v0", dict(SHORT), ref, start, 0)
    env = gym.make("PUMA560-v0", **SHORT)
    try:
        s = summarise([run_episode(env, SMCSPO.from_env(env), 0)], 0.0, samples="after")
    finally:
        env.close()
    assert m["rms_torque_step"] == s.torque_step_norm_rms > 0
    assert m["rms_torque_step_per_joint"] == s.rms_torque_step.tolist()
    # Pooled over references by step count: sqrt((n1 a^2 + n2 b^2) / (n1 + n2)).
    other = dict(m, steps=3 * m["steps"], rms_torque_step=2.0, rms_torque_step_per_joint=[1, 2, 3])
    pooled = rl_evaluation._pooled([m, other])
    a = m["rms_torque_step"]
    assert pooled["rms_torque_step"] == pytest.approx(math.sqrt((a**2 + 3 * 4.0) / 4), rel=1e-14)
    for j, v in enumerate((1, 2, 3)):
        b = m["rms_torque_step_per_joint"][j]
        assert pooled["rms_torque_step_per_joint"][j] == pytest.approx(
            math.sqrt((b**2 + 3 * v**2) / 4), rel=1e-14
        )
