"""The torque-change penalty sized from the classical front (issue 27), on synthetic entries."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from test_learned_section import _entry

from smcspo_gym.benchmark.front_penalty import arm_points, front_penalty, penalty_weight

ARM = "PUMA560-v0"


def _reward(error: float, activity: float, weight: float, scale: float, shape: str) -> float:
    """The episode-mean training reward with error ``error`` and activity ``activity``."""
    x = (error / scale) ** 2
    tracking = -x if shape == "quadratic" else -math.log1p(x)
    return tracking - weight * activity**2


@pytest.mark.parametrize("shape", ["quadratic", "log"])
def test_the_weight_makes_the_reward_stationary_along_the_front(shape: str) -> None:
    """Along E(A) = E0 exp(k (A - A0)), the reward at the sized weight has dR/dA = 0 at A0."""
    e0, a0, k, scale = 0.0068, 0.00225, -448.0, 0.03
    w = penalty_weight(e0, a0, k, scale, shape)
    h = 1e-7

    def along(a: float, weight: float) -> float:
        return _reward(e0 * math.exp(k * (a - a0)), a, weight, scale, shape)

    slope = (along(a0 + h, w) - along(a0 - h, w)) / (2 * h)
    assert abs(slope) < 1e-6 * abs(along(a0, w))
    # a lighter weight rewards buying activity there, a heavier one penalises it
    assert (along(a0 + h, w / 2) - along(a0 - h, w / 2)) > 0
    assert (along(a0 + h, 2 * w) - along(a0 - h, 2 * w)) < 0


def test_the_weight_of_the_quadratic_reward_in_closed_form() -> None:
    assert penalty_weight(0.03, 0.01, -50.0, 0.03) == pytest.approx(1.0 * 50.0 / 0.01)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.01, 0.0, -1.0, 0.03), "must be > 0"),
        ((0.01, 0.01, 0.0, 0.03), "must be < 0"),
        ((0.01, 0.01, 3.0, 0.03), "must be < 0"),
        ((0.01, 0.01, -1.0, -0.03), "must be > 0"),
    ],
)
def test_bad_points_are_refused_by_name(args: tuple, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        penalty_weight(*args)
    with pytest.raises(ValueError, match="reward_shape"):
        penalty_weight(0.01, 0.01, -1.0, 0.03, "cubic")


@pytest.fixture
def folders(tmp_path: Path) -> list[Path]:
    return [
        _entry(tmp_path, "pd-fd", "pd-fd", (1.0, 1.0), 0.001),
        _entry(tmp_path, "smcspo", "smcspo", (0.1, 0.1), 0.01),
        # more activity than smcspo and worse: dominated, never the front's next point
        _entry(tmp_path, "dominated", "smc:so", (0.2, 0.2), 0.015),
        _entry(tmp_path, "smc-dob", "smc:dob", (0.05, 0.05), 0.02),
        _entry(tmp_path, "loud", "smc:tde", (0.02, 0.02), 0.05),
        # learned entries are not classical points
        _entry(tmp_path, "res", "residual:x", (0.001, 0.001), 0.011, kind="residual"),
    ]


def test_arm_points_are_the_classical_entries_medians_on_the_arm(folders: list[Path]) -> None:
    points = arm_points(folders, ARM)
    assert set(points) == {"pd-fd", "smcspo", "dominated", "smc-dob", "loud"}
    assert points["smc-dob"]["error"] == 0.05 and points["smc-dob"]["activity"] == 0.02
    assert points["smcspo"]["iqm"] == pytest.approx(100.0)
    with pytest.raises(ValueError, match="no scored cell of 'Panda-v0'"):
        arm_points(folders, "Panda-v0")


def test_the_front_penalty_is_the_secant_to_the_next_front_entry(folders: list[Path]) -> None:
    made = front_penalty(folders, ARM)
    assert made["next"] == "smc-dob"  # not "dominated", which is off the front
    slope = math.log(0.05 / 0.1) / (0.02 - 0.01)
    assert made["dlog_error_dactivity"] == pytest.approx(slope, rel=1e-12)
    assert made["weight"] == pytest.approx((0.1 / 0.03) ** 2 * -slope / 0.01, rel=1e-12)
    assert front_penalty(folders, ARM, at="smc-dob")["next"] == "loud"
    with pytest.raises(ValueError, match="no front entry"):
        front_penalty(folders, ARM, at="loud")
    with pytest.raises(ValueError, match="'res' is not a classical entry"):
        front_penalty(folders, ARM, at="res")
