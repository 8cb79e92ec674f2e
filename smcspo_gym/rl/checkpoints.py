"""Checkpoints of a training run: the model (and, off-policy, the replay buffer), atomically.

Files (names in :mod:`smcspo_gym.rl.run_dir`): ``OUT/checkpoints/model_<steps>_steps.zip`` and
``replay_buffer_<steps>_steps.pkl``. Every file goes through :func:`smcspo_gym.io.atomic_path`,
so a crash or Ctrl-C never leaves half of one, and each gets the usual mode.
"""

from __future__ import annotations

import glob
import os
import re
from typing import Any

import numpy as np

from smcspo_gym import io
from smcspo_gym.rl.run_dir import CHECKPOINT_DIR, checkpoint_model_name, replay_buffer_name

_MODEL = re.compile(r"model_(\d+)_steps\.zip$")


def save_model(model: Any, path: str) -> None:
    """``model.save`` atomically (SB3 writes a zip; a crash must not leave half of one)."""
    with io.atomic_path(path, suffix=".zip") as tmp:
        model.save(str(tmp))


def _checkpoints(folder: str) -> list[tuple[int, str]]:
    return sorted(
        (int(m.group(1)), p)
        for p in glob.glob(os.path.join(folder, "model_*_steps.zip"))
        if (m := _MODEL.search(p))
    )


def latest_checkpoint(out: str) -> tuple[str, str | None, int] | None:
    """``(model path, replay buffer path or None, timesteps)`` of the last checkpoint, or None."""
    found = _checkpoints(os.path.join(out, CHECKPOINT_DIR))
    if not found:
        return None
    steps, path = found[-1]
    buffer = os.path.join(out, CHECKPOINT_DIR, replay_buffer_name(steps))
    return path, buffer if os.path.exists(buffer) else None, steps


def save_checkpoint(model: Any, out: str, keep: int = 2) -> str:
    """Save the model (and replay buffer, off-policy) under ``out/checkpoints``.

    The last ``keep`` models are kept, and the replay buffer of the newest only. A buffer holds
    ``buffer_size`` transitions whatever the number stored (SB3 allocates it at once), which is
    why the default buffer is sized to the run
    (:func:`smcspo_gym.rl.config.default_hyperparameters`).

    Returns:
        The model's checkpoint path.
    """
    folder = os.path.join(out, CHECKPOINT_DIR)
    os.makedirs(folder, exist_ok=True)
    steps = int(model.num_timesteps)
    if getattr(model, "replay_buffer", None) is not None:
        with io.atomic_path(os.path.join(folder, replay_buffer_name(steps)), suffix=".pkl") as tmp:
            model.save_replay_buffer(str(tmp))
    path = os.path.join(folder, checkpoint_model_name(steps))
    save_model(model, path)  # last: a checkpoint counts once its model exists
    found = _checkpoints(folder)
    for i, (old_steps, old) in enumerate(found):
        if i < len(found) - keep:
            os.remove(old)
        buffer = os.path.join(folder, replay_buffer_name(old_steps))
        if old_steps != steps and os.path.exists(buffer):
            os.remove(buffer)
    return path


def grow_replay_buffer(model: Any, size: int) -> bool:
    """Give ``model`` a replay buffer of ``size`` transitions holding the ones it has, oldest first.

    For ``--resume`` with more timesteps than the first session, whose buffer was sized to its
    own timesteps. A buffer that is already as large (or an on-policy model) is left as it is.

    Returns:
        Whether the buffer grew.
    """
    old = getattr(model, "replay_buffer", None)
    if old is None or old.buffer_size * old.n_envs >= size or old.optimize_memory_usage:
        return False
    new = type(old)(
        size,
        old.observation_space,
        old.action_space,
        device=old.device,
        n_envs=old.n_envs,
        handle_timeout_termination=old.handle_timeout_termination,
    )
    count = old.buffer_size if old.full else old.pos
    order = (np.arange(count) + (old.pos if old.full else 0)) % old.buffer_size
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        getattr(new, name)[:count] = getattr(old, name)[order]
    new.pos, new.full = count % new.buffer_size, count == new.buffer_size
    model.replay_buffer = new
    model.buffer_size = size
    return True
