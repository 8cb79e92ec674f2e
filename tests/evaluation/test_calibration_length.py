"""smcspo-ff on episodes shorter than the paper's reference needs (issue 19, item 4).

The calibration episode runs the env's default length (8 s: the reference reverses every
joint at 2 s and 6 s), whatever ``episode_seconds`` the evaluated episodes have, so
``smcspo-eval`` and ``smcspo-sweep`` both run ``smcspo-ff`` on a 2 s episode, with the levels an
8 s calibration identifies.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from smcspo_gym.evaluation.calibration import identify_coulomb
from smcspo_gym.evaluation.run import evaluate
from smcspo_gym.sweep import SweepSpec
from smcspo_gym.sweep.cells import run_cell


def _levels_of_an_8_s_calibration() -> np.ndarray:
    env = gym.make("PUMA560-v0")
    try:
        return identify_coulomb(env).levels
    finally:
        env.close()


def test_smcspo_ff_on_a_2_s_episode_calibrates_on_the_default_8_s_in_eval_and_sweep() -> None:
    expected = _levels_of_an_8_s_calibration()
    ev = evaluate(
        ["PUMA560-v0"], ["smcspo-ff"], options={"episode_seconds": 2.0}, nominals=["paper"],
        claims=False,
    )  # fmt: skip
    (run,) = ev.tables[0].runs
    np.testing.assert_array_equal(ev.runner.feedforward_levels[run], expected)
    assert ev.runner.summaries[run].error_norm_rms < 5e-3  # it tracks (rad), SMCSPO-ff's level
    spec = SweepSpec.build(
        envs=["PUMA560-v0"], agents=["smcspo-ff"], grid={}, fixed={"episode_seconds": 2.0},
        seeds=[0],
    )  # fmt: skip
    (cell,) = spec.cells()
    row = run_cell(cell)
    assert row["status"] == "ok", row["error"]
    assert row["error_norm_rms"] == ev.runner.summaries[run].error_norm_rms


def test_a_calibration_that_cannot_reverse_says_how_long_its_episode_was() -> None:
    still = lambda t: (np.zeros(3), np.zeros(3), np.zeros(3))  # noqa: E731
    env = gym.make("PUMA560-v0", trajectory=still, episode_seconds=1.0)
    try:
        try:
            identify_coulomb(env)
        except ValueError as exc:
            assert "1 s calibration episode" in str(exc) and "joint 0" in str(exc)
        else:
            raise AssertionError("a reference that never moves calibrated")
    finally:
        env.close()
