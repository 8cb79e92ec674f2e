"""What a training run cost: ``budget.json`` in its run folder (steps, wall and CPU time, machine).

Every session of ``smcspo-train`` (the first, and each ``--resume``) appends one record: the
agent steps it started and ended at, its wall time and the CPU time of its process (both over
building the model and training, not the final evaluation), whether it was interrupted, and the
machine (CPU, cores, load average at its end, platform, Python). The totals add up every
session, steps redone after a resume from an earlier checkpoint included: they are what the
run cost, not the least it could have. ``smcspo-score run residual:PATH`` puts them in the
entry's manifest (:func:`smcspo_gym.benchmark.entry.trained_details`).
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
from pathlib import Path
from typing import Any

from smcspo_gym import io

__all__ = ["BUDGET_NAME", "machine_record", "read_budget", "record_session"]

BUDGET_NAME = "budget.json"


def machine_record() -> dict[str, Any]:
    """The machine a session ran on: CPU model, cores, load average, platform, Python."""
    cpu = platform.processor() or platform.machine() or "unknown"
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "load_average": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
    }


def read_budget(out: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The ``budget.json`` of a run folder, or ``None`` (a run of an earlier version has none).

    Raises:
        ValueError: If it is there and not readable JSON with ``sessions``.
    """
    path = Path(out) / BUDGET_NAME
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        doc["sessions"]  # noqa: B018 - presence check
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{path} is not a valid training budget: {exc}") from None
    return doc


def record_session(
    out: str | os.PathLike[str],
    start_steps: int,
    end_steps: int,
    wall_s: float,
    cpu_s: float,
    status: str,
) -> dict[str, Any]:
    """Append one session to ``out/budget.json`` (atomically) and return the document."""
    old = read_budget(out) or {"sessions": []}
    sessions = [
        *old["sessions"],
        {
            "start_timesteps": int(start_steps),
            "end_timesteps": int(end_steps),
            "wall_s": round(float(wall_s), 3),
            "cpu_s": round(float(cpu_s), 3),
            "status": status,
            "machine": machine_record(),
        },
    ]
    doc = {
        "timesteps": int(end_steps),
        "wall_s": round(sum(s["wall_s"] for s in sessions), 3),
        "cpu_s": round(sum(s["cpu_s"] for s in sessions), 3),
        "sessions": sessions,
        "note": "wall and CPU time of building the model and training (not the final "
        "evaluation), summed over the sessions; CPU time is the process's (torch on one thread)",
    }
    io.write_json(Path(out) / BUDGET_NAME, doc)
    return doc
