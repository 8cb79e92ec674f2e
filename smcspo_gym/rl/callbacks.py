"""The training callback of ``smcspo-train``: checkpoints, the episode log, the learning curve.

Every ``checkpoint_freq`` agent steps a checkpoint (:mod:`smcspo_gym.rl.checkpoints`); every
training episode's return and length to ``episodes.csv``; every ``eval_freq`` steps (and once
before training) the deterministic policy's RMS tracking error and torque on the robot's own
reference to ``curve.csv`` (:func:`smcspo_gym.rl.evaluate.policy_metrics`). It reads the run's
:class:`~smcspo_gym.rl.plan.TrainPlan` and nothing else.
"""

from __future__ import annotations

import os
import time
from typing import Any

from smcspo_gym.rl.checkpoints import save_checkpoint
from smcspo_gym.rl.evaluate import policy_metrics
from smcspo_gym.rl.plan import TrainPlan
from smcspo_gym.rl.run_dir import CURVE_NAME, EPISODES_NAME, append_row, read_csv


def progress_callback(plan: TrainPlan) -> Any:
    """The SB3 callback of a run (an instance of a ``BaseCallback`` subclass)."""
    from stable_baselines3.common.callbacks import BaseCallback

    config, start = plan.config, plan.start_pose

    class Progress(BaseCallback):
        """Checkpoints, the episode log and the learning curve."""

        def __init__(self) -> None:
            super().__init__()
            # wall_s in curve.csv counts on from the last row of an earlier (resumed) session
            rows = read_csv(os.path.join(config.out, CURVE_NAME))
            self.t0 = time.perf_counter() - (float(rows[-1]["wall_s"]) if rows else 0.0)
            self.paper = plan.references[0]  # the robot's own reference
            self.next_ckpt = 0
            self.next_eval = 0

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            self.next_ckpt = (n // config.checkpoint_freq + 1) * config.checkpoint_freq
            self.next_eval = (
                (n // config.eval_freq + 1) * config.eval_freq if config.eval_freq else 0
            )
            if config.eval_freq and not os.path.exists(os.path.join(config.out, CURVE_NAME)):
                self._evaluate()

        def _evaluate(self) -> None:
            policy = policy_metrics(
                config.env_id,
                config.env_kwargs,
                self.paper,
                start,
                config.seed,
                self.model,
                None if plan.residual is None else dict(plan.residual),
            )
            append_row(
                os.path.join(config.out, CURVE_NAME),
                {
                    "timesteps": self.model.num_timesteps,
                    "wall_s": round(time.perf_counter() - self.t0, 2),
                    "rms_error": policy["rms_error"],
                    "rms_torque": policy["rms_torque"],
                    "completed": policy["completed"],
                },
            )
            if config.verbose:
                print(_curve_line(self.model.num_timesteps, policy), flush=True)

        def _on_step(self) -> bool:
            for info in self.locals.get("infos", []):
                if "episode" in info:
                    append_row(
                        os.path.join(config.out, EPISODES_NAME),
                        {
                            "timesteps": self.model.num_timesteps,
                            "return": info["episode"]["r"],
                            "length": info["episode"]["l"],
                        },
                    )
            return True

        def _on_rollout_end(self) -> None:
            # Here, not in _on_step: SB3 stores a step's transition after _on_step, so a
            # checkpoint taken there would miss the last transition of its replay buffer.
            n = self.model.num_timesteps
            if n >= self.next_ckpt:
                save_checkpoint(self.model, config.out)
                self.next_ckpt = (n // config.checkpoint_freq + 1) * config.checkpoint_freq
            if config.eval_freq and n >= self.next_eval:
                self._evaluate()
                self.next_eval = (n // config.eval_freq + 1) * config.eval_freq

    return Progress()


def _curve_line(steps: int, policy: dict[str, Any]) -> str:
    """The progress line of one learning-curve point."""
    error, torque = policy["rms_error"], policy["rms_torque"]
    shown = (
        f"RMS error {error:.3e} rad, RMS torque {torque:.2f} N*m"
        if error is not None and torque is not None
        else "metrics not finite"
    )
    return f"[{steps} steps] robot's reference: {shown}"
