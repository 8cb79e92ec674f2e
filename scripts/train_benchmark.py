"""Time the default residual-training config of ``smcspo-train`` on one CPU core.

Measures, in one run on this machine:

- the cost of one agent step of the env alone (``hold_steps`` control steps of PUMA560-v0 with
  SMCSPO running at each, zero residual);
- the cost of one SAC training step (that agent step, a policy inference and one gradient step);
- the cost of one learning-curve evaluation (the paper's 8 s reference);

and extrapolates the wall time of the default ``smcspo-train`` run (its timesteps, eval points
and final evaluation). With ``--full`` it also runs that default training for real in a
temporary directory and reports its measured wall time. The machine may be shared: the load
average is printed beside the figures, and ``--cpu N`` pins the process to core N.

    python scripts/train_benchmark.py            # about 2 minutes
    python scripts/train_benchmark.py --full     # the whole default training run
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time

import numpy as np
import torch

import smcspo_gym  # noqa: F401 - registers the envs
from smcspo_gym.rl import evaluate as rl_evaluation
from smcspo_gym.rl import train as training
from smcspo_gym.rl.train import TrainConfig


def _time_env(config: TrainConfig, start: np.ndarray, steps: int) -> float:
    vec = training.vec_env(config, start)
    vec.seed(0)
    vec.reset()
    zero = np.zeros((1, vec.action_space.shape[0]), dtype=np.float32)
    t0 = time.perf_counter()
    for _ in range(steps):
        vec.step(zero)
    dt = (time.perf_counter() - t0) / steps
    vec.close()
    return dt


def _time_sac(config: TrainConfig, start: np.ndarray, warmup: int, steps: int) -> float:
    cls = training.algo_class(config.algo)
    hyper = training.default_hyperparameters(config.algo, timesteps=config.timesteps) | {
        "learning_starts": warmup
    }
    vec = training.vec_env(config, start)
    n_actions = vec.action_space.shape[0]
    model = cls(
        "MlpPolicy",
        vec,
        seed=0,
        device="cpu",
        **training.sb3_kwargs(config.algo, hyper, n_actions),
    )
    model.learn(warmup + 10)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    dt = (time.perf_counter() - t0) / steps
    vec.close()
    return dt


def _time_eval(config: TrainConfig, start: np.ndarray) -> float:
    paper = rl_evaluation.robot_reference(config.env_id, len(start))
    t0 = time.perf_counter()
    rl_evaluation.policy_metrics(config.env_id, config.env_kwargs, paper, start, config.seed)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="also run the full default training")
    parser.add_argument("--cpu", type=int, default=None, help="pin to this core")
    parser.add_argument("--steps", type=int, default=1500, help="SAC steps to time")
    args = parser.parse_args()
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    torch.set_num_threads(1)
    config = TrainConfig(progress_bar=False, verbose=False)
    start = rl_evaluation.start_pose(config.env_id, config.env_kwargs)
    load = os.getloadavg()[0]
    t_env = _time_env(config, start, 300)
    t_sac = _time_sac(config, start, warmup=300, steps=args.steps)
    t_eval = _time_eval(config, start)
    h = config.timesteps
    warm = training.default_hyperparameters(config.algo)["learning_starts"]
    n_curve = h // config.eval_freq + 1
    # Final evaluation: 6 references x (SMCSPO alone + the policy); the policy costs about
    # as much as SMCSPO alone per control step plus one inference per agent step.
    estimate = warm * t_env + (h - warm) * t_sac + (n_curve + 12) * t_eval
    print(f"machine load average (1 min) at start: {load:.2f} on {os.cpu_count()} cores")
    print(
        f"default config: {config.algo}, {h} agent steps x hold_steps {config.hold_steps} "
        f"= {h * config.hold_steps} control steps of {config.env_id}"
    )
    print(
        f"env + SMCSPO, one agent step ({config.hold_steps} control steps): "
        f"{1e3 * t_env:.2f} ms ({1e3 * t_env / config.hold_steps:.3f} ms per control step)"
    )
    print(f"SAC training, one agent step (env + inference + 1 gradient step): {1e3 * t_sac:.2f} ms")
    print(f"one evaluation episode (paper reference, 8 s): {t_eval:.1f} s")
    print(
        f"estimated wall time of the default training run: {estimate / 60:.1f} min (budget 30 min)"
    )
    if args.full:
        with tempfile.TemporaryDirectory() as out:
            result = training.train(dataclasses.replace(config, out=out))
        print(
            f"measured: the default training run took {result['wall_s'] / 60:.1f} min of "
            f"training (+ final evaluation); load average now {os.getloadavg()[0]:.2f}"
        )


if __name__ == "__main__":
    main()
