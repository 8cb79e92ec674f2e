"""Command-line entry points: ``smcspo-eval``, ``smcspo-train`` and ``smcspo-bench``.

Each module here parses arguments only and calls into the package's logic.
"""

from __future__ import annotations

from smcspo_gym.cli._common import whole_number


def positive_int(text: str) -> int:
    """An argparse type: a whole number >= 1."""
    return whole_number(text, 1, "a positive integer")
