"""Env options from the command line: ``--set key=value`` as used by smcspo-eval and smcspo-train.

Values are read as Python literals where they are ones (numbers, lists, ``None``), as booleans
for ``true``/``false`` in any case, and as strings otherwise. Keys are checked against the
env's constructor so that a typo fails at once, naming the options that exist.
"""

from __future__ import annotations

import ast
import inspect
from collections.abc import Iterable
from typing import Any

from smcspo_gym.envs.tracking import ArmTrackingEnv

#: Constructor options that ``--set`` may not change: they are fixed by the env id or the agent.
RESERVED = ("robot", "render_mode", "velocity_sensor")


def env_option_names() -> list[str]:
    """The keyword options of :class:`~smcspo_gym.envs.tracking.ArmTrackingEnv` for ``--set``."""
    params = inspect.signature(ArmTrackingEnv.__init__).parameters
    return sorted(p for p in params if p not in ("self", *RESERVED))


def parse_value(text: str) -> Any:
    """A command-line value as a Python value (see the module docstring)."""
    lowered = text.strip().lower()
    if lowered in ("true", "yes", "on"):
        return True
    if lowered in ("false", "no", "off"):
        return False
    if lowered in ("none", "null"):
        return None
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_set_options(items: Iterable[str] | None) -> dict[str, Any]:
    """Parse ``key=value`` strings into env options.

    Raises:
        ValueError: For an item without ``=``, or an option the env does not have.
    """
    allowed = env_option_names()
    options: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {item!r}")
        if key not in allowed:
            raise ValueError(f"unknown env option {key!r}; options are: {', '.join(allowed)}")
        options[key] = parse_value(value)
    return options
