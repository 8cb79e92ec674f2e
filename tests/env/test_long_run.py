"""Long run: SMCSPO keeps the observer bounded and memory flat over a long PUMA run.

The issue's 10**6 steps take ~20 min at today's ~1.3 ms per closed-loop PUMA step, more than
CI's 15-minute budget for the whole suite; ``scripts/long_run.py`` runs them and prints the
figures. This slow test runs the same code for 10**5 steps (167 s of simulated time, 41
reference periods; ~2 min now, well under a minute at the targeted step cost) as 8 episodes of
12 000 steps (five 4 s periods each) plus 4 000 steps: long enough for a per-step drift or leak
to show, and across 8 resets, which must carry nothing over from one episode to the next.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "long_run.py"
STEPS = 100_000
EPISODE_STEPS = 12_000
WINDOW_STEPS = 2_400  # one period of the paper's PUMA reference (4 s at 600 Hz)


def _load_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("smcspo_long_run", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses need the module registered
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_long_puma_run_keeps_the_observer_bounded_and_memory_flat() -> None:
    long_run = _load_script()
    result = long_run.long_run(STEPS, EPISODE_STEPS, WINDOW_STEPS)
    print(long_run.report(result))

    # Every check of the script: no failure, no non-finite estimate, |x1~| inside the boundary
    # layer and |Psi_hat| under the robust gain everywhere, no window maximum growing more than
    # 10 % past the first steady window, and < 10 MiB of memory growth after the first episode.
    assert long_run.problems(result) == []
    per_episode = EPISODE_STEPS // WINDOW_STEPS
    full_episodes = STEPS // EPISODE_STEPS
    tail_windows = (STEPS % EPISODE_STEPS) // WINDOW_STEPS
    assert len(result.windows) == full_episodes * per_episode + tail_windows
    assert result.rss_end - result.rss_warm < long_run.MEMORY_GROWTH

    # Resets carry nothing over: episode e's windows equal episode 0's, bit for bit.
    first = {w.index: w.maxima for w in result.windows if w.episode == 0}
    for w in result.windows:
        for name in long_run.QUANTITIES:
            np.testing.assert_array_equal(
                w.maxima[name],
                first[w.index][name],
                err_msg=f"episode {w.episode} window {w.index} {name}",
            )


def _result(long_run: ModuleType, **changes: object) -> object:
    """A fabricated healthy three-window result, with ``changes`` applied."""
    maxima = {name: np.full(3, 0.5) for name in long_run.QUANTITIES}
    windows = [long_run.Window(0, i, {k: v.copy() for k, v in maxima.items()}) for i in range(3)]
    result = long_run.LongRunResult(
        "PUMA560-v0",
        7200,
        7200,
        2400,
        windows=windows,
        rss_warm=100,
        rss_end=100,
        eps_o=np.ones(3),
        robust_gain=np.ones(3),
    )
    for key, value in changes.items():
        setattr(result, key, value)
    return result


def test_long_run_checks_are_not_vacuous() -> None:
    long_run = _load_script()
    assert long_run.problems(_result(long_run)) == []

    grown = _result(long_run)
    grown.windows[2].maxima["psi_err"][1] = 0.5 * 1.2
    assert any("psi_err" in line and "grew" in line for line in long_run.problems(grown))

    outside = _result(long_run)
    outside.windows[0].maxima["x1_err"][2] = 1.5
    assert any("boundary layer" in line for line in long_run.problems(outside))

    over = _result(long_run)
    over.windows[1].maxima["psi_hat"][0] = 2.0
    assert any("robust gain" in line for line in long_run.problems(over))

    leak = _result(long_run, rss_end=100 + long_run.MEMORY_GROWTH)
    assert any("resident memory" in line for line in long_run.problems(leak))

    broken = _result(long_run, non_finite_steps=1, failures=["step 9: unstable"])
    assert len(long_run.problems(broken)) == 2


def test_long_run_script_runs_a_short_run() -> None:
    long_run = _load_script()
    result = long_run.long_run(600, 300, 100)
    assert [(w.episode, w.index) for w in result.windows] == [
        (e, i) for e in (0, 1) for i in range(3)
    ]
    assert result.failures == [] and result.non_finite_steps == 0
    assert "verdict:" in long_run.report(result)
