"""The run folder of ``smcspo-train``: its file names, and reading and appending its files.

A run folder ``OUT`` holds::

    OUT/config.json            everything needed to rebuild the env and the policy (CONFIG_NAME)
    OUT/model.zip              the trained SB3 model (MODEL_NAME)
    OUT/evaluation.json        the policy against SMCSPO (EVALUATION_NAME)
    OUT/budget.json            each session's steps, wall and CPU time and machine
                               (smcspo_gym.rl.budget)
    OUT/curve.csv              the learning curve (CURVE_NAME), only with eval_freq > 0
    OUT/episodes.csv           the training episodes' returns (EPISODES_NAME), once one has ended
    OUT/training_curve.png     the plot of both (TRAINING_CURVE_NAME), where curve.csv is written
                               and matplotlib is installed
    OUT/checkpoints/           model_<steps>_steps.zip, replay_buffer_<steps>_steps.npz
    OUT/pure-rl/               a pure-RL comparison run trained in the same call (PURE_RL_DIR)
    OUT/tensorboard/           TensorBoard logs, when tensorboard is installed

Every file is written through :mod:`smcspo_gym.io` (atomic, the usual mode). A saved run is
read once, into a :class:`SavedRun` (the model's path and its ``config.json``), which loading,
checking and evaluating it then share. This module imports neither Stable-Baselines3 nor torch.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from smcspo_gym import io

CONFIG_NAME = "config.json"
MODEL_NAME = "model.zip"
EVALUATION_NAME = "evaluation.json"
CURVE_NAME = "curve.csv"
EPISODES_NAME = "episodes.csv"
TRAINING_CURVE_NAME = "training_curve.png"
CHECKPOINT_DIR = "checkpoints"
PURE_RL_DIR = "pure-rl"
TENSORBOARD_DIR = "tensorboard"


def checkpoint_model_name(steps: int) -> str:
    """The file name of the model checkpoint at ``steps`` agent steps."""
    return f"model_{int(steps)}_steps.zip"


def replay_buffer_name(steps: int) -> str:
    """The file name of the replay-buffer checkpoint at ``steps`` agent steps (plain arrays)."""
    return f"replay_buffer_{int(steps)}_steps.npz"


def legacy_replay_buffer_name(steps: int) -> str:
    """The name of a replay-buffer checkpoint pickled by an earlier version (never loaded now)."""
    return f"replay_buffer_{int(steps)}_steps.pkl"


def read_csv(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    """The rows of a CSV file, or none if it does not exist."""
    if not os.path.exists(path):
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def append_row(path: str | os.PathLike[str], row: Mapping[str, Any]) -> None:
    """Append one row to a CSV file (with a header line first if the file is new).

    Each line goes down in one ``O_APPEND`` write (:func:`smcspo_gym.io.append_line`), so a kill
    leaves whole rows only.
    """
    header, line = io.csv_text([row], list(row)).splitlines()
    if not os.path.exists(path) or os.path.getsize(path) == 0:
        io.append_line(path, header)
    io.append_line(path, line)


def truncate_rows(path: str | os.PathLike[str], timesteps: int) -> None:
    """Drop the rows of a CSV log after ``timesteps`` (what came after a resumed checkpoint)."""
    rows = [r for r in read_csv(path) if int(r["timesteps"]) <= timesteps]
    if not rows:
        if os.path.exists(path):
            os.remove(path)
        return
    io.write_csv(path, rows, list(rows[0]))


def read_config(config_path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a run's ``config.json`` (plain JSON: nothing in it is executed).

    Raises:
        ValueError: If it is not readable JSON with ``algo`` and ``residual`` entries.
    """
    try:
        with open(config_path, encoding="utf-8") as f:
            config = json.load(f)
        config["algo"], config["residual"]  # noqa: B018 - presence check
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{config_path} is not a valid run config: {exc}") from None
    return config


def resolve_model_path(path: str | os.PathLike[str]) -> tuple[str, str]:
    """``(model.zip path, config.json path)`` for a model file or its run directory.

    Raises:
        FileNotFoundError: If the model or its ``config.json`` does not exist.
    """
    path = os.fspath(path)
    model_path = os.path.join(path, MODEL_NAME) if os.path.isdir(path) else path
    if not os.path.isfile(model_path):
        raise FileNotFoundError(f"no trained model at {model_path}")
    config_path = os.path.join(os.path.dirname(os.path.abspath(model_path)), CONFIG_NAME)
    if not os.path.isfile(config_path):
        raise FileNotFoundError(
            f"{model_path} has no {CONFIG_NAME} beside it: it says which env and wrapper the "
            "policy needs (smcspo-train writes it)"
        )
    return model_path, config_path


@dataclass(frozen=True)
class SavedRun:
    """A trained model and the ``config.json`` beside it, read once (:meth:`open`).

    Attributes:
        model_path: The ``model.zip``.
        config_path: Its ``config.json``.
        config: What ``config.json`` holds (read-only at the top level).
    """

    model_path: str
    config_path: str
    config: Mapping[str, Any]

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> SavedRun:
        """Read the run of a model file or its run directory (nothing in it is executed).

        Raises:
            FileNotFoundError: If the model or its ``config.json`` does not exist.
            ValueError: If ``config.json`` is not a valid run config.
        """
        model_path, config_path = resolve_model_path(path)
        return cls(model_path, config_path, MappingProxyType(read_config(config_path)))

    @property
    def algo(self) -> str:
        """The algorithm (``"sac"``, ``"td3"``, ``"ppo"``)."""
        return str(self.config["algo"])

    @property
    def residual(self) -> dict[str, Any] | None:
        """The ``ResidualAction`` settings of a residual policy; ``None`` for pure RL."""
        residual = self.config["residual"]
        return None if residual is None else dict(residual)

    @property
    def env_id(self) -> str | None:
        """The env id the run trained on (``None``: a config not written by smcspo-train)."""
        env_id = self.config.get("env_id")
        return str(env_id) if env_id else None
