"""render_mode='human': PyBullet's GUI, run for real on a virtual X display (Xvfb).

The GUI needs a display, so the test starts Xvfb and runs the env in a subprocess with DISPLAY
set. `.ci/run` installs Xvfb, so in CI (CI=true) a missing Xvfb is a failure, not a skip.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import pytest

SCRIPT = """
import gymnasium as gym, numpy as np, smcspo_gym
env = gym.make("SCARA-v0", render_mode="human")
env.reset(seed=0)
for _ in range(5):
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
assert env.unwrapped.sim.connected
assert env.render() is None
env.close()
print("GUI-OK", info["time"])
# With a display, an instance offers "human" too, and Gymnasium's checker with its default
# arguments makes and renders an env in each mode: here it opens the GUI.
import warnings
from gymnasium.utils.env_checker import check_env
env = gym.make("SCARA-v0")
assert env.unwrapped.metadata["render_modes"] == ["human", "rgb_array"], env.unwrapped.metadata
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    check_env(env.unwrapped)
env.close()
print("CHECK-OK")
"""


def _xvfb() -> str:
    path = shutil.which("Xvfb")
    if path is None:
        from conftest import ci_mode

        if ci_mode():
            pytest.fail("Xvfb is missing: .ci/run installs it (apt-get install xvfb)")
        pytest.skip("Xvfb is not installed on this machine (CI installs it)")
    return path


def test_human_render_mode_opens_the_gui_on_a_display() -> None:
    xvfb = _xvfb()
    display = f":{90 + os.getpid() % 500}"
    server = subprocess.Popen(
        [xvfb, display, "-screen", "0", "800x600x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(1.0)
        assert server.poll() is None, "Xvfb did not start"
        env = {**os.environ, "DISPLAY": display}
        result = subprocess.run(
            [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=120
        )
        assert result.returncode == 0, result.stderr[-2000:]
        assert "GUI-OK 0.005" in result.stdout
        assert "CHECK-OK" in result.stdout
    finally:
        server.terminate()
        server.wait(timeout=10)


def test_human_render_mode_without_a_display_names_the_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    import gymnasium as gym

    import smcspo_gym  # noqa: F401

    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(ValueError, match="DISPLAY is not set.*rgb_array"):
        gym.make("PUMA560-v0", render_mode="human")
