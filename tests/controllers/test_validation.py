"""The one per-joint check (agents.validation.per_joint) that every layer uses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.validation import PerJointTypeError, per_joint, per_joint_array


def test_one_number_is_repeated_for_every_joint_and_a_sequence_is_kept() -> None:
    assert per_joint("gain", 2, 3) == (2.0, 2.0, 2.0)
    assert per_joint("gain", np.array([1.0, 2.0]), 2) == (1.0, 2.0)
    assert per_joint("gain", np.float32(0.5), 1) == (0.5,)
    assert per_joint("gain", np.array(4.0), 2) == (4.0, 4.0)
    assert per_joint("gain", [1, 2, 3], None) == (1.0, 2.0, 3.0)
    out = per_joint_array("gain", [1.0, -2.0], 2)
    assert out.dtype == float and out.tolist() == [1.0, -2.0]


@pytest.mark.parametrize("value", ["1.0", b"1", True, None, {"a": 1}, [1.0, "2"], [True, 1.0]])
def test_what_is_not_numbers_is_a_type_error_that_is_also_a_value_error(value: object) -> None:
    with pytest.raises(PerJointTypeError, match=r"^viscous must be a number or 2 numbers"):
        per_joint("viscous", value, 2)
    assert issubclass(PerJointTypeError, TypeError) and issubclass(PerJointTypeError, ValueError)


def test_the_wrong_count_names_the_field_and_the_count() -> None:
    with pytest.raises(ValueError, match=r"home must be a number or 3 numbers .*got 2 values"):
        per_joint("home", [0.0, 1.0], 3)
    with pytest.raises(ValueError, match="got 0 values"):
        per_joint("home", [], None)
    with pytest.raises(ValueError, match="got 4 values"):
        per_joint("home", [[0.0, 1.0], [2.0, 3.0]], 2)


@pytest.mark.parametrize(
    ("constraint", "bad", "text"),
    [
        ("finite", math.nan, "finite"),
        ("finite", math.inf, "finite"),
        ("positive", 0.0, r"positive and finite \(> 0\)"),
        ("non-negative", -1e-9, ">= 0 and finite"),
        ("non-zero", 0.0, "non-zero and finite"),
        ("positive", math.inf, r"positive and finite \(> 0\)"),
    ],
)
def test_a_value_that_breaks_the_constraint_names_the_field_the_joint_and_the_value(
    constraint: str, bad: float, text: str
) -> None:
    with pytest.raises(
        ValueError, match=rf"^lim must be {text} for every joint; joint 1 \('b'\) is"
    ):
        per_joint("lim", [1.0, bad, 1.0], 3, constraint, joints=("a", "b", "c"))
    with pytest.raises(ValueError, match=rf"joint 1 is {bad!r}"):
        per_joint("lim", [1.0, bad], 2, constraint)


def test_an_unknown_constraint_is_refused() -> None:
    with pytest.raises(ValueError, match="constraint must be one of"):
        per_joint("x", 1.0, 1, "even")
