"""Measure how much slower each built-in arm runs without the compiled extensions.

The numbers of ``smcspo_gym.sim.native.SLOWDOWN``: seconds per 1000 control steps of
``env.step`` plus ``SMCSPO.predict`` (defaults, best of three), once with this checkout's built
extensions and once on a copy of its sources without any binary (as a script run from the
repository's root after ``pip install .`` sees them), each in a fresh process.

    python scripts/measure_unbuilt_slowdown.py            # every built-in arm
    python scripts/measure_unbuilt_slowdown.py Panda-v0
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV_IDS = ("SCARA-v0", "PUMA560-v0", "Panda-v0")

PROBE = """
import sys, time, warnings
# Like a regular install: no editable-install finder that would map agents._kernel to the tree.
sys.meta_path = [f for f in sys.meta_path if "editable" not in str(getattr(f, "__module__", ""))]
warnings.simplefilter("ignore")
import gymnasium as gym
import smcspo_gym  # noqa: F401 - registers the envs
from agents import SMCSPO

def run(env_id, steps=1000):
    env = gym.make(env_id)
    agent = SMCSPO.from_env(env)
    obs, _ = env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        action, _ = agent.predict(obs)
        obs, *_ = env.step(action)
    elapsed = time.perf_counter() - start
    env.close()
    return elapsed

print(min(run(sys.argv[1]) for _ in range(3)))
"""


def seconds(env_id: str, path: Path | None) -> float:
    """Best of three, in a fresh process, with ``path`` first on ``PYTHONPATH`` (or not)."""
    env = dict(os.environ)
    if path is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(path), env.get("PYTHONPATH", "")])
    out = subprocess.run(
        [sys.executable, "-c", PROBE, env_id],
        env=env,
        cwd=tempfile.gettempdir(),
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.split()[-1])


def main() -> None:
    """Print the built and unbuilt times and their ratio per arm, and the load average."""
    env_ids = sys.argv[1:] or ENV_IDS
    with tempfile.TemporaryDirectory() as tmp:
        skip = shutil.ignore_patterns("*.so", "*.pyd", "__pycache__")
        for folder in ("smcspo_gym", "agents", "assets"):
            shutil.copytree(ROOT / folder, Path(tmp) / folder, ignore=skip)
        for env_id in env_ids:
            built, unbuilt = seconds(env_id, None), seconds(env_id, Path(tmp))
            print(
                f"{env_id}: {built:.3f} s built, {unbuilt:.3f} s not built per 1000 steps: "
                f"{unbuilt / built:.1f} times",
                flush=True,
            )
    print("load average:", " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
