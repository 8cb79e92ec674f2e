"""Model files read without unpickling: SB3's ``model.zip``, checked and loaded safely.

**Model files are code, in part.** SB3's ``model.zip`` stores some of the model's attributes
(its spaces, its learning-rate schedule, its policy class, ...) as cloudpickle, and unpickling
a file made by someone else can run any code they put there. :func:`load_model` therefore
never lets SB3 unpickle them: it reads the list of the file's pickled entries from its
``data`` JSON (:func:`pickled_entries`) and hands SB3 a replacement for every one of them
(``custom_objects``, :func:`replacements`), built from our own ``config.json`` and the env it
names; a pickled entry it has no replacement for is refused. The weights (``policy.pth`` and the
optimisers) are first read with ``torch.load(..., weights_only=True)``
(:func:`check_weights_only`), which unpickles only tensors and plain containers, and refused if
they hold anything else; SB3 then loads them the same way. The replay buffer of a checkpoint
(``replay_buffer_*.npz``, read by ``--resume``) is plain NumPy arrays, read with
``allow_pickle=False`` (:mod:`smcspo_gym.rl.checkpoints`).
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from smcspo_gym.rl.run_dir import CONFIG_NAME, read_config
from smcspo_gym.rl.wrapping import trained_spaces

#: What the help texts say where a model path is taken.
UNTRUSTED_HINT = (
    "model files are partly pickled: smcspo-gym loads them without unpickling "
    "(see docs/residual-rl.md), but only use model files you trust"
)


def replacements(
    cls: type, config: Mapping[str, Any], spaces: tuple[gym.Space, gym.Space]
) -> dict[str, Any]:
    """SB3's ``custom_objects`` for every attribute a model file may hold pickled.

    Each is rebuilt from the run's ``config.json`` (its hyperparameters) and the env's spaces,
    or is state SB3 rebuilds itself when it next trains (the last observation, the episode-info
    buffers). The learning-rate schedule and PPO's clip range are rebuilt by SB3's
    ``_setup_model`` from the (JSON) ``learning_rate`` and from ``clip_range`` here.
    """
    import numpy as np
    from stable_baselines3.common.buffers import ReplayBuffer, RolloutBuffer

    hyper = dict(config.get("hyperparameters") or {})
    observation_space, action_space = spaces
    noise = None
    sigma = hyper.get("action_noise_sigma")
    if sigma is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        n = int(np.prod(action_space.shape))
        noise = NormalActionNoise(np.zeros(n), float(sigma) * np.ones(n))
    return {
        "policy_class": cls.policy_aliases["MlpPolicy"],  # type: ignore[attr-defined]
        "observation_space": observation_space,
        "action_space": action_space,
        "lr_schedule": None,  # rebuilt from learning_rate by _setup_model
        "replay_buffer_class": ReplayBuffer,
        "rollout_buffer_class": RolloutBuffer,
        "train_freq": int(hyper.get("train_freq", 1)),  # converted by _setup_model
        "action_noise": noise,
        "clip_range": float(hyper.get("clip_range", 0.2)),
        "clip_range_vf": hyper.get("clip_range_vf"),
        "_last_obs": None,  # SB3 resets the env when it next trains
        "_last_episode_starts": None,
        "_last_original_obs": None,
        "ep_info_buffer": None,
        "ep_success_buffer": None,
    }


def pickled_entries(model_path: str) -> list[str]:
    """The attributes a SB3 model file holds as cloudpickle (its ``data`` JSON's serialized ones).

    Raises:
        ValueError: If the file is not a zip with a readable ``data`` entry.
    """
    try:
        with zipfile.ZipFile(model_path) as archive:
            data = json.loads(archive.read("data"))
    except (OSError, zipfile.BadZipFile, KeyError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(
            f"cannot read the model {model_path}: {type(exc).__name__}: {exc}"
        ) from None
    if not isinstance(data, dict):
        raise ValueError(f"cannot read the model {model_path}: its data entry is not an object")
    return [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]


def check_weights_only(model_path: str) -> None:
    """Refuse a model whose torch files (``*.pth``) hold anything but tensors and containers.

    Each is read with ``torch.load(weights_only=True)`` before SB3 reads it, so the guarantee
    does not depend on the SB3 version (SB3 2.9 passes ``weights_only=True`` itself).

    Raises:
        ValueError: If one cannot be read that way.
    """
    import io as _io

    import torch

    try:
        with zipfile.ZipFile(model_path) as archive:
            for name in archive.namelist():
                if name.endswith(".pth"):
                    torch.load(
                        _io.BytesIO(archive.read(name)), map_location="cpu", weights_only=True
                    )
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - any failure: the file is not plain weights
        raise ValueError(
            f"cannot read the model {model_path}: its weights are not plain tensors "
            f"(read with weights_only=True): {type(exc).__name__}: {exc}"
        ) from None


def load_model(
    cls: Any,
    model_path: str,
    *,
    config: Mapping[str, Any] | None = None,
    spaces: tuple[gym.Space, gym.Space] | None = None,
    **kwargs: Any,
) -> Any:
    """``cls.load(model_path, **kwargs)`` with nothing of the file unpickled.

    Every pickled entry of the file's ``data`` is replaced (:func:`replacements`); the weights
    are read by SB3 with ``torch.load(weights_only=True)``. Any failure to read the file is one
    ValueError: a file cut short can fail deep inside SB3 or torch with almost any exception (a
    zip record that ends inside ``policy.pth``'s own archive raises ``AssertionError``).

    Args:
        cls: The SB3 algorithm class.
        model_path: The ``model.zip``.
        config: The run's ``config.json``; default: the one beside ``model_path``.
        spaces: ``(observation_space, action_space)`` the model was trained with; default: those
            of the env ``config`` names.
        **kwargs: For ``cls.load`` (``env``, ``device``, ...).

    Raises:
        ValueError: If the file cannot be read, holds a pickled entry with no replacement, or
            (without ``config``) has no readable ``config.json`` beside it.
    """
    if config is None:
        config = read_config(
            os.path.join(os.path.dirname(os.path.abspath(model_path)), CONFIG_NAME)
        )
    if spaces is None:
        if not config.get("env_id"):
            raise ValueError(
                f"{model_path}: its config.json names no env_id to take the spaces from"
            )
        spaces = trained_spaces(config, config["env_id"], config.get("env_kwargs") or {})
    known = replacements(cls, config, spaces)
    pickled = pickled_entries(model_path)
    unknown = [k for k in pickled if k not in known]
    if unknown:
        raise ValueError(
            f"refusing to load {model_path}: it holds pickled entries smcspo-gym does not "
            f"replace ({', '.join(unknown)}), and unpickling them could run code"
        )
    check_weights_only(model_path)
    try:
        custom = {k: known[k] for k in pickled}  # the file's JSON entries stay as they are
        return cls.load(model_path, custom_objects=custom, **kwargs)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - see the docstring
        raise ValueError(
            f"cannot read the model {model_path}: {type(exc).__name__}: {exc}"
        ) from None
