"""What the benchmark measures and how long, and what one figure is: the bench's data types.

:class:`BenchConfig` (the sizes, validated), :class:`Row` (one figure of the table) and
:class:`BenchResult` (a whole run), with the defaults they share (:data:`ENV_ROBOTS`,
:data:`EXTRAS_OFF`, :data:`WORKERS`, :data:`SCHEMA`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

import smcspo_gym

#: Env ids benchmarked by default, and the RobotSpec name behind each: the paper's two, then
#: the Panda (``docs/panda.md``).
ENV_ROBOTS: dict[str, str] = {
    env_id: gym.spec(env_id).kwargs["robot"]
    for env_id in (
        *reversed(smcspo_gym.ENV_IDS),
        *smcspo_gym.ALL_ENV_IDS[len(smcspo_gym.ENV_IDS) :],
    )
}

#: The options of row 2b: friction (viscous, Coulomb and the Panda's sigmoid), armature and
#: encoders off. What is left is PyBullet's own physics, the raw loop's.
EXTRAS_OFF: dict[str, Any] = {
    "viscous_friction": False,
    "coulomb_friction": False,
    "sigmoid_friction": False,
    "armature": False,
    "encoder_counts": None,
}

#: Vector-env worker counts of section 5.
WORKERS: tuple[int, ...] = (1, 2)

#: Schema version of the JSON output (2: each row has a ``target``).
SCHEMA = 2


@dataclass(frozen=True)
class BenchConfig:
    """What to measure and how long.

    Attributes:
        steps: Control steps per timed loop (env loops, raw loop, vector loops) and recorded
            observations per ``predict`` timing.
        repeats: Repeats of every timed loop; the best is reported.
        env_ids: Env ids to benchmark (keys of :data:`ENV_ROBOTS`).
        workers: Worker counts of the vector-env rows.
        sweep_episodes: Episodes of the sweep rows (section 6, issue 14); 0 leaves them out.
        sweep_seconds: Episode length of the sweep rows, s (the paper's 8 s).
        eval_workers: Worker counts of the ``smcspo-eval`` rows (section 7, issue 19); empty
            leaves them out.
        quick: A ``--quick`` run: the table is marked as measuring nothing.
    """

    steps: int = 2000
    repeats: int = 3
    env_ids: tuple[str, ...] = tuple(ENV_ROBOTS)
    workers: tuple[int, ...] = WORKERS
    sweep_episodes: int = 0
    sweep_seconds: float = 8.0
    eval_workers: tuple[int, ...] = ()
    quick: bool = False

    def __post_init__(self) -> None:
        if int(self.steps) != self.steps or self.steps < 1:
            raise ValueError(f"steps must be a positive integer, got {self.steps!r}")
        if int(self.repeats) != self.repeats or self.repeats < 1:
            raise ValueError(f"repeats must be a positive integer, got {self.repeats!r}")
        unknown = [e for e in self.env_ids if e not in ENV_ROBOTS]
        if unknown or not self.env_ids:
            raise ValueError(f"env_ids must be some of {sorted(ENV_ROBOTS)}, got {self.env_ids!r}")
        if not self.workers or any(int(w) != w or w < 1 for w in self.workers):
            raise ValueError(f"workers must be positive integers, got {self.workers!r}")
        if int(self.sweep_episodes) != self.sweep_episodes or self.sweep_episodes < 0:
            raise ValueError(f"sweep_episodes must be an integer >= 0, got {self.sweep_episodes!r}")
        if any(isinstance(w, bool) or int(w) != w or w < 1 for w in self.eval_workers):
            raise ValueError(f"eval_workers must be positive integers, got {self.eval_workers!r}")
        if not math.isfinite(self.sweep_seconds) or self.sweep_seconds <= 0:
            raise ValueError(f"sweep_seconds must be a positive time, got {self.sweep_seconds!r}")


@dataclass(frozen=True)
class Row:
    """One figure of the table.

    Attributes:
        section: The issue's item number, 1 to 7.
        key: A stable machine-readable name, e.g. ``"env_step_default"``.
        label: The human-readable measurement.
        env: The env id.
        value: The figure.
        unit: Its unit.
        ratio: ``value`` over the reference named by ``ratio_to``, or ``None``.
        ratio_to: ``"raw loop"``, ``"1 worker"``, ``"SMCSPO.predict"`` or ``""``.
        target: The issue's target for the figure, printed beside it (e.g. ``">= 0.8 raw
            loop"``), or ``""``.
    """

    section: int
    key: str
    label: str
    env: str
    value: float
    unit: str
    ratio: float | None = None
    ratio_to: str = ""
    target: str = ""


@dataclass
class BenchResult:
    """A whole benchmark run: the machine, the settings, the rows and the notes under them."""

    machine: dict[str, Any]
    config: BenchConfig
    rows: list[Row] = field(default_factory=list)
    seconds: float = 0.0
    #: The one-, five- and fifteen-minute load average when the run ended.
    load_at_end: list[float] = field(default_factory=list)
    #: Lines printed under the table (a row that could not be measured, and why).
    notes: list[str] = field(default_factory=list)
