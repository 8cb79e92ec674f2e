"""The frontier's finished rows, kept as they arrive so that an interrupted run resumes.

``frontier-rows.jsonl`` (:data:`ROWS_FILE`, in ``smcspo-eval``'s ``--out``) holds a first line
that says which run it belongs to (the package version, the conditions and the seeds) and then
one row per line, one line per finished agent and condition, each appended whole with
:func:`smcspo_gym.io.append_line` by the parent alone. A kill loses at most the agents in
flight. ``resume=True`` keeps the rows of a file of the same run and refuses one of another run
(naming what differs), as ``smcspo-sweep`` refuses a folder of another sweep; a line cut short
by a kill at the very end of the file is dropped. Numbers are written with Python's ``repr``
(through JSON), so a resumed row is bit-identical to the row the run made.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from smcspo_gym import io as writer

__all__ = ["ROWS_FILE", "RowLog", "run_header"]

ROWS_FILE = "frontier-rows.jsonl"
#: Row fields that are numbers (or lists of numbers): ``null`` in the file is ``nan``.
_NUMBERS = ("error_norm_rms", "torque_step_norm_rms", "torque_norm_rms")
_LISTS = ("rms_error", "rms_torque_step")


def run_header(conditions: Sequence[Any], seeds: Sequence[int]) -> dict[str, Any]:
    """What a rows file's first line holds: the run its rows belong to."""
    from smcspo_gym import __version__

    return {
        "frontier_rows": 1,
        "version": __version__,
        "seeds": [int(s) for s in seeds],
        "conditions": [
            {
                "label": c.label,
                "env": c.env_id,
                "options": {k: repr(v) for k, v in c.options.items()},
                "references": [{k: repr(v) for k, v in r.items()} for r in c.references],
                "window_start_s": c.window_start,
                "samples": c.samples,
            }
            for c in conditions
        ],
    }


def _encode(row: dict[str, Any]) -> str:
    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, list):
            return [clean(v) for v in value]
        return value

    return json.dumps({k: clean(v) for k, v in row.items()}, allow_nan=False)


def _decode(line: str) -> dict[str, Any]:
    row = json.loads(line)
    for key in _NUMBERS:
        row[key] = math.nan if row.get(key) is None else float(row[key])
    for key in _LISTS:
        row[key] = [math.nan if v is None else float(v) for v in row.get(key) or []]
    return row


class RowLog:
    """A rows file: started afresh, or read back to resume (see the module docstring).

    Attributes:
        path: The file.
        rows: The rows it held when opened with ``resume=True`` (else none).

    Raises:
        ValueError: With ``resume=True``, for a file of another run or one that cannot be read.
    """

    def __init__(
        self, path: str | Path, conditions: Sequence[Any], seeds: Sequence[int], resume: bool
    ) -> None:
        self.path = Path(path)
        self.rows: list[dict[str, Any]] = []
        header = run_header(conditions, seeds)
        if resume and self.path.exists():
            self.rows = self._read(header)
            return
        writer.write_text(self.path, json.dumps(header) + "\n")

    def _read(self, header: dict[str, Any]) -> list[dict[str, Any]]:
        try:
            lines = self.path.read_text(encoding="utf-8").splitlines()
            stored = json.loads(lines[0]) if lines else None
        except (OSError, ValueError) as exc:
            raise ValueError(f"cannot resume from {self.path}: {exc}") from None
        if not isinstance(stored, dict) or stored.get("frontier_rows") != 1:
            raise ValueError(f"cannot resume from {self.path}: not a frontier rows file")
        current = json.loads(json.dumps(header))
        if stored != current:
            keys = sorted(k for k in {*stored, *current} if stored.get(k) != current.get(k))
            raise ValueError(
                f"{self.path} holds another frontier run (it differs in {', '.join(keys)}): "
                "resume it with the same settings, or drop --resume to start afresh"
            )
        rows = []
        for number, line in enumerate(lines[1:], start=2):
            try:
                rows.append(_decode(line))
            except ValueError:
                if number != len(lines):  # only the last line can be cut short by a kill
                    bad = f"cannot resume from {self.path}: line {number} is not a row"
                    raise ValueError(bad) from None
                keep = "\n".join(lines[: number - 1]) + "\n"
                writer.write_text(self.path, keep)  # drop the cut line before appending
        return rows

    def extend(self, rows: Sequence[dict[str, Any]]) -> None:
        """Append ``rows``, each one line, each durable before this returns."""
        for row in rows:
            writer.append_line(self.path, _encode(row))
