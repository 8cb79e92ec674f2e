"""The frontier's Pareto maths: the front of a condition and the staircase below it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

__all__ = ["frontier_error", "mark_front", "pareto_front"]


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both axes, by increasing first coordinate.

    A point ``(x, y)`` (activity, error; lower is better on both) is on the front when no other
    point has ``x' <= x`` and ``y' <= y`` with one of them strict. Of identical points the first
    is kept. Points with a coordinate that is not finite are never on the front.
    """
    finite = [i for i, (x, y) in enumerate(points) if math.isfinite(x) and math.isfinite(y)]
    order = sorted(finite, key=lambda i: (points[i][0], points[i][1], i))
    front: list[int] = []
    best = math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def frontier_error(points: Sequence[tuple[float, float]], activity: float) -> float:
    """The best error of the points with activity at most ``activity``: ``min {y : x <= a}``.

    ``inf`` when no point is that calm.
    """
    ys = [y for x, y in points if math.isfinite(x) and math.isfinite(y) and x <= activity]
    return min(ys) if ys else math.inf


def mark_front(rows: Sequence[dict[str, Any]], labels: Sequence[str]) -> None:
    """Set ``on_front`` and ``frontier_error`` of every row, condition by condition (in place).

    Only classical agents that completed every episode make a condition's front; every row,
    an extra's too, gets the front's best error at its own activity.
    """
    for label in labels:
        panel = [r for r in rows if r["condition"] == label]
        eligible = [r for r in panel if r["classical"] and not r["failures"]]
        points = [(r["torque_step_norm_rms"], r["error_norm_rms"]) for r in eligible]
        front = {id(eligible[i]) for i in pareto_front(points)}
        for r in panel:
            r["on_front"] = id(r) in front
            r["frontier_error"] = frontier_error(points, r["torque_step_norm_rms"])
