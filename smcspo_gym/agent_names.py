"""The one registry of agent names and what each needs: every CLI, help text and doc reads it.

An agent is named by a spec string. :data:`AGENT_NAMES` lists every name and pattern, once,
with what it needs:

- ``velocity``: whether its env gets the tachometer (``velocity_sensor=True``): SMC and CTM
  read measured velocity (eqs. (53)-(54)); SMCSPO and the laws on an observer are
  position-only; a ``MODULE:FACTORY`` says so itself with a true ``velocity_sensor``
  attribute on its factory (:func:`needs_velocity`); a trained policy's env is the one its
  ``config.json`` records;
- ``calibration``: ``smcspo-ff`` identifies its Coulomb levels in one calibration episode
  (:mod:`smcspo_gym.evaluation.calibration`);
- ``loads_file``: ``residual:PATH`` and ``rl:PATH`` load a model written by ``smcspo-train``;
- ``pattern``: ``LAW:OBSERVER`` (every name of :data:`agents.observers.NAMES`) and
  ``MODULE:FACTORY`` (:mod:`smcspo_gym.factories`) stand for many names;
- ``base_refusal``: ``None`` where the agent can be the base a residual policy learns on
  (``smcspo-train --base``), else why not.

``smcspo-eval``, ``smcspo-sweep`` and ``smcspo-train --base`` parse their agents here
(:func:`lookup`), their ``--help`` is :func:`agent_help` / :func:`base_help`, and the docs'
table is :func:`agent_names_markdown`, so they cannot disagree.

**Loaders are handed down, not reached up for.** This module sits low (it imports only
``agents`` and :mod:`smcspo_gym.factories`). The trained policies are loaded by the RL layer,
which registers a :class:`TrainedLoader` for each of ``residual`` and ``rl`` when
:mod:`smcspo_gym.rl.policies` is imported (:func:`register_loader`); ``smcspo-eval`` and the
sweep import it. A ``residual:PATH`` named before any loader is registered is refused with a
message that says to import :mod:`smcspo_gym.rl.policies`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from agents import CTM, SMC, SMCSPO, FiniteDifferencePD
from agents.observers import NAMES as OBSERVER_NAMES

__all__ = [
    "AGENT_NAMES",
    "BASELINE_AGENTS",
    "CLASSICAL_AGENTS",
    "FACTORY_KIND",
    "FEEDFORWARD_AGENTS",
    "LAWS",
    "OBSERVER_AGENTS",
    "TRAINED_PREFIXES",
    "TRAINED_REFUSAL",
    "AgentName",
    "TrainedLoader",
    "agent_help",
    "agent_names_markdown",
    "base_help",
    "base_names",
    "base_refusal",
    "loader",
    "lookup",
    "needs_velocity",
    "register_loader",
]

#: The paper's classical agents: spec -> (controller class, ``from_env`` keywords).
CLASSICAL_AGENTS: dict[str, tuple[type, dict[str, Any]]] = {
    "smcspo": (SMCSPO, {}),
    "smcspo-so": (SMCSPO, {"observer": "so"}),
    "smc": (SMC, {}),
    "ctm": (CTM, {}),
}
#: The naive baselines, opt-in (not in ``smcspo-eval``'s default agents): ``pd-fd``, a PD law on
#: finite-differenced positions with no model and no observer (:mod:`agents.baselines`), the 0
#: anchor of the ``track-v1`` benchmark score.
BASELINE_AGENTS: dict[str, tuple[type, dict[str, Any]]] = {"pd-fd": (FiniteDifferencePD, {})}
#: The laws that take ``:OBSERVER``.
LAWS = ("smc", "ctm")
#: The laws on an observer, position-only: ``LAW:OBSERVER`` for SMC (eq. (53)) and
#: CTM (eq. (54)) on every observer of :data:`agents.observers.NAMES`; ``adrc`` is ``ctm:eso``.
OBSERVER_AGENTS: dict[str, tuple[type, dict[str, Any]]] = {
    **{
        f"{law}:{name}": (cls, {"observer": name})
        for law, cls in (("smc", SMC), ("ctm", CTM))
        for name in OBSERVER_NAMES
    },
    "adrc": (CTM, {"observer": "eso"}),
}
#: SMCSPO plus a Coulomb feedforward (:mod:`smcspo_gym.evaluation.calibration`), opt-in:
#: ``smcspo-ff`` with levels identified from one calibration episode, and ``smcspo-ff-oracle``
#: with the plant's true levels, an oracle (an upper reference, not a rival).
FEEDFORWARD_AGENTS = ("smcspo-ff", "smcspo-ff-oracle")
#: Prefixes of trained-policy specs, ``PREFIX:PATH``.
TRAINED_PREFIXES = ("residual", "rl")
#: The kind of a bring-your-own agent, ``MODULE:FACTORY`` (its spec is the path).
FACTORY_KIND = "factory"

#: Why a trained policy is no ``smcspo-train --base``.
TRAINED_REFUSAL = (
    "a trained policy is not a base: a residual learns on a fixed classical controller, and "
    "stacking it on another trained policy would train on that policy's own mistakes"
)


@dataclass(frozen=True)
class AgentName:
    """One agent name (or pattern) and what it needs.

    Attributes:
        name: The name as written (``smcspo``) or its pattern (``LAW:OBSERVER``).
        kind: ``classical``, ``observer``, ``feedforward``, ``trained`` or ``factory``.
        summary: One line for the help texts and the docs.
        velocity: Whether its env gets the tachometer; ``None`` where the agent decides (a
            factory's ``velocity_sensor`` attribute, a trained policy's ``config.json``).
        calibration: Whether it identifies something in a calibration episode first.
        loads_file: Whether it loads a model file (``PATH``).
        pattern: Whether ``name`` is a pattern standing for many names.
        base_refusal: ``None`` if it can be ``smcspo-train --base``, else why not.
    """

    name: str
    kind: str
    summary: str
    velocity: bool | None = False
    calibration: bool = False
    loads_file: bool = False
    pattern: bool = False
    base_refusal: str | None = None


#: Every agent name and pattern, in the order the help texts list them.
AGENT_NAMES: tuple[AgentName, ...] = (
    AgentName("smcspo", "classical", "SMCSPO, eqs. (21)-(37), on the encoders only"),
    AgentName("smcspo-so", "classical", "SMCSPO on the sliding observer of eq. (15)"),
    AgentName("smc", "classical", "SMC, eq. (53), on measured velocity", velocity=True),
    AgentName("ctm", "classical", "the computed-torque method, eq. (54)", velocity=True),
    AgentName(
        "LAW:OBSERVER",
        "observer",
        f"SMC or CTM on an observer's velocity ({', '.join(OBSERVER_NAMES)}), e.g. smc:eso",
        pattern=True,
    ),
    AgentName("adrc", "observer", "ADRC: CTM on the extended state observer (ctm:eso)"),
    AgentName(
        "smcspo-ff",
        "feedforward",
        "SMCSPO plus the Coulomb feedforward it identifies in one calibration episode",
        calibration=True,
    ),
    AgentName(
        "smcspo-ff-oracle",
        "feedforward",
        "SMCSPO plus the plant's true Coulomb levels (an oracle, a reference)",
        base_refusal=(
            "an oracle reads the plant's true friction levels, which no deployed controller "
            "knows, so a residual trained on it could not be used; use smcspo-ff (the levels "
            "one calibration episode identifies)"
        ),
    ),
    AgentName(
        "pd-fd",
        "classical",
        "PD on finite-differenced positions, gains from lambda_d; no model, no observer (the "
        "benchmark's 0 anchor)",
    ),
    AgentName(
        "residual:PATH",
        "trained",
        "a residual policy written by smcspo-train (its model.zip or run folder)",
        velocity=None,
        loads_file=True,
        pattern=True,
        base_refusal=TRAINED_REFUSAL,
    ),
    AgentName(
        "rl:PATH",
        "trained",
        "a pure-RL policy written by smcspo-train --no-residual",
        velocity=None,
        loads_file=True,
        pattern=True,
        base_refusal=TRAINED_REFUSAL,
    ),
    AgentName(
        "MODULE:FACTORY",
        "factory",
        "bring your own: factory(env) returns the agent (velocity_sensor = True on the "
        "factory gives it the tachometer); imports that module: name only code you trust",
        velocity=None,
        pattern=True,
    ),
)

_BY_NAME = {entry.name: entry for entry in AGENT_NAMES}


def _known() -> str:
    return ", ".join(entry.name for entry in AGENT_NAMES)


def lookup(text: str) -> tuple[AgentName, str | None]:
    """The registry entry the spec ``text`` names, and its argument (``PATH``, the factory).

    A ``MODULE:FACTORY`` is imported and checked here; a ``PREFIX:PATH`` must exist, and is
    checked by its registered loader (a pure-RL model named ``residual:``, ...).

    Raises:
        ValueError: For an unknown name or observer, a bad factory, a model of the other kind,
            or a trained policy whose loader is not registered.
        FileNotFoundError: For a trained policy whose model file does not exist.
    """
    name = text.strip() if isinstance(text, str) else text
    if not isinstance(name, str) or not name:
        raise ValueError(f"an agent must be a non-empty string, got {text!r}")
    if name in CLASSICAL_AGENTS or name in BASELINE_AGENTS or name in FEEDFORWARD_AGENTS:
        return _BY_NAME[name], None
    if name == "adrc":
        return _BY_NAME[name], None
    if name in OBSERVER_AGENTS:
        return _BY_NAME["LAW:OBSERVER"], name
    kind, sep, arg = name.partition(":")
    if sep and kind in TRAINED_PREFIXES and arg:
        if not Path(arg).exists():
            raise FileNotFoundError(f"model file not found for agent {name!r}: {arg}")
        loader(kind, name).check(arg)
        return _BY_NAME[f"{kind}:PATH"], arg
    if sep and kind in LAWS:
        raise ValueError(
            f"unknown observer {arg!r} in agent {name!r}: choose one of {OBSERVER_NAMES}"
        )
    from smcspo_gym.factories import is_factory_spec, resolve_factory

    if is_factory_spec(name):
        resolve_factory(name)  # a bad module or attribute fails here, before any episode
        return _BY_NAME["MODULE:FACTORY"], name
    raise ValueError(f"unknown agent {text!r}; agents are: {_known()}")


def needs_velocity(text: str) -> bool:
    """Whether the agent ``text``'s env gets the tachometer (``velocity_sensor=True``).

    SMC and CTM (eqs. (53)-(54)); a ``MODULE:FACTORY`` whose factory has a true
    ``velocity_sensor`` attribute. A trained policy's loader makes its own env (False here).

    Raises:
        ValueError, FileNotFoundError: As :func:`lookup`.
    """
    entry, arg = lookup(text)
    if entry.kind == FACTORY_KIND:
        from smcspo_gym.factories import resolve_factory

        return bool(getattr(resolve_factory(str(arg)), "velocity_sensor", False))
    return bool(entry.velocity)


def base_refusal(text: str) -> str | None:
    """Why ``text`` cannot be the base of a residual policy, or ``None`` if it can.

    Raises:
        ValueError, FileNotFoundError: As :func:`lookup`, for a name that is no agent.
    """
    return lookup(text)[0].base_refusal


def base_names() -> tuple[str, ...]:
    """The names and patterns ``smcspo-train --base`` accepts, in the registry's order."""
    return tuple(e.name for e in AGENT_NAMES if e.base_refusal is None)


# ---------------------------------------------------------------------------------- loaders
class TrainedLoader(Protocol):
    """What the RL layer registers for a trained-policy prefix (``residual``, ``rl``)."""

    def check(self, path: str) -> None:
        """Raise ValueError if ``path`` is not a model of this prefix's kind (cheap: no load)."""

    def load(self, path: str, env_id: str, env_kwargs: dict[str, Any]) -> tuple[Any, Any]:
        """``(env, predictor)``: the env the policy acts in, and the policy."""

    def env_id(self, path: str) -> str | None:
        """The env the policy was trained on (its run's record), or ``None`` if it names none."""


_LOADERS: dict[str, TrainedLoader] = {}


def register_loader(prefix: str, trained_loader: TrainedLoader) -> None:
    """Register the loader of ``PREFIX:PATH`` (called by :mod:`smcspo_gym.rl.policies`).

    Raises:
        ValueError: For a prefix that is not one of :data:`TRAINED_PREFIXES`.
    """
    if prefix not in TRAINED_PREFIXES:
        raise ValueError(f"no agent prefix {prefix!r}; prefixes are: {TRAINED_PREFIXES}")
    _LOADERS[prefix] = trained_loader


def loader(prefix: str, label: str | None = None) -> TrainedLoader:
    """The registered loader of ``PREFIX:PATH``.

    Raises:
        ValueError: If none is registered (the RL layer was not imported).
    """
    if prefix not in _LOADERS:
        raise ValueError(
            f"agent {label or prefix + ':PATH'!r}: no loader is registered for {prefix}:PATH; "
            "import smcspo_gym.rl.policies first (it registers the trained-policy loaders; "
            "smcspo-eval and smcspo-sweep do)"
        )
    return _LOADERS[prefix]


# ---------------------------------------------------------------------------------- texts
def agent_help(defaults: tuple[str, ...] | list[str] = ()) -> str:
    """The ``--agents`` help of every CLI: each name of the registry, and the defaults."""
    names = []
    for entry in AGENT_NAMES:
        if entry.name == "LAW:OBSERVER":
            names.append("LAW:OBSERVER (smc:eso, ctm:dob, ...)")
        elif entry.name == "smcspo-ff-oracle":
            names.append("smcspo-ff-oracle (an oracle: the plant's true friction levels)")
        else:
            names.append(entry.name)
    text = ", ".join(names)
    if defaults:
        text += f" (default: {' '.join(defaults)})"
    return (
        text + "; a PATH's model.zip is partly pickled: it is loaded without unpickling (see "
        "docs/residual-rl.md), but use only model files you trust; MODULE:FACTORY imports and "
        "runs that module: name only code you trust"
    )


def base_help(default: str) -> str:
    """The ``smcspo-train --base`` help: the names the registry allows as a base."""
    velocity = [e.name for e in AGENT_NAMES if e.velocity and e.base_refusal is None]
    refused = [e.name for e in AGENT_NAMES if e.base_refusal is not None]
    return (
        f"the controller the residual learns on top of (default {default}): "
        f"{', '.join(base_names())}; {' and '.join(velocity)} read the tachometer, which their "
        "env then gets; MODULE:FACTORY imports and runs that module (name only code you trust). "
        f"Not a base: {', '.join(refused)}"
    )


def agent_names_markdown() -> str:
    """The registry as a Markdown table (for the docs; the MkDocs hook can call this)."""

    def mark(value: bool | None, decided_by: str = "its own") -> str:
        return "yes" if value else ("no" if value is not None else decided_by)

    rows = [
        "| agent | what it is | tachometer | calibration | loads a file | `smcspo-train --base` |",
        "|---|---|---|---|---|---|",
    ]
    for e in AGENT_NAMES:
        decided = "its factory's `velocity_sensor`" if e.kind == FACTORY_KIND else "its config.json"
        base = "yes" if e.base_refusal is None else f"no: {e.base_refusal}"
        rows.append(
            f"| `{e.name}` | {e.summary} | {mark(e.velocity, decided)} | "
            f"{mark(e.calibration)} | {mark(e.loads_file)} | {base} |"
        )
    return "\n".join(rows) + "\n"
