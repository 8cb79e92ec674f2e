"""A sweep's agents: named exactly as in ``smcspo-eval``.

:func:`resolve_agent` is ``smcspo-eval``'s own parser
(:func:`smcspo_gym.evaluation.run.parse_agent`): the classical agents, the laws on an observer
(``LAW:OBSERVER``, ``adrc``), the feedforward baselines, ``residual:PATH``, ``rl:PATH`` and
``package.module:factory`` (:mod:`smcspo_gym.factories`), so the sweep's agents are
named, checked and built as ``smcspo-eval``'s are, by the one registry
:mod:`smcspo_gym.agent_names` (a factory with a true ``velocity_sensor`` attribute gets the
tachometer in both). The sweep sits above the RL layer: importing this module imports
:mod:`smcspo_gym.rl.policies`, which registers the loaders of ``residual:PATH`` and ``rl:PATH``
in every process that runs cells (a worker, a Ray task).
"""

from __future__ import annotations

from dataclasses import dataclass

import smcspo_gym.rl.policies  # noqa: F401 - registers the residual:/rl: loaders
from smcspo_gym.evaluation.records import FACTORY_KIND, AgentSpec
from smcspo_gym.evaluation.run import parse_agent

__all__ = ["SweepAgent", "resolve_agent"]


@dataclass(frozen=True)
class SweepAgent:
    """An agent of a sweep.

    Attributes:
        label: The spec as written.
        eval_spec: The parsed ``smcspo-eval`` spec.
        velocity_sensor: Whether the agent's env has the tachometer (SMC and CTM, eqs. (53)-(54);
            a factory's ``velocity_sensor`` attribute).
    """

    label: str
    eval_spec: AgentSpec
    velocity_sensor: bool

    @property
    def classical(self) -> bool:
        """One of the suite's controllers (built from a nominal model)."""
        return self.eval_spec.classical

    @property
    def factory(self) -> bool:
        """A bring-your-own ``package.module:factory``."""
        return self.eval_spec.kind == FACTORY_KIND


def resolve_agent(text: str) -> SweepAgent:
    """Parse an agent spec as ``smcspo-eval`` does; a factory is imported and checked here.

    A factory is called in each episode's worker as ``factory(env)`` on the encoder-only env (or
    with the tachometer if the factory has ``velocity_sensor = True``), and must return an
    object with ``predict`` and optionally ``reset``.

    Raises:
        ValueError: For an unknown agent or a bad factory path.
        FileNotFoundError: For a trained policy whose model file does not exist.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"an agent must be a non-empty string, got {text!r}")
    spec = parse_agent(text.strip())
    return SweepAgent(spec.label, spec, spec.needs_velocity)
