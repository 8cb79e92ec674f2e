"""Eq. (47) measured: SMCSPO over ``lambda_d tau_hw`` with an added hardware delay.

:func:`eq47_sweep` runs SMCSPO on each env at the ``lambda_d tau_hw`` of :data:`EQ47_PRODUCTS`
under each hardware delay of :data:`EQ47_DELAYS` (one episode per point, :func:`eq47_point`, on
the evaluation's pool); :func:`eq47_curve` finds where the error is lowest and where chattering
or instability starts, and :func:`eq47_claims` sets that limit against eq. (47)'s 1/15 (Section
6: the break point ``3 lambda_d`` "cannot exceed ``1/(5 tau_hw)``"). Part of
:func:`smcspo_gym.evaluation.claims.paper_claims`, which re-exports these names.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smcspo_gym.evaluation.records import (
    Claim,
    Evaluation,
    Table,
)

__all__ = [
    "EQ47_CHATTER_FACTOR",
    "EQ47_DELAYS",
    "EQ47_LOST_RAD",
    "EQ47_PRODUCT",
    "EQ47_PRODUCTS",
    "EQ47_SECONDS",
    "EQ47_TOLERANCE",
    "EQ47_WINDOW_START",
    "Eq47Point",
    "eq47_claims",
    "eq47_curve",
    "eq47_point",
    "eq47_sweep",
    "eq47_tasks",
]

PUMA = "PUMA560-v0"
SCARA = "SCARA-v0"

#: Eq. (47): ``lambda_d tau_hw = 1/15``, since the break point ``3 lambda_d`` "cannot exceed
#: ``1/(5 tau_hw)``".
EQ47_PRODUCT = 1.0 / 15.0
#: The swept ``lambda_d tau_hw``: octaves from 1/30 to 16/15, eq. (47)'s 1/15 among them (few
#: and short, to keep the default run short; :func:`eq47_sweep` takes a finer list).
EQ47_PRODUCTS = tuple(2.0**k / 15.0 for k in range(-1, 5))
#: The hardware delays added to each env, as env options: the paper's PUMA actuator (about
#: 1 ms), and a position reading one control period old.
EQ47_DELAYS: dict[str, tuple[dict[str, Any], str]] = {
    "lag": ({"actuator_time_constant": 1e-3}, "actuator lag 1 ms"),
    "delay": ({"measurement_delay": 1}, "measurement delay 1 sample"),
}
#: Episode length of the sweep, s (capped by the evaluation's), and start of its metrics window
#: (capped by the evaluation's window start and by half the episode).
EQ47_SECONDS = 1.5
EQ47_WINDOW_START = 0.5
#: RMS torque change per step, over the sweep's smallest, from which a point counts as chattering.
EQ47_CHATTER_FACTOR = 3.0
#: RMS tracking-error norm from which the arm counts as having lost the reference, rad.
EQ47_LOST_RAD = 0.1
#: The factor within which the measured limit must lie of eq. (47)'s 1/15 for the claim to hold.
EQ47_TOLERANCE = 2.0


@dataclass(frozen=True)
class Eq47Point:
    """One SMCSPO episode of the eq. (47) sweep.

    Attributes:
        env_id: The env.
        delay: A key of :data:`EQ47_DELAYS`.
        tau_hw: The hardware delay, s: the sampling period (eq. (47)'s ``tau_hw``, read so)
            plus the actuator time constant plus the measurement delay.
        lambda_d: The pole location, rad/s (the other gains from ``agents.design``).
        product: ``lambda_d * tau_hw``.
        error_norm_rms: RMS tracking-error norm over the window, rad (NaN unless ``ok``).
        torque_step: RMS torque change per control step, largest joint, N*m (NaN unless ``ok``).
        status: ``ok``; ``failed`` (the episode ended early: the arm left its limits or its
            speed limit); or ``diverged`` (the controller's torque became non-finite).
        message: Why it failed or diverged, else ``""``.
    """

    env_id: str
    delay: str
    tau_hw: float
    lambda_d: float
    product: float
    error_norm_rms: float
    torque_step: float
    status: str
    message: str = ""


def _eq47_episode(env: Any, agent: Any, seed: int, window: float) -> tuple[float, float, str, str]:
    import warnings

    from smcspo_gym.episodes import run_episode, summarise

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            trace = run_episode(env, agent, seed)
        except ValueError as exc:  # a non-finite torque: the observer or the law diverged
            return math.nan, math.nan, "diverged", str(exc)
        if trace.failure:
            return math.nan, math.nan, "failed", trace.failure
        s = summarise([trace], window)
    return float(s.error_norm_rms), float(np.max(s.rms_torque_step)), "ok", ""


def eq47_sweep(
    tables: Sequence[Table],
    seed: int,
    window_start: float,
    products: Sequence[float] = EQ47_PRODUCTS,
    seconds: float = EQ47_SECONDS,
    pool: Any = None,
) -> list[Eq47Point]:
    """Eq. (47) measured: SMCSPO over ``products`` with each delay of :data:`EQ47_DELAYS`.

    On the first table's condition and nominal model of SCARA-v0 and PUMA560-v0 (those
    evaluated), one seed, episodes of ``seconds`` (capped by the condition's): by default 2 envs
    x 2 delays x 6 values, 24 episodes of 1.5 s. ``lambda_d = product / tau_hw``;
    ``agents.design`` gives the other gains from it and the paper's robust gains. The metrics
    window starts at :data:`EQ47_WINDOW_START` (or ``window_start`` or half the episode, if
    earlier).

    The points are independent episodes (:func:`eq47_point`, one per task of
    :func:`eq47_tasks`): with a :class:`~smcspo_gym.evaluation.pool.Pool` they run on its
    workers, with the same numbers.
    """
    tasks = eq47_tasks(tables, seed, window_start, products, seconds)
    if pool is not None:
        return pool.map(eq47_point, tasks, desc="smcspo-eval eq. (47)")
    return [eq47_point(task) for task in tasks]


def eq47_tasks(
    tables: Sequence[Table],
    seed: int,
    window_start: float,
    products: Sequence[float] = EQ47_PRODUCTS,
    seconds: float = EQ47_SECONDS,
) -> list[tuple[str, str, dict[str, Any], str, float, int, float]]:
    """The tasks of :func:`eq47_sweep`, one per point in its order, each for :func:`eq47_point`."""
    tasks: list[tuple[str, str, dict[str, Any], str, float, int, float]] = []
    for env_id in (SCARA, PUMA):
        for table in [t for t in tables if t.condition.env_id == env_id][:1]:
            for delay, (extra, _) in EQ47_DELAYS.items():
                options = {**table.condition.kwargs, **extra}
                length = min(float(seconds), float(options.get("episode_seconds", 8.0)))
                options["episode_seconds"] = length
                window = min(EQ47_WINDOW_START, window_start, length / 2)
                for product in products:
                    tasks.append(
                        (env_id, delay, options, str(table.nominal), product, seed, window)
                    )
    return tasks


def eq47_point(task: tuple[str, str, dict[str, Any], str, float, int, float]) -> Eq47Point:
    """One point of :func:`eq47_sweep`, its SMCSPO episode measured.

    ``task`` is ``(env id, delay, options, nominal, product, seed, window)``. A module-level
    function, so that a pool's workers can call it.
    """
    import gymnasium as gym

    from agents import SMCSPO
    from smcspo_gym.sim.simulator import quiet_stdout

    env_id, delay, options, nominal, product, seed, window = task
    with quiet_stdout():
        env = gym.make(env_id, **options)
    try:
        base = env.unwrapped
        tau_hw = base.dt + base.options.actuator_time_constant
        tau_hw += base.options.measurement_delay * base.dt
        lam = product / tau_hw
        agent = SMCSPO.from_env(env, nominal=nominal, lambda_d=lam)
        err, step, status, message = _eq47_episode(env, agent, seed, window)
        return Eq47Point(env_id, delay, tau_hw, lam, product, err, step, status, message)
    finally:
        env.close()


def eq47_curve(points: Sequence[Eq47Point]) -> dict[str, Any]:
    """Where one env's curve over ``lambda_d tau_hw`` is best, and where it breaks.

    - ``best``: the product of the lowest RMS error among the ``ok`` points;
    - ``chattering``: the smallest product of an ``ok`` point whose RMS torque change per step
      exceeds :data:`EQ47_CHATTER_FACTOR` times the smallest of the ``ok`` points;
    - ``instability``: the smallest product above ``best`` whose episode failed, diverged or
      lost the reference (RMS error norm above :data:`EQ47_LOST_RAD`); a failure below ``best``
      is one of too low a gain, not of the delay;
    - ``limit``: the smaller of the two (``None``: nothing broke within the sweep);
    - ``error_at_rule``: RMS error at eq. (47)'s 1/15 over the lowest (``None`` if not ``ok``).
    """
    pts = sorted(points, key=lambda p: p.product)
    ok = [p for p in pts if p.status == "ok" and math.isfinite(p.error_norm_rms)]
    if not ok:
        return {"best": None, "chattering": None, "instability": None, "limit": None}
    best = min(ok, key=lambda p: p.error_norm_rms)
    floor = min(p.torque_step for p in ok)
    chatter = next((p.product for p in ok if p.torque_step > EQ47_CHATTER_FACTOR * floor), None)
    unstable = next(
        (
            p.product
            for p in pts
            if p.product > best.product and (p.status != "ok" or p.error_norm_rms > EQ47_LOST_RAD)
        ),
        None,
    )
    onsets = [x for x in (chatter, unstable) if x is not None]
    rule = next((p for p in ok if math.isclose(p.product, EQ47_PRODUCT)), None)
    return {
        "best": best.product,
        "best_error_norm_rms": best.error_norm_rms,
        "chattering": chatter,
        "instability": unstable,
        "limit": min(onsets) if onsets else None,
        "error_at_rule_over_best": None
        if rule is None
        else rule.error_norm_rms / best.error_norm_rms,
        "tau_hw": pts[0].tau_hw,
    }


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def eq47_claims(ev: Evaluation) -> list[Claim]:
    """Eq. (47): is ``lambda_d tau_hw = 1/15`` where chattering or instability starts?

    Verdict: per env, reproduced if for every delay of :data:`EQ47_DELAYS` the measured limit
    (:func:`eq47_curve`) lies within a factor :data:`EQ47_TOLERANCE` of 1/15; not reproduced if
    it lies outside (or nothing broke within the sweep, so the limit is beyond 16/15); ``None``
    if a curve has no stable point.
    """
    points: Sequence[Eq47Point] = ev.sweeps.get("eq47", ())
    out = []
    for env_id in (SCARA, PUMA):
        mine = [p for p in points if p.env_id == env_id]
        if not mine:
            continue
        curves = {d: eq47_curve([p for p in mine if p.delay == d]) for d in EQ47_DELAYS}
        curves = {d: c for d, c in curves.items() if any(p.delay == d for p in mine)}
        verdicts = []
        for c in curves.values():
            if c["best"] is None:
                verdicts.append(None)
            else:
                limit = c["limit"]
                verdicts.append(
                    limit is not None
                    and EQ47_PRODUCT / EQ47_TOLERANCE <= limit <= EQ47_PRODUCT * EQ47_TOLERANCE
                )
        reproduced = None if None in verdicts else all(verdicts)
        parts = []
        for d, c in curves.items():
            ratio = c.get("error_at_rule_over_best")
            parts.append(
                f"{EQ47_DELAYS[d][1]} (tau_hw {1e3 * c.get('tau_hw', math.nan):.2f} ms): "
                f"lowest error at {_fmt(c['best'])}, chattering from {_fmt(c['chattering'])}, "
                f"instability from {_fmt(c['instability'])}"
                + ("" if ratio is None else f", error at 1/15 {ratio:.3g}x the lowest")
            )
        table = [t for t in ev.tables if t.condition.env_id == env_id][:1]
        nominal = table[0].nominal if table else "paper"
        out.append(
            Claim(
                id=f"eq47_lambda_delay/{env_id}",
                section="Sec. 6, eq. (47)",
                statement="The break point 3 lambda_d cannot exceed 1/(5 tau_hw): "
                "lambda_d = 1/(15 tau_hw)",
                condition=f"{'SCARA' if env_id == SCARA else 'PUMA'}, SMCSPO, nominal "
                f"'{nominal}', lambda_d tau_hw from {min(p.product for p in mine):.3g} to "
                f"{max(p.product for p in mine):.3g}",
                paper="limit at lambda_d tau_hw = 1/15 = 0.067",
                measured="; ".join(parts)
                + f" (limit: the first chattering or instability; within {EQ47_TOLERANCE:g}x of "
                "1/15 counts)",
                reproduced=reproduced,
                values={
                    "curves": curves,
                    "points": [dataclasses.asdict(p) for p in mine],
                    "chatter_factor": EQ47_CHATTER_FACTOR,
                    "lost_rad": EQ47_LOST_RAD,
                    "tolerance": EQ47_TOLERANCE,
                },
            )
        )
    return out
