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


def _observer_with(**kwargs: object) -> object:
    from agents import observers
    from smcspo_gym.envs.nominal import ScaraInertia

    kwargs = {"lambda_d": 50.0, **kwargs}
    return observers.make(str(kwargs.pop("name")), ScaraInertia(), 1e-3, **kwargs)


def _residual_with(scale: object) -> object:
    import gymnasium as gym

    import smcspo_gym  # noqa: F401  (registers the envs)
    from agents import SMCSPO
    from smcspo_gym.envs.wrappers import ResidualAction

    env = gym.make("SCARA-v0", episode_seconds=0.1)
    return ResidualAction(env, SMCSPO.from_env(env), scale=scale)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        # the observers' parameters (agents/observers/base.py had its own copy)
        (lambda: _observer_with(name="eso", lambda_d=[50.0, -1.0]), "lambda_d must be positive"),
        (lambda: _observer_with(name="eso", lambda_d="50"), "lambda_d must be a number or 2"),
        (lambda: _observer_with(name="hgo", qd_max=[1.0, 0.0]), "qd_max must be positive"),
        (lambda: _observer_with(name="levant", lipschitz=[1.0, -1.0]), "lipschitz must be"),
        # the residual wrapper's scale (smcspo_gym/envs/wrappers.py had its own copy)
        (lambda: _residual_with([1.0, -0.5]), "scale must be >= 0"),
        (lambda: _residual_with([1.0, 2.0, 3.0]), "scale must be a number or 2 numbers"),
        (lambda: _residual_with("1"), "scale must be a number or 2 numbers"),
    ],
    ids=[
        "observer-negative",
        "observer-string",
        "hgo-zero",
        "levant-negative",
        "residual-negative",
        "residual-count",
        "residual-string",
    ],
)
def test_the_observers_and_the_residual_wrapper_refuse_through_the_one_check(
    build: object, message: str
) -> None:
    """Each refusal reads as :func:`per_joint`'s: the field, the constraint and the joint."""
    with pytest.raises(
        ValueError, match=rf"^{message}.*(for every joint; joint 1 is|one per joint)"
    ):
        build()
