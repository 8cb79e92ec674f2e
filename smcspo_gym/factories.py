"""Bring your own agent: ``smcspo-eval --agents package.module:factory``.

``factory(env)`` is called once per env with the gym env the agent will run on (the
evaluation's condition, position-only: the observation is ``[q, q_ref, qd_ref, qdd_ref]``, the
measured ``q`` from the encoders) and returns the agent: an object with

- ``predict(observation)``, returning the torques (N*m), or SB3's
  ``predict(observation, state=None, episode_start=None, deterministic=True)`` returning
  ``(torques, state)``: both are accepted (:class:`FactoryAgent` adapts the first);
- optionally ``reset()``, called at the start of each episode;
- optionally ``estimate``, with ``qd_hat`` (and ``q_hat``, ``perturbation_hat``, ``s_hat``),
  recorded per step as for the built-in observer agents, and ``lambda_d``.

The module is imported with the current folder on ``sys.path`` (as ``python -m`` would), so a
module beside where ``smcspo-eval`` is run is found. Importing it runs its code: name only
modules you trust. Every failure (the spec, the import, the attribute, the call, what it
returns) is a :class:`ValueError` that names the agent spec and the fault, raised before any
episode runs.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from agents.observers import Estimate

_NAME = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


def is_factory_spec(text: str) -> bool:
    """Whether ``text`` looks like ``package.module:factory`` (two dotted Python names)."""
    module, sep, attr = text.partition(":")
    return bool(sep) and bool(_NAME.match(module)) and bool(_NAME.match(attr))


def resolve_factory(text: str) -> Callable[[Any], Any]:
    """Import ``package.module`` and return its ``factory`` (a dotted attribute path allowed).

    Raises:
        ValueError: For a spec that is not ``module:attribute``, a module that cannot be
            imported (or raises on import), a missing attribute, or one that is not callable.
    """
    if not is_factory_spec(text):
        raise ValueError(
            f"agent {text!r} is not MODULE:FACTORY (e.g. mypackage.agents:make_agent, two dotted "
            "Python names)"
        )
    module_name, _, attr_path = text.partition(":")
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.append(cwd)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"agent {text!r}: cannot import module {module_name!r}: {exc}") from exc
    except Exception as exc:  # the user's module raised while importing
        raise ValueError(
            f"agent {text!r}: importing module {module_name!r} raised {type(exc).__name__}: {exc}"
        ) from exc
    finally:
        if added and cwd in sys.path:
            sys.path.remove(cwd)
    target: Any = module
    for part in attr_path.split("."):
        if not hasattr(target, part):
            raise ValueError(
                f"agent {text!r}: module {module_name!r} has no attribute {attr_path!r}"
            )
        target = getattr(target, part)
    if not callable(target):
        raise ValueError(
            f"agent {text!r}: {module_name}.{attr_path} is a {type(target).__name__}, not a "
            "callable factory(env)"
        )
    return target


def _takes_sb3_keywords(predict: Callable[..., Any]) -> bool:
    try:
        params = inspect.signature(predict).parameters
    except (TypeError, ValueError):
        return True
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return True
    return {"state", "episode_start", "deterministic"} <= set(params)


class FactoryAgent:
    """A user's agent behind SB3's ``predict`` protocol (as ``run_episode`` calls it).

    Args:
        agent: What the factory returned (it has a callable ``predict``).
        label: The agent spec, for messages.
    """

    def __init__(self, agent: Any, label: str) -> None:
        self.agent = agent
        self.label = label
        self._sb3 = _takes_sb3_keywords(agent.predict)

    @property
    def lambda_d(self) -> Any:
        """The agent's ``lambda_d``, if it has one."""
        return getattr(self.agent, "lambda_d", None)

    def reset(self) -> None:
        """The agent's ``reset()``, if it has one."""
        reset = getattr(self.agent, "reset", None)
        if callable(reset):
            reset()

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """The agent's torques and recurrent state (``state`` unchanged for a plain predict)."""
        if self._sb3:
            out = self.agent.predict(
                observation, state=state, episode_start=episode_start, deterministic=deterministic
            )
        else:
            out = self.agent.predict(observation)
        if isinstance(out, tuple) and len(out) == 2:
            return out[0], out[1]
        return out, state

    @property
    def estimate(self) -> Estimate | None:
        """The agent's ``estimate`` as an :class:`~agents.observers.Estimate`, if it has one."""
        est = getattr(self.agent, "estimate", None)
        if est is None or getattr(est, "qd_hat", None) is None:
            return None
        return Estimate(
            getattr(est, "q_hat", None),  # type: ignore[arg-type]
            est.qd_hat,
            getattr(est, "perturbation_hat", None),  # type: ignore[arg-type]
            getattr(est, "s_hat", None),
        )


def build_agent(text: str, env: Any) -> FactoryAgent:
    """``factory(env)`` for the spec ``text``, checked, behind :class:`FactoryAgent`.

    Raises:
        ValueError: See :func:`resolve_factory`; also if the factory raises, or returns
            something without a callable ``predict``.
    """
    factory = resolve_factory(text)
    try:
        agent = factory(env)
    except Exception as exc:
        raise ValueError(f"agent {text!r}: the factory raised {type(exc).__name__}: {exc}") from exc
    if not callable(getattr(agent, "predict", None)):
        raise ValueError(
            f"agent {text!r}: the factory returned {type(agent).__name__} {agent!r:.80}, which has "
            "no callable predict(observation)"
        )
    return FactoryAgent(agent, text)
