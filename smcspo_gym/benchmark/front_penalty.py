"""The torque-change penalty's weight sized from the classical front's slope (issue 27).

The training reward of a residual (:class:`~smcspo_gym.envs.tracking.TrackingEnv`) is, per
control step, ``-sum((e_j / s)^2) - w * sum((du_j / limit_j)^2)`` (``reward_shape="quadratic"``,
``s`` the ``reward_error_scale``, ``w`` the ``torque_change_penalty``). Averaged over an episode
that is ``-E^2 / s^2 - w A^2``, with ``E`` the protocol's tracking error (``error_norm_rms``) and
``A`` its normalized control activity (``activity``, :mod:`smcspo_gym.benchmark.episode`): the
same two numbers the leaderboard plots.

The classical front prices activity in error: along it, one more unit of activity buys
``-d ln E / d A`` of log-error. The weight that makes the reward indifferent to that trade at a
point ``(E0, A0)`` of the front solves ``d(-E^2/s^2 - w A^2) = 0`` along it:

    w = (E0 / s)^2 * (-d ln E / d A) / A0

(with ``reward_shape="log"``, ``-log(1 + E^2/s^2)``, the first factor is
``E0^2 / (s^2 + E0^2)``). A residual trained with it gains reward only by beating the front's
price. :func:`front_penalty` reads that point and slope off committed entries: the front is the
Pareto front of (IQM score, median activity) of the classical ``position-only`` entries on one
arm's scored cells; ``(E0, A0)`` are the medians of the entry ``at`` (SMCSPO by default); the
slope is the secant to the next front entry of more activity.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from smcspo_gym.benchmark.learned import is_classical
from smcspo_gym.benchmark.score import iqm, pareto_front
from smcspo_gym.benchmark.table import cell_scores, scored

__all__ = ["arm_points", "front_penalty", "penalty_weight"]


def penalty_weight(
    error: float, activity: float, dlog_error: float, error_scale: float, shape: str = "quadratic"
) -> float:
    """The torque-change weight that prices activity at the front's rate (module docstring).

    Args:
        error: ``E0``, the tracking error at the point (rad).
        activity: ``A0``, the normalized activity there (> 0).
        dlog_error: ``d ln E / d A`` along the front there (< 0: more activity, less error).
        error_scale: The reward's ``reward_error_scale`` (rad).
        shape: The reward's ``reward_shape``, ``"quadratic"`` or ``"log"``.

    Raises:
        ValueError: For a non-positive activity or scale, or a slope that is not negative.
    """
    if not (activity > 0 and error_scale > 0 and error > 0):
        raise ValueError(
            f"error, activity and error_scale must be > 0, got {error}, {activity}, {error_scale}"
        )
    if not dlog_error < 0:
        raise ValueError(f"the front's slope d ln E / d A must be < 0, got {dlog_error}")
    x = (error / error_scale) ** 2
    if shape == "quadratic":
        factor = x
    elif shape == "log":
        factor = x / (1.0 + x)
    else:
        raise ValueError(f"reward_shape must be 'quadratic' or 'log', got {shape!r}")
    return float(factor * -dlog_error / activity)


def arm_points(folders: Sequence[Path], env_id: str) -> dict[str, dict[str, float]]:
    """Each classical ``position-only`` entry on ``env_id``'s scored cells.

    Returns:
        Per entry name: ``iqm`` (score), ``activity`` and ``error`` (medians over its episodes
        on those cells).
    """
    entries, scales, _, proto = scored(folders)
    cells = {c for c in scales if c[0] == env_id}
    if not cells:
        raise ValueError(f"no scored cell of {env_id!r} among the entries")
    out = {}
    for name, manifest, rows in entries:
        if not is_classical(manifest):
            continue
        mine = [r for r in rows if (r["arm"], r["reference"], r["condition"]) in cells]
        measured = [r["metrics"] for r in mine if r["metrics"] is not None]
        if not measured:
            continue
        scores = cell_scores(mine, scales, proto.score_floor)
        out[name] = {
            "iqm": iqm([x for v in scores.values() for x in v]),
            "activity": float(np.median([m["activity"] for m in measured])),
            "error": float(np.median([m["error_norm_rms"] for m in measured])),
        }
    return out


def front_penalty(
    folders: Sequence[Path],
    env_id: str,
    at: str = "smcspo",
    error_scale: float = 0.03,
    shape: str = "quadratic",
) -> dict[str, Any]:
    """The weight sized from the classical front at entry ``at`` on ``env_id`` (module docstring).

    Returns:
        ``weight`` and how it was made: ``at`` and ``next`` (the front entries of the secant),
        their ``error`` and ``activity``, ``dlog_error_dactivity``, ``error_scale``, ``shape``.

    Raises:
        ValueError: If ``at`` is not a classical entry, or no front entry has more activity.
    """
    points = arm_points(folders, env_id)
    if at not in points:
        raise ValueError(f"{at!r} is not a classical entry on {env_id}: {sorted(points)}")
    front = pareto_front({n: (p["iqm"], p["activity"]) for n, p in points.items()})
    here = points[at]
    louder = [n for n in front if points[n]["activity"] > here["activity"]]
    if not louder:
        raise ValueError(f"no front entry on {env_id} has more activity than {at!r}")
    nxt = min(louder, key=lambda n: (points[n]["activity"], n))
    there = points[nxt]
    slope = math.log(there["error"] / here["error"]) / (there["activity"] - here["activity"])
    return {
        "weight": penalty_weight(here["error"], here["activity"], slope, error_scale, shape),
        "env_id": env_id,
        "at": at,
        "next": nxt,
        "error": here["error"],
        "activity": here["activity"],
        "next_error": there["error"],
        "next_activity": there["activity"],
        "dlog_error_dactivity": slope,
        "error_scale": error_scale,
        "shape": shape,
    }
