"""``smcspo-eval`` on two workers gives the numbers of one worker, bit for bit.

A short evaluation with the claims (their extra runs and the eq. (47) sweep), two seeds, both
envs and an agent that calibrates (``smcspo-ff``): every trace, every summary and every eq. (47)
point must be equal (``==``, no tolerance) whether the episodes ran here or in two spawned
workers. The speed is measured in ``smcspo-bench --eval`` (not here: timings are noise).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from smcspo_gym.evaluation.pool import Pool, available_cores
from smcspo_gym.evaluation.report import write_results
from smcspo_gym.evaluation.run import evaluate

KWARGS = dict(
    env_ids=["SCARA-v0", "PUMA560-v0"],
    agents=["smcspo", "smc", "smcspo-ff"],
    options={"episode_seconds": 3.0},  # smcspo-ff calibrates on a reversal of every joint
    seeds=[0, 1],
    window_start=0.5,
    claims=True,
)


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.slow  # two short evaluations with the claims: 2-10 min on a shared 2-core machine
def test_two_workers_give_the_numbers_of_one_bit_for_bit(tmp_path, capsys) -> None:
    one = evaluate(**KWARGS, workers=1)
    two = evaluate(**KWARGS, workers=2, progress=True)
    err = capsys.readouterr().err
    # progress there too: one bar, the runs' episodes and the sweep's in one submission
    assert "smcspo-eval episodes and eq. (47) sweep" in err
    assert list(one.runner.traces) == list(two.runner.traces)
    for run, traces in one.runner.traces.items():
        for a, b in zip(traces, two.runner.traces[run], strict=True):
            for name in ("time", "q", "qd", "q_ref", "torque", "perturbation", "qd_hat"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
            assert (a.seed, a.failure) == (b.seed, b.failure)
    points_one, points_two = one.sweeps["eq47"], two.sweeps["eq47"]
    assert len(points_one) == len(points_two) == 24
    for p, q in zip(points_one, points_two, strict=True):
        assert all(_same(x, y) for x, y in zip(vars(p).values(), vars(q).values(), strict=True))
    write_results(one, tmp_path / "one", {})
    write_results(two, tmp_path / "two", {})
    a = json.loads((tmp_path / "one" / "results.json").read_text())
    b = json.loads((tmp_path / "two" / "results.json").read_text())
    assert a == b


def test_a_pool_keeps_the_order_of_its_tasks_and_refuses_no_workers() -> None:
    with Pool(2) as pool:
        assert pool.map(math.sqrt, [16.0, 9.0, 4.0, 1.0]) == [4.0, 3.0, 2.0, 1.0]
    assert Pool(1).map(abs, [-2, 3]) == [2, 3]
    assert available_cores() >= 1 and Pool().workers == available_cores()
    with pytest.raises(ValueError, match="workers must be >= 1"):
        Pool(0)


def _double(x: int) -> int:
    return 2 * x


class _RecordingPool:
    """A pool of "two workers" that runs nothing: it records the tasks it is given in order."""

    workers = 2

    def __init__(self) -> None:
        self.tasks: list = []
        self.desc = ""

    def map(self, fn, tasks, desc=""):
        from smcspo_gym.evaluation.run import run_one_episode

        self.tasks, self.desc = list(tasks), desc
        return [
            RuntimeError("not run") if task_fn is run_one_episode else fn((task_fn, arg))
            for task_fn, arg in self.tasks
        ]


def test_the_sweep_shares_the_runs_batch_early_points_first_results_in_their_order() -> None:
    from smcspo_gym.evaluation.records import AgentSpec, Condition, Run
    from smcspo_gym.evaluation.run import Runner, run_one_episode

    runner = Runner([0, 1], 1.0)
    run = Run(Condition.of("SCARA-v0", {"episode_seconds": 0.01}), AgentSpec("smcspo"), "paper")
    pool = _RecordingPool()
    also = [(_double, 1, False), (_double, 2, True), (_double, 3, False), (_double, 4, True)]
    try:
        points = runner.execute([run], pool=pool, also=also)
    finally:
        runner.close()
    kinds = [(fn.__name__, arg if fn is _double else arg[1]) for fn, arg in pool.tasks]
    assert kinds == [
        ("_double", 2),
        ("_double", 4),
        (run_one_episode.__name__, 0),
        (run_one_episode.__name__, 1),
        ("_double", 1),
        ("_double", 3),
    ]
    assert points == [2, 4, 6, 8]  # in the order of `also`, not of the batch
    assert "eq. (47)" in pool.desc and run in runner.errors  # the episodes' results filed too
