"""README's "Your own arm": the example runs as printed, and SMCSPO tracks the KUKA iiwa.

The bound is the design's own guarantee. Inside the boundary layers, SMCSPO holds the estimated
sliding variable ``|s^| <= eps_c`` (eq. (35)), and ``s = e' + c e`` (eq. (31)) keeps
``|e| <= eps_c / c`` once the arm is on the layer; with eq. (43)'s gains ``eps_c / c =
3 k2 / lambda_d^2``. The robust gains ``k2`` of a URDF arm are three times the peak ``|Psi|``
along its default reference (``RobotSpec.from_urdf``; ``tests/env/test_urdf_arm.py`` checks
that they bound the ``Psi`` the closed loop meets), so the guarantee holds. The test asks the
RMS error over the whole episode and all joints to stay below the tightest joint's bound,
``min_j eps_c_j / c_j`` (4.3 mrad here: joint 5, ``k2 = 6.35`` rad/s^2 at
``lambda_d = 66.7`` rad/s), and each joint's RMS below its own. Measured: 4.0e-4 rad overall,
at most 6.8e-4 rad on a joint (joint 4, bound 70 mrad), on a reference that swings every joint
0.5 rad.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).parents[2] / "README.md"


def _example() -> str:
    text = README.read_text(encoding="utf-8")
    section = re.search(r"^## Your own arm\n(.*?)^## ", text, re.S | re.M)
    assert section, "README.md has no section 'Your own arm'"
    blocks = re.findall(r"```python\n(.*?)```", section.group(1), re.S)
    assert len(blocks) == 1, "the section should have one python example"
    return blocks[0]


def test_the_example_is_at_most_15_lines() -> None:
    lines = [line for line in _example().splitlines() if line.strip()]
    assert len(lines) <= 15


@pytest.mark.slow
def test_the_readme_example_runs_and_smcspo_tracks_the_kuka(
    capsys: pytest.CaptureFixture[str],
) -> None:
    namespace: dict[str, object] = {}
    exec(compile(_example(), str(README), "exec"), namespace)  # noqa: S102 - our README
    env, agent = namespace["env"], namespace["agent"]
    try:
        steps = namespace["steps"]
        rms = (namespace["squares"] / steps) ** 0.5  # type: ignore[operator]
        assert "RMS tracking error" in capsys.readouterr().out
        gains = agent.gains  # type: ignore[attr-defined]
        bounds = gains.eps_c / gains.c
        np.testing.assert_allclose(bounds, 3 * gains.k2 / gains.lambda_d**2)
        assert rms < bounds.min(), (rms, bounds)
        # Each joint against its own bound, on a second run of the same episode.
        obs, _ = env.reset(seed=0)  # type: ignore[attr-defined]
        agent.reset()  # type: ignore[attr-defined]
        errors = []
        for _ in range(steps):  # type: ignore[call-overload]
            obs, _, terminated, _, info = env.step(agent.predict(obs)[0])  # type: ignore[attr-defined]
            assert not terminated
            errors.append(info["q"] - info["q_ref"])
        per_joint = np.sqrt(np.mean(np.square(errors), axis=0))
        assert np.all(per_joint < bounds), (per_joint, bounds)
        assert np.sqrt(np.mean(np.square(errors))) == pytest.approx(rms, rel=1e-9)
    finally:
        env.close()  # type: ignore[attr-defined]
