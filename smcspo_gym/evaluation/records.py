"""What an evaluation runs and what it records: agent specs, conditions, runs, and their records.

- the keys: :class:`AgentSpec` (an agent spec string, parsed), :class:`Condition` (an env id and
  its options) and :class:`Run` (one agent on one condition);
- the records: :class:`Table` (one env and nominal model), :class:`Claim` (one "paper vs
  measured" line) and :class:`Evaluation`, which holds them all, with the episode records
  :class:`~smcspo_gym.episodes.Trace` (one episode) and :class:`~smcspo_gym.episodes.Summary`
  (a run's metrics) that :mod:`smcspo_gym.episodes` defines and fills (re-exported here, with
  :func:`~smcspo_gym.episodes.rms` and :func:`~smcspo_gym.episodes.window_mask`).

:mod:`smcspo_gym.evaluation.run` fills these records; :mod:`~smcspo_gym.evaluation.claims`,
:mod:`~smcspo_gym.evaluation.report` and :mod:`~smcspo_gym.evaluation.figures` read them.
This module imports none of them, so data flows one way.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from smcspo_gym import ALL_ENV_IDS
from smcspo_gym.agent_names import (  # the one registry of agent names
    BASELINE_AGENTS,
    CLASSICAL_AGENTS,
    FACTORY_KIND,
    FEEDFORWARD_AGENTS,
    OBSERVER_AGENTS,
    TRAINED_PREFIXES,
)
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.episodes import Summary, Trace, rms, window_mask

__all__ = [
    "BASELINE_AGENTS",
    "CLASSICAL_AGENTS",
    "FACTORY_KIND",
    "OBSERVER_AGENTS",
    "FEEDFORWARD_AGENTS",
    "REFERENCE_AGENT",
    "AgentSpec",
    "Claim",
    "Condition",
    "Evaluation",
    "Run",
    "RunRecords",
    "Summary",
    "Table",
    "Trace",
    "rms",
    "window_mask",
]

#: The reference agent of the ratio column.
REFERENCE_AGENT = "smcspo"


# ---------------------------------------------------------------------------------- agent specs
@dataclass(frozen=True)
class AgentSpec:
    """A parsed agent spec.

    Attributes:
        kind: A name of :data:`smcspo_gym.agent_names.AGENT_NAMES` (``smcspo``, ``smc:eso``,
            ``smcspo-ff``, ...), ``residual``, ``rl`` or ``factory``.
        path: Model file of a trained policy, else ``None``.
        loader: A trained policy's loader, handed down by the layer that registered it
            (:func:`smcspo_gym.agent_names.loader`); it travels with the spec, so a worker
            process that unpickles the spec imports the loader's module too. Not part of the
            spec's identity.
    """

    kind: str
    path: str | None = None
    loader: Any = field(default=None, compare=False, repr=False)

    @property
    def label(self) -> str:
        """The spec as written: ``smcspo`` or ``residual:PATH``."""
        if self.kind == FACTORY_KIND and self.path is not None:
            return self.path
        return self.kind if self.path is None else f"{self.kind}:{self.path}"

    @property
    def classical(self) -> bool:
        """Whether this is a classical controller (built from a nominal model)."""
        return (
            self.kind in CLASSICAL_AGENTS
            or self.kind in BASELINE_AGENTS
            or self.kind in OBSERVER_AGENTS
            or self.kind in FEEDFORWARD_AGENTS
        )

    @property
    def needs_velocity(self) -> bool:
        """Whether the agent's env gets the tachometer, as the registry says.

        SMC and CTM read it, eqs. (53)-(54); SMCSPO and the laws on an observer use positions
        only; a ``MODULE:FACTORY`` whose factory has ``velocity_sensor = True`` gets it
        (:func:`smcspo_gym.agent_names.needs_velocity`). A trained policy's loader makes its
        own env.
        """
        if self.kind in TRAINED_PREFIXES:
            return False
        from smcspo_gym.agent_names import needs_velocity

        return needs_velocity(self.label)


# ---------------------------------------------------------------------------------- conditions
def _frozen(value: Any) -> Any:
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_frozen(v) for v in value)
    if isinstance(value, Mapping):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    return value


@dataclass(frozen=True)
class Condition:
    """An env id and its options, hashable. Build with :meth:`of`."""

    env_id: str
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, env_id: str, options: Mapping[str, Any] | None = None) -> Condition:
        """The canonical condition: unset or ``None`` ``coulomb_friction`` is the robot's default.

        Raises:
            ValueError: For an env id that is not one of :data:`smcspo_gym.ALL_ENV_IDS`.
        """
        if env_id not in ALL_ENV_IDS:
            raise ValueError(f"unknown env {env_id!r}; envs are: {', '.join(ALL_ENV_IDS)}")
        opts = dict(options or {})
        if opts.get("coulomb_friction") is None:
            robot = gym.spec(env_id).kwargs["robot"]
            opts["coulomb_friction"] = ROBOTS[robot].coulomb_default
        return cls(env_id, tuple(sorted((k, _frozen(v)) for k, v in opts.items())))

    @property
    def kwargs(self) -> dict[str, Any]:
        """The options as ``gym.make`` keywords."""
        return dict(self.options)

    def with_options(self, **changes: Any) -> Condition:
        """The same env with some options changed."""
        return Condition.of(self.env_id, {**self.kwargs, **changes})


@dataclass(frozen=True)
class Run:
    """One agent on one condition (over all seeds); ``nominal`` is ``None`` for trained policies."""

    condition: Condition
    agent: AgentSpec
    nominal: str | None

    @property
    def key(self) -> str:
        """The agent's key in a table: the spec, with ``[nominal]`` unless it is ``paper``."""
        if self.nominal in (None, "paper"):
            return self.agent.label
        return f"{self.agent.label}[{self.nominal}]"


# ---------------------------------------------------------------------------------- records
@dataclass
class Table:
    """One env and nominal model: a row per agent."""

    condition: Condition
    nominal: str
    runs: list[Run]


@dataclass
class Claim:
    """One "paper vs measured" line.

    Attributes:
        id: Stable identifier, e.g. ``order_of_magnitude/no_coulomb/paper``.
        section: Where the paper makes the claim.
        statement: The claim, in the paper's terms.
        condition: The env condition measured.
        paper: The paper's figure.
        measured: The measured figure, formatted.
        reproduced: ``True``/``False``, or ``None`` if it could not be measured.
        values: The numbers behind ``measured`` (SI units), for results.json.
    """

    id: str
    section: str
    statement: str
    condition: str
    paper: str
    measured: str
    reproduced: bool | None
    values: dict[str, Any] = field(default_factory=dict)


class RunRecords(Protocol):
    """What an :class:`Evaluation` reads from the runner behind it (``evaluation.Runner``)."""

    traces: dict[Run, list[Trace]]
    summaries: dict[Run, Summary]

    def sensing(self, run: Run) -> str:
        """What a run measured: ``encoder`` or ``ideal position``, ``+tachometer`` if read."""
        ...


@dataclass
class Evaluation:
    """Everything a run of :func:`smcspo_gym.evaluation.evaluate` produced."""

    tables: list[Table]
    claims: list[Claim]
    runner: RunRecords
    env_info: dict[str, dict[str, Any]]
    seeds: list[int]
    window_start: float
    agents: list[str]
    #: Measurements beyond the runs, by name: ``"eq47"``, the lambda_d sweep of
    #: :func:`smcspo_gym.evaluation.claims.eq47_sweep` (a list of ``Eq47Point``).
    sweeps: dict[str, Any] = field(default_factory=dict)
    #: The runs whose agent raised during an episode (``{env, agent, nominal, seed, error}``),
    #: left out of the tables; ``smcspo-eval`` writes the others and exits with status 1.
    errors: list[dict[str, Any]] = field(default_factory=list)

    def summary(self, run: Run) -> Summary:
        """The metrics of a run."""
        return self.runner.summaries[run]

    def traces(self, run: Run) -> list[Trace]:
        """The episodes of a run."""
        return self.runner.traces[run]

    def find(self, env_id: str, agent: str, nominal: str | None = None) -> Run | None:
        """The run of ``agent`` in the table of ``env_id`` and ``nominal`` (default: the first)."""
        for table in self.tables:
            if table.condition.env_id == env_id and nominal in (None, table.nominal):
                for run in table.runs:
                    if run.agent.label == agent:
                        return run
        return None

    def reference(self, table: Table) -> Run | None:
        """The run whose error is the table's ratio baseline: SMCSPO's, or ``None`` without it."""
        return next((r for r in table.runs if r.agent.kind == REFERENCE_AGENT), None)

    def ratio(self, run: Run, table: Table) -> float | None:
        """``run``'s RMS error norm over SMCSPO's in the same table.

        ``None`` without SMCSPO, and when either run has an episode that ended early: an
        episode cut short has fewer, earlier samples, so its error says nothing of how well it
        tracks, and it is neither scored nor the baseline (:meth:`ratio_note` says why).
        """
        ref = self.reference(table)
        if ref is None or self.summary(run).failures or self.summary(ref).failures:
            return None
        return self.summary(run).error_norm_rms / self.summary(ref).error_norm_rms

    def ratio_note(self, run: Run, table: Table) -> str | None:
        """Why ``run`` has no ratio: ``"failed: REASON"``, its baseline's failure, or ``None``."""
        own = self.summary(run).failures
        if own:
            return f"failed: {own[0]}"
        ref = self.reference(table)
        if ref is not None and self.summary(ref).failures:
            return f"no ratio: {ref.key} ended early ({self.summary(ref).failures[0]})"
        return None
