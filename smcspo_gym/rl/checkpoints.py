"""Checkpoints of a training run: the model (and, off-policy, the replay buffer), atomically.

Files (names in :mod:`smcspo_gym.rl.run_dir`): ``OUT/checkpoints/model_<steps>_steps.zip`` and
``replay_buffer_<steps>_steps.npz``. Every file goes through :func:`smcspo_gym.io.atomic_path`,
so a crash or Ctrl-C never leaves half of one, and each gets the usual mode.

The replay buffer is not SB3's pickle (``save_replay_buffer``): unpickling a file can run any
code put in it. :func:`save_replay_buffer` writes its arrays and counters as a NumPy ``.npz``
and :func:`load_replay_buffer` reads them back with ``allow_pickle=False`` into a new buffer
built from the model's own spaces, so ``--resume`` executes nothing from the file. A buffer
pickled by an earlier version (``replay_buffer_*.pkl``) is refused, not loaded. Only the
transitions stored are written (SB3's pickle wrote the whole allocation: 36 MB for a run of
100 000 steps interrupted after 75), so a Ctrl-C early in a long run saves in a moment.
"""

from __future__ import annotations

import glob
import os
import re
from typing import Any

import numpy as np

from smcspo_gym import io
from smcspo_gym.rl.run_dir import (
    CHECKPOINT_DIR,
    checkpoint_model_name,
    legacy_replay_buffer_name,
    replay_buffer_name,
)

_MODEL = re.compile(r"model_(\d+)_steps\.zip$")


def save_model(model: Any, path: str) -> None:
    """``model.save`` atomically (SB3 writes a zip; a crash must not leave half of one)."""
    with io.atomic_path(path, suffix=".zip") as tmp:
        model.save(str(tmp))


#: The arrays of a replay buffer (``next_observations`` is absent with
#: ``optimize_memory_usage``).
_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
#: Its counters and settings, stored as 0-d arrays.
_SCALARS = ("buffer_size", "n_envs", "pos", "full", "optimize_memory_usage")


def save_replay_buffer(model: Any, path: str) -> None:
    """Write ``model.replay_buffer`` to ``path`` as plain arrays (``.npz``), atomically.

    Raises:
        ValueError: For a buffer that is not SB3's plain ``ReplayBuffer`` of array observations.
    """
    buffer = model.replay_buffer
    arrays = (getattr(buffer, name, None) for name in _ARRAYS)
    if not all(isinstance(a, (np.ndarray, type(None))) for a in arrays):
        raise ValueError(f"cannot save a {type(buffer).__name__} (array observations only)")
    count = buffer.buffer_size if buffer.full else buffer.pos  # the rows that hold transitions
    data: dict[str, np.ndarray] = {
        name: getattr(buffer, name)[:count] for name in _ARRAYS if getattr(buffer, name) is not None
    }
    for name in _SCALARS:
        data[name] = np.asarray(getattr(buffer, name))
    data["handle_timeout_termination"] = np.asarray(
        bool(getattr(buffer, "handle_timeout_termination", False))
    )
    with io.atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as handle:
        np.savez(handle, **data)


def load_replay_buffer(model: Any, path: str) -> None:
    """Give ``model`` the replay buffer saved at ``path`` by :func:`save_replay_buffer`.

    The file is read with ``numpy.load(..., allow_pickle=False)``: only arrays, no code. The
    buffer is built anew from the model's observation and action spaces and device, and the
    saved arrays must have the shapes those spaces give.

    Raises:
        ValueError: For a file that is not such a buffer, or one of another shape.
    """
    from stable_baselines3.common.buffers import ReplayBuffer

    try:
        with np.load(path, allow_pickle=False) as stored:
            data = {name: stored[name] for name in stored.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"cannot read the replay buffer {path}: {exc}") from None
    missing = [n for n in (*_SCALARS, "handle_timeout_termination") if n not in data]
    missing += [n for n in _ARRAYS if n not in data and n != "next_observations"]
    if missing:
        raise ValueError(f"{path} is not a replay-buffer checkpoint (no {', '.join(missing)})")
    memory = bool(data["optimize_memory_usage"])
    buffer = ReplayBuffer(
        int(data["buffer_size"]),
        model.observation_space,
        model.action_space,
        device=model.device,
        n_envs=int(data["n_envs"]),
        optimize_memory_usage=memory,
        handle_timeout_termination=bool(data["handle_timeout_termination"]),
    )
    buffer.pos = int(data["pos"])
    buffer.full = bool(data["full"])
    if not 0 <= buffer.pos < buffer.buffer_size:
        raise ValueError(f"the replay buffer {path} is corrupt (position {buffer.pos})")
    count = buffer.buffer_size if buffer.full else buffer.pos
    for name in _ARRAYS:
        target = getattr(buffer, name)
        if target is None:
            continue
        value = data.get(name)
        rows = target[:count]
        if value is None or value.shape != rows.shape or value.dtype != rows.dtype:
            got = "nothing" if value is None else f"{value.dtype}{list(value.shape)}"
            raise ValueError(
                f"the replay buffer {path} does not fit the model: {name} is {got}, the model's "
                f"spaces give {rows.dtype}{list(rows.shape)}"
            )
        rows[...] = value
    model.replay_buffer = buffer


def legacy_replay_buffer(out: str, steps: int) -> str | None:
    """The pickled replay buffer an earlier version left at ``steps``, if any (never loaded)."""
    path = os.path.join(out, CHECKPOINT_DIR, legacy_replay_buffer_name(steps))
    return path if os.path.exists(path) else None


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
        save_replay_buffer(model, os.path.join(folder, replay_buffer_name(steps)))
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
