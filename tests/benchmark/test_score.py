"""The benchmark's score and statistics against hand-computed cases and direct numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smcspo_gym.benchmark.score import (
    anchor_scale,
    episode_score,
    iqm,
    pareto_front,
    probability_of_improvement,
    stratified_bootstrap,
)
from smcspo_gym.benchmark.track_v1 import TRACK_V1

E_LOW, E_REF = 0.04, 0.004  # a decade apart: log(e_low / e_ref) = log(10)


def test_the_anchors_score_0_and_100_and_a_decade_better_scores_200():
    assert episode_score(E_LOW, E_LOW, E_REF, False) == 0.0
    assert episode_score(E_REF, E_LOW, E_REF, False) == pytest.approx(100.0, abs=1e-12)
    assert episode_score(E_REF / 10, E_LOW, E_REF, False) == pytest.approx(200.0, abs=1e-12)
    # half-way on the log scale: e = sqrt(e_low e_ref)
    assert episode_score(math.sqrt(E_LOW * E_REF), E_LOW, E_REF, False) == pytest.approx(50.0)
    # a decade worse than pd-fd: -100, the floor itself
    assert episode_score(E_LOW * 10, E_LOW, E_REF, False) == pytest.approx(-100.0)


def test_the_score_falls_as_the_error_grows():
    errors = np.geomspace(E_REF / 30, E_LOW * 5, 40)
    scores = [episode_score(float(e), E_LOW, E_REF, False) for e in errors]
    assert all(a > b for a, b in zip(scores, scores[1:]))


def test_a_failed_episode_scores_as_e_low_or_worse_and_the_floor_bounds_it():
    # a failed episode with a good error still scores at most 0 (as e_low)
    assert episode_score(E_REF, E_LOW, E_REF, True) == 0.0
    # ... and its own score if that is worse
    worse = episode_score(E_LOW * 2, E_LOW, E_REF, False)
    assert worse < 0 and episode_score(E_LOW * 2, E_LOW, E_REF, True) == worse
    # no error measured (the agent raised) or a non-finite one: the floor
    assert episode_score(None, E_LOW, E_REF, True) == -100.0
    assert episode_score(math.inf, E_LOW, E_REF, True) == -100.0
    assert episode_score(E_LOW * 1e6, E_LOW, E_REF, True, floor=-100.0) == -100.0
    with pytest.raises(ValueError, match="positive"):
        episode_score(0.0, E_LOW, E_REF, False)


def test_no_scale_is_refused_and_degenerate_cells_are_found():
    with pytest.raises(ValueError, match="e_ref < e_low"):
        episode_score(0.01, 0.004, 0.04, False)
    assert anchor_scale([0.04, 0.02], [0.004, 0.006]) == (pytest.approx(0.03), pytest.approx(0.005))
    assert anchor_scale([0.003], [0.004]) is None  # pd-fd as good as SMCSPO
    assert anchor_scale([0.04, None], [0.004]) is None  # an anchor episode failed


def test_anchors_closer_than_the_protocols_ratio_give_no_scale() -> None:
    # e_low / e_ref = 1.08 (as PUMA560-v0's fourier cells): every score there would be
    # stretched 13x against a cell with anchors e apart; track-v1 asks for 1.5.
    assert TRACK_V1.min_anchor_ratio == 1.5
    assert anchor_scale([0.0108], [0.0100], TRACK_V1.min_anchor_ratio) is None
    assert anchor_scale([0.0149], [0.0100], 1.5) is None
    assert anchor_scale([0.0150], [0.0100], 1.5) == (0.0150, 0.0100)
    assert anchor_scale([0.0108], [0.0100]) == (0.0108, 0.0100)  # no ratio asked: a scale


def test_iqm_is_the_mean_of_the_middle_half():
    x = np.array([9.0, 1.0, 7.0, 3.0, 100.0, -50.0, 5.0, 4.0])
    middle = np.sort(x)[2:6]  # 8 values: drop 2 at each end
    assert iqm(x) == pytest.approx(middle.mean(), abs=1e-12)


def test_the_stratified_bootstrap_equals_a_direct_numpy_computation():
    strata = [[1.0, 2.0, 3.0], [10.0, 20.0], [5.0, 6.0, 7.0, 8.0]]
    point, low, high = stratified_bootstrap(strata, iqm, samples=300, seed=7)
    rng = np.random.default_rng(7)
    values = []
    for _ in range(300):
        draw = [np.asarray(s)[rng.integers(0, len(s), size=len(s))] for s in strata]
        pooled = np.sort(np.concatenate(draw))
        k = int(0.25 * len(pooled))  # scipy's trim_mean cuts int(0.25 n) at each end
        values.append(pooled[k : len(pooled) - k].mean())
    assert point == pytest.approx(iqm(np.concatenate([np.asarray(s) for s in strata])))
    assert (low, high) == pytest.approx(tuple(np.percentile(values, [2.5, 97.5])), abs=1e-12)
    # seeded: the same interval again, bit for bit
    assert stratified_bootstrap(strata, iqm, samples=300, seed=7) == (point, low, high)


def test_the_interval_covers_a_known_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    covered, trials = 0, 200
    for trial in range(trials):
        strata = [rng.normal(50.0, 10.0, size=10) for _ in range(4)]
        _, low, high = stratified_bootstrap(strata, np.mean, samples=400, seed=trial)
        covered += low <= 50.0 <= high
    assert 0.88 <= covered / trials <= 0.99  # nominal 0.95; the percentile interval runs narrow


def test_probability_of_improvement_against_the_mann_whitney_count():
    x = [[1.0, 3.0], [5.0]]
    y = [[2.0, 2.0], [5.0, 4.0]]
    # cell 1: x > y in 2 of 4 pairs (3 > 2 twice) -> 0.5; cell 2: 5 > 4, 5 == 5 -> (1 + 0.5) / 2
    point, low, high = probability_of_improvement(x, y, samples=200, seed=3)
    assert point == pytest.approx((0.5 + 0.75) / 2)
    assert 0.0 <= low <= point <= high <= 1.0
    same = [[1.0, 2.0, 3.0]]
    assert probability_of_improvement(same, same, samples=10)[0] == pytest.approx(0.5)


def test_the_pareto_front_keeps_the_entries_no_other_beats_on_both():
    points = {"a": (100.0, 1.0), "b": (120.0, 2.0), "c": (90.0, 3.0), "d": (120.0, 1.5)}
    assert pareto_front(points) == {"a", "d"}
