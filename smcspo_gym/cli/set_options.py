"""``--set key=value``: env options from the command line, checked against ``OPTIONS``.

Used by ``smcspo-eval``, ``smcspo-sweep`` and ``smcspo-train``; the values are read by
:func:`smcspo_gym.envs.options.parse_value`, the keys named by
:func:`~smcspo_gym.envs.options.env_option_names`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from smcspo_gym.envs.options import env_option_names, parse_value, unknown_option_message


def parse_set_options(items: Iterable[str] | None) -> dict[str, Any]:
    """Parse ``key=value`` strings into env options, the keys checked against the table.

    The keys are :data:`smcspo_gym.envs.options.OPTIONS`' that ``--set`` may change.

    Raises:
        ValueError: For an item without ``=``, an option the env does not have, or an option
            given twice (which of the two was meant is not for the parser to guess).
    """
    allowed = env_option_names()
    options: dict[str, Any] = {}
    given: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {item!r}")
        if key not in allowed:
            raise ValueError(unknown_option_message(key))
        if key in given:
            raise ValueError(
                f"--set gives {key!r} twice ({given[key]!r} and {item!r}): give each option once"
            )
        given[key] = item
        options[key] = parse_value(value)
    return options


__all__ = ["parse_set_options"]
