"""A sweep's agents: named as in ``smcspo-eval``, or ``package.module:factory``.

:func:`resolve_agent` tries ``smcspo-eval``'s own parser
(:func:`smcspo_gym.evaluation.run.parse_agent`) for every name it knows (the classical agents,
``residual:PATH``, ``rl:PATH``), so the sweep's agents are built as ``smcspo-eval`` builds them;
any other ``module:name`` is a factory, imported and checked here before any work.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from smcspo_gym.evaluation.records import AgentSpec
from smcspo_gym.evaluation.run import TRAINED_PREFIXES, parse_agent

__all__ = ["SweepAgent", "load_factory", "resolve_agent"]


@dataclass(frozen=True)
class SweepAgent:
    """An agent of a sweep: an ``smcspo-eval`` spec, or a ``package.module:factory``.

    Attributes:
        label: The spec as written.
        eval_spec: The parsed ``smcspo-eval`` spec, or ``None`` for a factory.
        velocity_sensor: Whether the agent's env has the tachometer (SMC and CTM, eqs. (53)-(54);
            a factory's ``velocity_sensor`` attribute).
    """

    label: str
    eval_spec: AgentSpec | None
    velocity_sensor: bool

    @property
    def classical(self) -> bool:
        """One of the paper's controllers (built from a nominal model)."""
        return self.eval_spec is not None and self.eval_spec.classical


def load_factory(text: str) -> Any:
    """Import ``package.module:factory`` and return the callable.

    Raises:
        ValueError: For a text without ``module:name``, a module that cannot be imported, a
            missing name, or a name that is not callable.
    """
    module_name, sep, name = text.partition(":")
    if not sep or not module_name or not name:
        raise ValueError(f"agent {text!r}: a factory is written package.module:factory")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"agent {text!r}: cannot import module {module_name!r}: {exc}") from None
    factory = module
    for part in name.split("."):
        if not hasattr(factory, part):
            raise ValueError(f"agent {text!r}: module {module_name!r} has no {name!r}")
        factory = getattr(factory, part)
    if not callable(factory):
        raise ValueError(f"agent {text!r}: {name!r} is not callable (factory(env) -> agent)")
    return factory


def resolve_agent(text: str) -> SweepAgent:
    """Parse an agent spec: ``smcspo-eval``'s names first, else ``package.module:factory``.

    A factory is called in each episode's worker as ``factory(env)`` on the encoder-only env (or
    with the tachometer if the factory has ``velocity_sensor = True``), and must return an
    object with ``predict`` (SB3's protocol) and optionally ``reset``.

    Raises:
        ValueError: For an unknown agent or a bad factory path.
        FileNotFoundError: For a trained policy whose model file does not exist.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"an agent must be a non-empty string, got {text!r}")
    label = text.strip()
    kind = label.partition(":")[0]
    if ":" not in label or kind in TRAINED_PREFIXES:
        spec = parse_agent(label)
        return SweepAgent(spec.label, spec, spec.needs_velocity)
    factory = load_factory(label)
    return SweepAgent(label, None, bool(getattr(factory, "velocity_sensor", False)))
