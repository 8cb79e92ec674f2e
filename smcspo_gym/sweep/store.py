"""A sweep's folder: its spec, its episode log, and what resuming reads from them.

- ``sweep.json``: the :class:`~smcspo_gym.sweep.grid.SweepSpec` (with the package version). A
  rerun into the same folder must have the same spec; one that differs is refused (not merged),
  naming what differs, so that one folder holds one sweep and its summary means one thing.
  How the sweep runs (backend, workers) and what is drawn are not part of it.
- ``episodes.csv``: one row per episode, appended with :func:`smcspo_gym.io.append_line` (one
  ``write`` of one line on an ``O_APPEND`` descriptor, fsync-ed) by the parent only, as each
  row arrives. A kill loses at most the episodes in flight; a line cut short by a crash at the
  very end of the file is dropped (rewritten atomically) when the sweep resumes.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from smcspo_gym import io as writer

__all__ = ["EPISODES", "SPEC", "EpisodeLog", "SpecMismatchError", "check_spec", "row_line"]

SPEC = "sweep.json"
EPISODES = "episodes.csv"


class SpecMismatchError(ValueError):
    """The folder holds another sweep."""


def check_spec(folder: Path, spec: Mapping[str, Any]) -> bool:
    """Store ``spec`` in ``folder/sweep.json``, or check it against the stored one.

    Returns:
        Whether the folder already held this sweep.

    Raises:
        SpecMismatchError: If the folder holds another sweep (or an episode log without a spec).
    """
    path = folder / SPEC
    if not path.exists():
        if (folder / EPISODES).exists():
            raise SpecMismatchError(
                f"{folder} has an {EPISODES} but no {SPEC}: not a sweep folder of this version; "
                "use another --out"
            )
        writer.write_json(path, dict(spec))
        return False
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SpecMismatchError(f"cannot read {path}: {exc}") from None
    current = json.loads(json.dumps(dict(spec)))
    if stored != current:
        keys = sorted(k for k in {*stored, *current} if stored.get(k) != current.get(k))
        raise SpecMismatchError(
            f"{folder} holds another sweep ({SPEC} differs in: {', '.join(keys)}); a rerun "
            "resumes only the same spec: use another --out, or the stored spec"
        )
    return True


def _text(value: Any) -> str:
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def row_line(row: Mapping[str, Any], columns: Sequence[str]) -> str:
    """One CSV line (no line break) of ``row`` in ``columns``; floats as ``repr`` (exact)."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="").writerow([_text(row.get(c, "")) for c in columns])
    return buffer.getvalue()


class EpisodeLog:
    """``episodes.csv``: read what is there, append each new row once."""

    def __init__(self, folder: Path, columns: Sequence[str]) -> None:
        self.path = folder / EPISODES
        self.columns = list(columns)
        self.rows: list[dict[str, str]] = []
        self._load()

    def _load(self) -> None:
        if not self.path.exists() or self.path.stat().st_size == 0:
            writer.write_text(self.path, ",".join(self.columns) + "\n")
            return
        text = self.path.read_text(encoding="utf-8")
        if not text.endswith("\n"):  # a line cut short by a crash: drop it
            text = text[: text.rfind("\n") + 1]
            writer.write_text(self.path, text)
        reader = csv.DictReader(io.StringIO(text))
        if reader.fieldnames != self.columns:
            raise SpecMismatchError(
                f"{self.path} has other columns than this sweep's; use another --out"
            )
        self.rows = list(reader)

    @property
    def keys(self) -> set[str]:
        """The keys of the cells already recorded."""
        return {row["key"] for row in self.rows}

    def append(self, row: Mapping[str, Any]) -> None:
        """Append one row atomically (one line), and keep it (as text, as read back)."""
        line = row_line(row, self.columns)
        writer.append_line(self.path, line)
        self.rows.append(next(csv.DictReader(io.StringIO(line), fieldnames=self.columns)))
