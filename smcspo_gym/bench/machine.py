"""The machine and the software the figures were measured with (the table's first lines)."""

from __future__ import annotations

import contextlib
import os
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import smcspo_gym
from smcspo_gym.sim.simulator import native_available


def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def cpu_model() -> str:
    """The CPU model name from ``/proc/cpuinfo``, else what :mod:`platform` knows."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine() or "unknown"


def machine_info() -> dict[str, Any]:
    """The machine and the software the figures were measured with.

    CPU, core count, load, OS, the versions of Python, pybullet, numpy and gymnasium, and whether
    the physics substeps run in the compiled extension.
    """
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "load_average": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "pybullet": _package_version("pybullet"),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "smcspo_gym": smcspo_gym.__version__,
        "physics_loop": "C extension" if native_available() else "Python (extension not built)",
    }
