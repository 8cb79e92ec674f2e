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

A trained agent's cells are keyed by the content of its model (:func:`model_digest`), not by
its path alone, so that a model retrained at the same path is run again.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import smcspo_gym.rl.policies  # noqa: F401 - registers the residual:/rl: loaders
from smcspo_gym.evaluation.records import FACTORY_KIND, AgentSpec
from smcspo_gym.evaluation.run import TRAINED_PREFIXES, parse_agent

__all__ = ["SweepAgent", "model_digest", "resolve_agent"]


def model_digest(path: str) -> str:
    """The SHA-256 of a trained agent's files: its ``model.zip`` and the ``config.json`` beside it.

    ``path`` is what ``residual:PATH`` or ``rl:PATH`` names: the model file or its run folder
    (:func:`smcspo_gym.rl.run_dir.resolve_model_path`). The config is part of it because it
    chooses the residual wrapper and its settings. A missing ``config.json`` hashes as absent
    (loading the model then fails, as a failed row).

    Raises:
        FileNotFoundError: If there is no model file at ``path``.
    """
    import os

    from smcspo_gym.rl.run_dir import CONFIG_NAME, MODEL_NAME

    model = os.path.join(path, MODEL_NAME) if os.path.isdir(path) else path
    if not os.path.isfile(model):
        raise FileNotFoundError(f"no trained model at {model}")
    config = os.path.join(os.path.dirname(os.path.abspath(model)), CONFIG_NAME)
    digest = hashlib.sha256()
    for name, file in ((b"model", model), (b"config", config)):
        digest.update(name + b"\0")
        if os.path.isfile(file):
            with open(file, "rb") as handle:
                while block := handle.read(1 << 20):
                    digest.update(block)
        digest.update(b"\0")
    return digest.hexdigest()


@dataclass(frozen=True)
class SweepAgent:
    """An agent of a sweep.

    Attributes:
        label: The spec as written.
        eval_spec: The parsed ``smcspo-eval`` spec.
        velocity_sensor: Whether the agent's env has the tachometer (SMC and CTM, eqs. (53)-(54);
            a factory's ``velocity_sensor`` attribute).
        model: A trained agent's :func:`model_digest` (read when the spec is resolved), else
            ``None``.
    """

    label: str
    eval_spec: AgentSpec
    velocity_sensor: bool
    model: str | None = None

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
    model = model_digest(spec.path) if spec.kind in TRAINED_PREFIXES and spec.path else None
    return SweepAgent(spec.label, spec, spec.needs_velocity, model)
