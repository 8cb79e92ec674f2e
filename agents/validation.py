"""The one per-joint check: a number, or one number per joint, each under a named constraint.

Every per-joint value of the package (a gain, a friction level, a limit, an option) goes through
:func:`per_joint`, so that every refusal reads the same way: the field, the joint and the value.
It imports numpy only, so that every layer may use it (``agents/`` is the lowest).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

#: The constraints :func:`per_joint` checks, and how its messages state them.
CONSTRAINTS: dict[str, str] = {
    "finite": "finite",
    "positive": "positive and finite (> 0)",
    "non-negative": ">= 0 and finite",
    "non-zero": "non-zero and finite",
}


class PerJointTypeError(TypeError, ValueError):
    """A per-joint value that is not numbers (a string, a bool, ``None``, a mapping).

    A ``TypeError``, and also a ``ValueError``, so that code written against the documented
    "bad values raise ValueError" catches it too.
    """


def _holds(constraint: str, x: float) -> bool:
    if not math.isfinite(x):
        return False
    if constraint == "positive":
        return x > 0.0
    if constraint == "non-negative":
        return x >= 0.0
    if constraint == "non-zero":
        return x != 0.0
    return True


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def per_joint(
    name: str,
    value: Any,
    n: int | None,
    constraint: str = "finite",
    *,
    joints: Sequence[str] | None = None,
) -> tuple[float, ...]:
    """``value`` (one number for every joint, or one per joint) as ``n`` checked floats.

    Args:
        name: The field's name, for the messages.
        value: A number, or a sequence (or 1-D array) of numbers.
        n: The number of joints; one number is repeated ``n`` times. ``None``: any count of
            at least one (one number gives one value).
        constraint: One of :data:`CONSTRAINTS`: ``"finite"``, ``"positive"``,
            ``"non-negative"`` or ``"non-zero"`` (each also finite).
        joints: The joints' names, to name the joint in a message (default: its index).

    Returns:
        The values, a tuple of floats.

    Raises:
        PerJointTypeError: For anything that is not numbers (a string, a bool, ``None``),
            naming the field.
        ValueError: For the wrong count, or a value that breaks the constraint, naming the
            field, the joint and the value.
    """
    if constraint not in CONSTRAINTS:
        raise ValueError(f"constraint must be one of {list(CONSTRAINTS)}, got {constraint!r}")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    count = "a number or numbers" if n is None else f"a number or {n} numbers (one per joint)"
    if _is_number(value):
        values = [float(value)] * (1 if n is None else n)
    else:
        if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
            raise PerJointTypeError(
                f"{name} must be {count}, got {value!r} ({type(value).__name__})"
            )
        items = list(np.asarray(value, dtype=object).ravel()) if np.ndim(value) else [value]
        if np.ndim(value) > 1 or not items or (n is not None and len(items) != n):
            raise ValueError(f"{name} must be {count}, got {len(items)} values: {value!r}")
        for item in items:
            if not _is_number(item):
                raise PerJointTypeError(
                    f"{name} must be {count}, got {value!r} (an item is {type(item).__name__})"
                )
        values = [float(v) for v in items]
    for j, x in enumerate(values):
        if not _holds(constraint, x):
            joint = f"joint {j}" if joints is None else f"joint {j} ({joints[j]!r})"
            raise ValueError(
                f"{name} must be {CONSTRAINTS[constraint]} for every joint; {joint} is {x!r}"
            )
    return tuple(values)


def per_joint_array(
    name: str,
    value: Any,
    n: int | None,
    constraint: str = "finite",
    *,
    joints: Sequence[str] | None = None,
) -> np.ndarray:
    """:func:`per_joint` as a new float array of shape (n,)."""
    return np.array(per_joint(name, value, n, constraint, joints=joints), dtype=float)


__all__ = ["CONSTRAINTS", "PerJointTypeError", "per_joint", "per_joint_array"]
