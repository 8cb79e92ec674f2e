"""The frontier's conditions and agents (what runs), and the record of what was measured."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from agents import observers
from agents.observers import NAMES as OBSERVER_NAMES
from smcspo_gym.episodes import Samples
from smcspo_gym.evaluation.observers import TUNING_RULES, law_label

__all__ = [
    "CONDITIONS",
    "LAMBDA_SCALES",
    "NORMS",
    "OBSERVER_LAWS",
    "ROW_METRICS",
    "FrontierAgent",
    "FrontierCondition",
    "FrontierResult",
    "classical_agents",
]

#: The one-number metrics of a row (:data:`smcspo_gym.episodes.METRICS`), in the CSV's order.
NORMS = ("error_norm_rms", "torque_step_norm_rms", "torque_norm_rms")
#: Every metric a row holds: the norms and the per-joint values of the plane's two axes.
ROW_METRICS = (*NORMS, "rms_error", "rms_torque_step")

#: Factors on the paper's ``lambda_d``.
LAMBDA_SCALES = (0.5, 1.0, 2.0)
#: The laws with an observer argument; SMCSPO runs on its own SPO / SO.
OBSERVER_LAWS = ("smc", "ctm")


@dataclass(frozen=True)
class FrontierCondition:
    """One panel of the frontier: an env, its options, and the references its episodes run on.

    Attributes:
        label: Shown in the table and the figure.
        env_id: The env id.
        options: Env options of every episode.
        references: Per reference, env options on top of ``options`` (e.g. ``trajectory``,
            ``payload_kg``); ``({},)``: the env's own reference only.
        window_start: Start of the metrics window, s.
        samples: The error's sampling instants (:func:`smcspo_gym.episodes.summarise`).
    """

    label: str
    env_id: str
    options: Mapping[str, Any] = field(default_factory=dict)
    references: tuple[Mapping[str, Any], ...] = ({},)
    window_start: float = 1.0
    samples: Samples = "before"


#: The suite's default conditions.
CONDITIONS: tuple[FrontierCondition, ...] = (
    FrontierCondition("PUMA560-v0, Corke Coulomb", "PUMA560-v0", {"coulomb_friction": True}),
    FrontierCondition("SCARA-v0", "SCARA-v0", {}),
)


@dataclass(frozen=True)
class FrontierAgent:
    """One point of the plane: a law, its observer, tuning rule and ``lambda_d`` factor.

    Attributes:
        law: ``smcspo``, ``smc``, ``ctm``, ``smcspo-ff``, or ``extra`` (an ``--agents`` spec).
        observer: The observer's name, or ``None`` (the tachometer; SMCSPO: the SPO is ``spo``).
        tuning: ``"poles"``, ``"bandwidth"`` or ``None`` (no rule: SMCSPO, the tachometer).
        lambda_scale: The factor on the paper's ``lambda_d`` (``None`` for an extra agent).
        spec: The ``smcspo-eval`` agent spec of an extra agent.
        env_id: The only env an extra agent runs on (a trained policy: the env its
            ``config.json`` names), or ``None`` for every condition's.
    """

    law: str
    observer: str | None = None
    tuning: str | None = None
    lambda_scale: float | None = 1.0
    spec: str | None = None
    env_id: str | None = None

    def runs_on(self, condition: FrontierCondition) -> bool:
        """Whether the agent has a point on ``condition`` (a trained one: on its own env only)."""
        return self.env_id is None or self.env_id == condition.env_id

    @property
    def classical(self) -> bool:
        """Whether the point counts in the front (every agent but the ``--agents`` extras)."""
        return self.law != "extra"

    @property
    def name(self) -> str:
        """The ``smcspo-eval`` agent spec: ``smcspo``, ``smcspo-so``, ``ctm:tde``, ``adrc``."""
        if self.law == "extra":
            assert self.spec is not None
            return self.spec
        if self.law == "smcspo-ff":
            return "smcspo-ff"
        if self.law == "smcspo":
            return "smcspo" if self.observer == "spo" else "smcspo-so"
        if self.observer is None:
            return self.law
        return law_label(self.law, self.observer)

    @property
    def label(self) -> str:
        """``name``, its tuning rule and ``lambda_d`` factor: ``ctm:tde bandwidth x0.5``."""
        parts = [self.name]
        if self.tuning is not None:
            parts.append(self.tuning)
        if self.lambda_scale is not None and self.law != "smcspo-ff":
            parts.append(f"x{self.lambda_scale:g}")
        return " ".join(parts)

    @property
    def needs_velocity(self) -> bool:
        """SMC and CTM without an observer read the tachometer (eqs. (53)-(54))."""
        if self.law == "extra":
            from smcspo_gym.evaluation.run import parse_agent

            return parse_agent(self.spec or "").needs_velocity
        return self.law in OBSERVER_LAWS and self.observer is None


def classical_agents(
    observers: Sequence[str] = OBSERVER_NAMES,
    tunings: Sequence[str] = TUNING_RULES,
    lambda_scales: Sequence[float] = LAMBDA_SCALES,
    feedforward: bool = True,
) -> list[FrontierAgent]:
    """Every law on every observer it accepts, per tuning rule and ``lambda_d`` factor.

    Combinations an observer does not define (Levant's under ``"bandwidth"``) are left out: see
    :func:`_supports`.
    """
    out: list[FrontierAgent] = []
    for scale in lambda_scales:
        out += [FrontierAgent("smcspo", ob, None, scale) for ob in ("spo", "so") if ob in observers]
        for law in OBSERVER_LAWS:
            out.append(FrontierAgent(law, None, None, scale))
            for ob in observers:
                out += [FrontierAgent(law, ob, t, scale) for t in tunings if _supports(ob, t)]
    if feedforward:
        out.append(FrontierAgent("smcspo-ff", "spo", None, 1.0))
    return out


def _supports(observer: str, tuning: str) -> bool:
    """Whether ``observer`` has the tuning rule ``tuning``, as its class declares (``tunings``).

    Levant's differentiator, for one, declares only ``"poles"`` (it has no bandwidth rule).
    """
    return tuning in observers.observer_class(observer).tunings


@dataclass
class FrontierResult:
    """What :func:`run_frontier` measured.

    Attributes:
        rows: One dict per condition and agent (see :func:`run_frontier`).
        conditions: The conditions run.
        seeds: The episodes' reset seeds.
        cpu_seconds: CPU time of the process over the run (``time.process_time``), s.
        wall_seconds: Wall time, s.
    """

    rows: list[dict[str, Any]]
    conditions: list[FrontierCondition]
    seeds: list[int]
    cpu_seconds: float
    wall_seconds: float

    def panel(self, label: str) -> list[dict[str, Any]]:
        """The rows of one condition."""
        return [r for r in self.rows if r["condition"] == label]
