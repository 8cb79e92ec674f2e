"""Long run: 10**6 PUMA steps with SMCSPO keep the observer bounded and memory flat.

Runs PUMA560-v0 (default options) under SMCSPO for ``--steps`` control steps, in episodes of
``--episode-steps`` (default: one continuous episode, the hardest case for a slow drift), and
records, per window of one reference period (4 s = 2400 steps), the maxima of

- ``|x1~|``, the observer's position error against the measurement (bounded by the boundary
  layer ``eps_o``: it is designed to stay inside it);
- ``|qd_hat - qd|`` (the velocity estimate against the true velocity);
- ``|Psi_hat|`` (bounded by the design's robust gain ``k2``, the upper bound of ``|Psi|``);
- ``|Psi_hat - Psi|`` (against the env's true perturbation) and ``|s_hat|``.

It prints those figures, the resident memory after the warm-up and at the end, and a verdict;
the exit status is 0 if every check of :func:`problems` passes. ``tests/env/test_long_run.py``
runs the same code at 10**5 steps.

Usage:
    python scripts/long_run.py                      # 10**6 steps (~20 min at 1 ms a step)
    python scripts/long_run.py --steps 100000 --episode-steps 12000
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import psutil

import smcspo_gym  # noqa: F401  (registers the env ids)
from agents import SMCSPO
from smcspo_gym.envs.robots import ROBOTS

QUANTITIES = ("x1_err", "qd_err", "psi_hat", "psi_err", "s_hat")
#: A later window's maximum may exceed the reference window's by at most this factor.
GROWTH = 1.1
#: Resident memory may grow by at most this much between the warm-up and the end, bytes.
MEMORY_GROWTH = 10 * 1024 * 1024


@dataclass
class Window:
    """Maxima over one window of steps, each of shape (n,), keyed by :data:`QUANTITIES`."""

    episode: int
    index: int
    maxima: dict[str, np.ndarray]


@dataclass
class LongRunResult:
    """Everything :func:`long_run` measured."""

    env_id: str
    steps: int
    episode_steps: int
    window_steps: int
    windows: list[Window] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    non_finite_steps: int = 0
    rss_start: int = 0
    rss_warm: int = 0
    rss_end: int = 0
    seconds: float = 0.0
    eps_o: np.ndarray = field(default_factory=lambda: np.zeros(0))
    robust_gain: np.ndarray = field(default_factory=lambda: np.zeros(0))


def long_run(
    steps: int,
    episode_steps: int | None = None,
    window_steps: int = 2400,
    env_id: str = "PUMA560-v0",
    progress: Callable[[str], None] | None = None,
) -> LongRunResult:
    """Run env + SMCSPO for ``steps`` control steps and record the observer's window maxima.

    Args:
        steps: Control steps in all.
        episode_steps: Steps per episode (the env's time limit is set to it); default ``steps``.
        window_steps: Steps per statistics window (default one 4 s PUMA reference period).
        env_id: The env id.
        progress: Called with a line every ten windows.

    Returns:
        The result. The warm-up memory figure is taken at the end of the first episode, or
        after the first window for a single episode.
    """
    episode_steps = episode_steps or steps
    process = psutil.Process()
    result = LongRunResult(env_id, steps, episode_steps, window_steps, rss_start=0)
    control_hz = ROBOTS[gym.spec(env_id).kwargs["robot"]].control_hz
    env = gym.make(env_id, episode_seconds=episode_steps / control_hz)
    try:
        agent = SMCSPO.from_env(env)
        result.eps_o = agent.gains.eps_o.copy()
        result.robust_gain = agent.gains.k2.copy()
        n = agent.n
        result.rss_start = process.memory_info().rss
        start = time.perf_counter()
        episode, in_episode = 0, 0
        maxima = {name: np.zeros(n) for name in QUANTITIES}
        obs, info = env.reset(seed=0)
        for k in range(steps):
            action, _ = agent.predict(obs)
            # The estimate at this sample, against the measurement it was given and the truth
            # of the step that led to it (a reset has no perturbation: the error counts as 0).
            est = agent.estimate
            psi_true = info.get("perturbation", est.perturbation_hat)
            values = {
                "x1_err": est.q_hat - obs[:n],
                "qd_err": est.qd_hat - info["qd"],
                "psi_hat": est.perturbation_hat,
                "psi_err": est.perturbation_hat - psi_true,
                "s_hat": est.s_hat,
            }
            obs, _, terminated, truncated, info = env.step(action)
            finite = True
            for name, value in values.items():
                finite = finite and bool(np.all(np.isfinite(value)))
                np.maximum(maxima[name], np.abs(value), out=maxima[name])
            result.non_finite_steps += not finite
            in_episode += 1
            if in_episode % window_steps == 0:
                result.windows.append(Window(episode, in_episode // window_steps - 1, maxima))
                maxima = {name: np.zeros(n) for name in QUANTITIES}
                if result.rss_warm == 0 and episode_steps >= steps:
                    result.rss_warm = process.memory_info().rss
                if progress and len(result.windows) % 10 == 0:
                    rate = (k + 1) / (time.perf_counter() - start)
                    progress(
                        f"{k + 1} steps, {rate:.0f} steps/s, "
                        f"rss {process.memory_info().rss / 2**20:.1f} MiB"
                    )
            if terminated:
                result.failures.append(f"step {k}: {info.get('failure', 'terminated')}")
            if terminated or truncated:
                obs, info = env.reset()
                agent.reset()
                if episode == 0 and result.rss_warm == 0:
                    result.rss_warm = process.memory_info().rss
                episode, in_episode = episode + 1, 0
                maxima = {name: np.zeros(n) for name in QUANTITIES}
        result.seconds = time.perf_counter() - start
        result.rss_end = process.memory_info().rss
        if result.rss_warm == 0:
            result.rss_warm = result.rss_start
    finally:
        env.close()
    return result


def reference_window(result: LongRunResult, episode: int) -> Window | None:
    """The window that later ones are compared with: the second of the episode (the first holds
    the start-up transient), or the first if the episode has only one."""
    windows = [w for w in result.windows if w.episode == episode]
    if not windows:
        return None
    return windows[1] if len(windows) > 1 else windows[0]


def problems(result: LongRunResult) -> list[str]:
    """Every violated check, as readable lines (empty: all passed).

    Checks: no termination, no non-finite estimate; ``|x1~| <= eps_o`` and
    ``|Psi_hat| <= k2`` in every window; no window after the reference one exceeds it by more
    than :data:`GROWTH`; resident memory grows by less than :data:`MEMORY_GROWTH` after warm-up.
    """
    found = [f"terminated at {failure}" for failure in result.failures]
    if result.non_finite_steps:
        found.append(f"{result.non_finite_steps} steps with a non-finite estimate")
    if not result.windows:
        found.append("no complete window: run more steps")
    for w in result.windows:
        where = f"episode {w.episode} window {w.index}"
        if np.any(w.maxima["x1_err"] > result.eps_o):
            found.append(
                f"{where}: |x1~| {w.maxima['x1_err']} left the boundary layer {result.eps_o}"
            )
        if np.any(w.maxima["psi_hat"] > result.robust_gain):
            found.append(
                f"{where}: |Psi_hat| {w.maxima['psi_hat']} exceeds the robust gain "
                f"{result.robust_gain}"
            )
        ref = reference_window(result, w.episode)
        if ref is not None and w.index > ref.index:
            for name in QUANTITIES:
                if np.any(w.maxima[name] > GROWTH * ref.maxima[name]):
                    found.append(
                        f"{where}: max |{name}| {w.maxima[name]} grew beyond "
                        f"{GROWTH} x {ref.maxima[name]} (window {ref.index})"
                    )
    growth = result.rss_end - result.rss_warm
    if growth >= MEMORY_GROWTH:
        found.append(f"resident memory grew by {growth / 2**20:.1f} MiB after warm-up")
    return found


def report(result: LongRunResult) -> str:
    """The figures, as printed by :func:`main`."""
    np.set_printoptions(precision=4, linewidth=120)
    lines = [
        f"{result.env_id} + SMCSPO: {result.steps} steps, episodes of {result.episode_steps}, "
        f"{result.seconds:.1f} s wall ({1e6 * result.seconds / result.steps:.1f} us/step)",
        f"eps_o {result.eps_o}, robust gain k2 {result.robust_gain}",
    ]
    first = reference_window(result, 0)
    steady = [w for w in result.windows if w.index >= 1] or result.windows
    last = steady[-1] if steady else None
    if first is not None and last is not None:
        lines.append(
            f"window maxima (per joint): reference = episode {first.episode} window "
            f"{first.index}, last = episode {last.episode} window {last.index}"
        )
        for name in QUANTITIES:
            overall = np.max([w.maxima[name] for w in result.windows], axis=0)
            lines.append(
                f"  {name:8s} reference {first.maxima[name]}  last {last.maxima[name]}"
                f"  overall {overall}"
            )
    mib = 2**20
    lines.append(
        f"resident memory: start {result.rss_start / mib:.1f} MiB, after warm-up "
        f"{result.rss_warm / mib:.1f} MiB, end {result.rss_end / mib:.1f} MiB "
        f"(growth {(result.rss_end - result.rss_warm) / mib:+.2f} MiB)"
    )
    found = problems(result)
    lines.append("verdict: " + ("PASS" if not found else "FAIL"))
    lines.extend(f"  - {line}" for line in found)
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments, run, print the figures; 0 if every check passed, else 1."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=10**6, help="control steps (default 10**6)")
    parser.add_argument(
        "--episode-steps",
        type=int,
        default=None,
        help="steps per episode (default: one continuous episode)",
    )
    parser.add_argument(
        "--window-steps",
        type=int,
        default=2400,
        help="steps per statistics window (default 2400, one reference period)",
    )
    args = parser.parse_args(argv)
    for name in ("steps", "episode_steps", "window_steps"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be a positive integer")

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    result = long_run(args.steps, args.episode_steps, args.window_steps, progress=progress)
    print(report(result))
    return 0 if not problems(result) else 1


if __name__ == "__main__":
    raise SystemExit(main())
