"""``track-v1``: the benchmark protocol as data, in one place.

Everything that decides a score is here: the arms, the reference families, the conditions, the
seeds, the episode length, the metrics window, the failure rules and the budget. Any change
that can move a score makes a new protocol (``track-v2``, a new module beside this one); the
leaderboard never mixes two versions' entries (:func:`smcspo_gym.benchmark.table.leaderboard`).

The cells are arm x reference x condition (3 x 3 x 6 = 54), each run on :data:`TRACK_V1`'s
five evaluation seeds: 270 episodes of 6 s per entry. Measured on the 2-core machine this suite
is developed on (under a load of about 12, other work running), ``smcspo-score run smcspo
--workers 2`` cost 144 CPU-s in all (143 CPU-s in its 270 episodes, 0.53 CPU-s each, the
Panda's seven joints at 1 kHz the dearest) and 9.4 min of wall time: about 2.4 CPU-min per
classical entry, under the 5 CPU-min budget (an
observer law costs more per step; ``smcspo-ff`` adds a calibration episode per episode). The
manifest records each entry's wall and CPU time; ``--workers`` runs the episodes in parallel.

``--quick`` is :data:`QUICK`: one arm (the PUMA), two references, two conditions, two seeds
and 2 s episodes, for CI and smoke tests. Its scores are not comparable with ``track-v1``'s, and its
manifest says so (``"quick": true``); the leaderboard refuses to mix it with full entries.
A trained policy covers the arm it was trained on: its quick run takes the same subset on that
arm (:meth:`Protocol.arm` finds every arm of the base protocol).

**Training seeds.** ``smcspo-train --protocol track-v1`` draws its training references from the
same families, conditions and generator (:func:`~smcspo_gym.benchmark.references.draw_rng`) with
seeds from :data:`TRAINING_SEEDS` only, a range that no evaluation seed is in: a trained policy
never sees one of the references it is scored on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "PROTOCOLS",
    "QUICK",
    "TRAINING_SEEDS",
    "TRACK_V1",
    "Arm",
    "Condition",
    "Protocol",
    "Reference",
    "protocol",
]


@dataclass(frozen=True)
class Arm:
    """An arm of the protocol and the limits its reference families stay inside (80 % of each).

    Attributes:
        env_id: The env id, with its default options.
        nominal: The classical agents' nominal model (the env's default).
        amplitude: The motion envelope around the paper reference's start, rad per joint (also
            held inside 80 % of the distance to the joint limits).
        velocity: The velocity limits of the reference families, rad/s per joint.
        acceleration: The acceleration limits of the reference families, rad/s^2 per joint.
        rated_payload_kg: The arm's rated payload, kg (the ``payload`` condition takes a share).
        reason: Where the limits come from.
    """

    env_id: str
    nominal: str
    amplitude: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    rated_payload_kg: float
    reason: str


@dataclass(frozen=True)
class Reference:
    """A reference family: ``paper``, ``fourier`` or ``point-to-point``.

    Attributes:
        name: The family's name.
        params: Its parameters (see :mod:`smcspo_gym.benchmark.references`).
        reason: Why it is in the protocol.
    """

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    reason: str = ""


@dataclass(frozen=True)
class Condition:
    """A condition: env options over the arm's defaults (per arm where an arm needs its own).

    Attributes:
        name: The condition's name.
        options: Env options for every arm.
        per_arm: Env options by env id, over ``options``.
        payload_share: The share of the arm's rated payload carried (``payload_kg``), or 0.
        reason: One line: why this value.
    """

    name: str
    options: dict[str, Any] = field(default_factory=dict)
    per_arm: dict[str, dict[str, Any]] = field(default_factory=dict)
    payload_share: float = 0.0
    reason: str = ""


@dataclass(frozen=True)
class Protocol:
    """A benchmark protocol: everything that decides a score.

    Attributes:
        version: ``track-v1``; a quick subset has its own (``track-v1-quick``).
        base_version: The protocol this is (a subset of).
        quick: Whether this is the ``--quick`` subset (its scores are not comparable).
        arms, references, conditions: The cell axes (cells are their product).
        seeds: The evaluation seeds of every cell (each draws the reference and the env).
        episode_seconds: The episode length, s.
        window_start: Start of the metrics window, s.
        divergence_rad: An episode whose largest joint error exceeds this has failed, rad.
        saturation_share: An episode whose torque is at a limit on some joint for more than
            this share of the control steps has failed.
        score_floor: The lowest score an episode can get (a failed or non-finite one).
        min_anchor_ratio: A cell is scored only where ``e_low / e_ref`` (pd-fd's mean error over
            SMCSPO's) is at least this. Closer anchors stretch every score of the cell by
            ``1 / log(e_low / e_ref)``: at 1.5 a 1 % change of error moves a score by 2.5
            points, at 1.08 (PUMA560-v0's fourier cells) by 13. Set after the anchors were
            measured, before any other entry was scored; cells below it are listed, not scored.
        bootstrap_samples: Resamples of the stratified bootstrap.
        bootstrap_seed: Its seed (the table is bit-reproducible).
        budget_cpu_seconds: The CPU budget of one classical entry on the reference machine, s.
    """

    version: str
    base_version: str
    quick: bool
    arms: tuple[Arm, ...]
    references: tuple[Reference, ...]
    conditions: tuple[Condition, ...]
    seeds: tuple[int, ...]
    episode_seconds: float
    window_start: float
    divergence_rad: float = 0.5
    saturation_share: float = 0.25
    score_floor: float = -100.0
    min_anchor_ratio: float = 1.5
    bootstrap_samples: int = 2000
    bootstrap_seed: int = 20261223
    budget_cpu_seconds: float = 300.0

    def arm(self, env_id: str) -> Arm:
        """The arm of ``env_id``."""
        for arm in self.arms:
            if arm.env_id == env_id:
                return arm
        if self.quick:  # a trained policy's quick run is on its own arm
            return PROTOCOLS[self.base_version].arm(env_id)
        raise ValueError(f"{env_id!r} is no arm of {self.version}")

    def reference(self, name: str) -> Reference:
        """The reference family ``name``."""
        for ref in self.references:
            if ref.name == name:
                return ref
        raise ValueError(f"{name!r} is no reference family of {self.version}")

    def condition(self, name: str) -> Condition:
        """The condition ``name``."""
        for cond in self.conditions:
            if cond.name == name:
                return cond
        raise ValueError(f"{name!r} is no condition of {self.version}")

    def cells(self) -> list[tuple[str, str, str]]:
        """Every cell ``(env id, reference, condition)``, in the protocol's order."""
        return [
            (a.env_id, r.name, c.name)
            for a in self.arms
            for r in self.references
            for c in self.conditions
        ]

    def env_options(self, env_id: str, condition: str) -> dict[str, Any]:
        """The env options of a condition on an arm (``episode_seconds`` included)."""
        cond = self.condition(condition)
        options: dict[str, Any] = {"episode_seconds": self.episode_seconds}
        options.update(cond.options)
        options.update(cond.per_arm.get(env_id, {}))
        if cond.payload_share:
            options["payload_kg"] = cond.payload_share * self.arm(env_id).rated_payload_kg
        return options


_PAPER_MOTION = (
    "about twice the paper references' peaks (0.17-0.68 rad, 0.27-0.53 rad/s, 0.43-0.84 rad/s^2): "
    "the regime the paper's gains are designed for, stretched; the env's velocity limit is a "
    "divergence guard, not a rated speed"
)
#: Franka Emika's datasheet limits of the Panda's joints (speed, rad/s; acceleration, rad/s^2).
PANDA_SPEED = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
PANDA_ACCELERATION = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
ARMS: tuple[Arm, ...] = (
    Arm(
        "SCARA-v0",
        "paper",
        (0.4, 0.4),
        (0.6, 0.6),
        (1.5, 1.5),
        2.0,
        _PAPER_MOTION + "; rated payload: none published, 2 kg (40 % of link 2's 5 kg)",
    ),
    Arm(
        "PUMA560-v0",
        "paper",
        (0.4,) * 3,
        (0.6,) * 3,
        (1.5,) * 3,
        2.5,
        _PAPER_MOTION + "; rated payload 2.5 kg (Unimation's PUMA 560)",
    ),
    Arm(
        "Panda-v0",
        "rigid",
        (0.4,) * 7,
        tuple(0.5 * v for v in PANDA_SPEED),
        tuple(0.5 * a for a in PANDA_ACCELERATION),
        3.0,
        "half of Franka Emika's datasheet speed and acceleration limits (the env ends an "
        "episode at the datasheet speed: a reference at 80 % of it leaves the tracking no "
        "margin); rated payload 3 kg",
    ),
)
REFERENCES: tuple[Reference, ...] = (
    Reference("paper", {}, "each arm's own default reference: the paper's Sections 8 and 9"),
    Reference(
        "fourier",
        {"harmonics": 4, "period_seconds": 4.0},
        "band-limited multisine per joint (harmonics 1-4 of 0.25 Hz), random amplitudes and "
        "phases: the exciting trajectories of identification work (Gaz et al. 2019)",
    ),
    Reference(
        "point-to-point",
        {"rest_seconds": 0.5, "min_move_seconds": 0.8},
        "quintic moves between random poses with rests: Coulomb friction sticks and slips",
    ),
)
_NOISE_IDEAL = {"encoder_counts": 262144, "encoder_noise": 1.0}
CONDITIONS: tuple[Condition, ...] = (
    Condition("nominal", {}, reason="the arm as the env defines it"),
    Condition(
        "delay",
        {"measurement_delay": 2},
        reason="two control periods of transport delay (a fieldbus cycle and a filter)",
    ),
    Condition(
        "lag",
        {"actuator_time_constant": 0.002},
        reason="a 2 ms motor-torque lag, twice the paper's PUMA drive's (about 1 ms)",
    ),
    Condition(
        "noise",
        {"encoder_noise": 1.0},
        per_arm={"SCARA-v0": _NOISE_IDEAL, "Panda-v0": _NOISE_IDEAL},
        reason="one count of Gaussian encoder noise; the ideal-position arms get an 18-bit "
        "joint encoder (262144 counts per revolution) to carry it",
    ),
    Condition(
        "payload",
        payload_share=0.5,
        reason="half the rated payload at the wrist, which the nominal model does not know",
    ),
    Condition(
        "combined",
        {"measurement_delay": 2, "actuator_time_constant": 0.002, "encoder_noise": 1.0},
        per_arm={"SCARA-v0": _NOISE_IDEAL, "Panda-v0": _NOISE_IDEAL},
        payload_share=0.5,
        reason="all four at once, as a real arm has them",
    ),
)

#: The protocol ``track-v1``.
TRACK_V1 = Protocol(
    version="track-v1",
    base_version="track-v1",
    quick=False,
    arms=ARMS,
    references=REFERENCES,
    conditions=CONDITIONS,
    seeds=(0, 1, 2, 3, 4),
    episode_seconds=6.0,
    window_start=1.0,
)

#: ``--quick``: a tiny subset of ``track-v1`` for CI; its scores are not comparable.
QUICK = Protocol(
    version="track-v1-quick",
    base_version="track-v1",
    quick=True,
    arms=ARMS[1:2],
    references=(REFERENCES[0], REFERENCES[2]),
    conditions=(CONDITIONS[0], CONDITIONS[3]),
    seeds=(0, 1),
    episode_seconds=2.0,
    window_start=0.5,
    bootstrap_samples=500,
)

#: The seeds of ``smcspo-train --protocol``'s training references: from 1 000 000 up, disjoint
#: from every protocol's evaluation seeds (``Protocol.seeds``, small integers; a test checks).
TRAINING_SEEDS = range(1_000_000, 1_000_000 + 2**31)

#: The protocols by name.
PROTOCOLS: dict[str, Protocol] = {"track-v1": TRACK_V1}


def protocol(name: str, quick: bool = False) -> Protocol:
    """The protocol ``name`` (``track-v1``), or its quick subset.

    Raises:
        ValueError: For an unknown protocol.
    """
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; protocols are: {', '.join(PROTOCOLS)}")
    return QUICK if quick else PROTOCOLS[name]
