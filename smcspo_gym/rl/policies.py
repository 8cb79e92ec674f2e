"""Trained Stable-Baselines3 policies: the env each one needs, and loading them back.

A training run (:mod:`smcspo_gym.rl.train`) writes ``model.zip`` and, beside it, ``config.json``
holding the env id and options, the algorithm and, for a residual policy, the
:class:`~smcspo_gym.envs.wrappers.ResidualAction` settings. :func:`load_trained` reads both and
returns the env the policy must act in together with the model, so that
``smcspo-eval --agents residual:PATH`` or ``rl:PATH`` can run it like any other agent: importing
this module registers :class:`TrainedPolicyLoader` for both prefixes with the agent-name registry
(:func:`smcspo_gym.agent_names.register_loader`), which sits below the RL layer and so does not
import it.

**Model files are code, in part.** SB3's ``model.zip`` stores some of the model's attributes
(its spaces, its learning-rate schedule, its policy class, ...) as cloudpickle, and unpickling
a file made by someone else can run any code they put there. :func:`load_model` therefore
never lets SB3 unpickle them: it reads the list of the file's pickled entries from its
``data`` JSON and hands SB3 a replacement for every one of them (``custom_objects``), built
from our own ``config.json`` and the env it names; a pickled entry it has no replacement for
is refused. The weights (``policy.pth`` and the optimisers) are first read with
``torch.load(..., weights_only=True)``, which unpickles only tensors and plain containers, and
refused if they hold anything else; SB3 then loads them the same way.
The replay buffer of a checkpoint (``replay_buffer_*.npz``, read by ``--resume``) is plain
NumPy arrays, read with ``allow_pickle=False`` (:mod:`smcspo_gym.rl.checkpoints`).
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import Any

import gymnasium as gym

from smcspo_gym.agent_names import register_loader
from smcspo_gym.rl.run_dir import CONFIG_NAME, MODEL_NAME, read_config, resolve_model_path

__all__ = [
    "ALGOS",
    "CONFIG_NAME",
    "MODEL_NAME",
    "RL_HINT",
    "TrainedPolicyLoader",
    "algo_class",
    "load_model",
    "load_trained",
    "read_config",
    "replacements",
    "resolve_model_path",
    "wrap_env",
]

ALGOS = ("sac", "td3", "ppo")
RL_HINT = 'stable-baselines3 is needed for trained policies: pip install ".[rl]"'
#: What the help texts say where a model path is taken.
UNTRUSTED_HINT = (
    "model files are partly pickled: smcspo-gym loads them without unpickling "
    "(see docs/residual-rl.md), but only use model files you trust"
)


def algo_class(algo: str) -> type:
    """The Stable-Baselines3 class of ``algo`` (``"sac"``, ``"td3"`` or ``"ppo"``).

    Raises:
        ValueError: For another name.
        ImportError: If stable-baselines3 is not installed, with the install hint.
    """
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    try:
        import stable_baselines3 as sb3
    except ImportError as exc:
        raise ImportError(RL_HINT) from exc
    return {"sac": sb3.SAC, "td3": sb3.TD3, "ppo": sb3.PPO}[algo]


def wrap_env(env: gym.Env, residual: dict[str, Any] | None) -> gym.Env:
    """Wrap ``env`` as a saved config says: in ResidualAction, or not at all for pure RL.

    Args:
        env: A smcspo-gym env.
        residual: The ``residual`` entry of a ``config.json`` (``scale``, ``hold_steps``,
            ``estimate_scales``, ``base``, ``base_kwargs``), or ``None`` for pure RL.

    Raises:
        ValueError: For an unknown base controller (:mod:`smcspo_gym.rl.bases`).
    """
    if residual is None:
        return env
    from smcspo_gym.envs.wrappers import ResidualAction
    from smcspo_gym.rl.bases import build_base

    base = build_base(residual.get("base", "smcspo"), env, **residual.get("base_kwargs", {}))
    return ResidualAction(
        env,
        base,
        scale=residual["scale"],
        hold_steps=residual["hold_steps"],
        estimate_scales=residual["estimate_scales"],
    )


def load_trained(
    path: str | os.PathLike[str], env_id: str, env_kwargs: dict[str, Any] | None = None
) -> tuple[gym.Env, Any]:
    """Rebuild the env a saved policy needs and load the policy (without unpickling it).

    Args:
        path: ``model.zip`` written by ``smcspo-train``, or its run directory.
        env_id: The env to act in, e.g. ``"PUMA560-v0"``.
        env_kwargs: Options of that env (as from ``--set``).

    Returns:
        ``(env, model)``: ``gym.make(env_id, **env_kwargs)`` (with the tachometer when the
        residual's base reads measured velocity, SMC or CTM), wrapped in
        :class:`~smcspo_gym.envs.wrappers.ResidualAction` with the saved settings for a residual
        policy (plain for pure RL), and the SB3 model, whose ``predict`` follows SB3's
        ``PolicyPredictor`` protocol on that env's observations.

    Raises:
        FileNotFoundError: If the model or its ``config.json`` is missing.
        ValueError: If either is corrupt or unreadable, the model file holds a pickled entry
            that cannot be replaced (see the module docstring), or the env's spaces do not
            match the model's.
        ImportError: If stable-baselines3 is not installed.
    """
    model_path, config_path = resolve_model_path(path)
    config = read_config(config_path)
    cls = algo_class(config["algo"])
    env_kwargs = dict(env_kwargs or {})
    residual = config["residual"]
    if residual is not None:
        from smcspo_gym.rl.bases import needs_velocity

        if needs_velocity(residual.get("base", "smcspo")):  # SMC, CTM: the tachometer
            env_kwargs["velocity_sensor"] = True
    spaces = _trained_spaces(config, env_id, env_kwargs)
    model = load_model(cls, model_path, config=config, spaces=spaces, device="cpu")
    env = gym.make(env_id, **env_kwargs)
    try:
        _check_space(env, model, "action_space", model_path, config, env_id)
        env = wrap_env(env, config["residual"])
        _check_space(env, model, "observation_space", model_path, config, env_id)
    except ValueError:
        env.close()
        raise
    return env, model


def _trained_spaces(
    config: dict[str, Any], env_id: str, env_kwargs: dict[str, Any]
) -> tuple[gym.Space, gym.Space]:
    """``(observation_space, action_space)`` of the env a run trained on, from its config.json.

    The env is the one ``config.json`` names (``env_id``, ``env_kwargs``, the residual wrapper);
    a config without ``env_id`` (not written by smcspo-train) falls back to the env to act in.
    """
    trained_id = config.get("env_id") or env_id
    kwargs = config.get("env_kwargs") if "env_id" in config else env_kwargs
    env = wrap_env(gym.make(trained_id, **(kwargs or {})), config["residual"])
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def replacements(
    cls: type, config: dict[str, Any], spaces: tuple[gym.Space, gym.Space]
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


def _check_weights_only(model_path: str) -> None:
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
    config: dict[str, Any] | None = None,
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
        spaces = _trained_spaces(config, config["env_id"], config.get("env_kwargs") or {})
    known = replacements(cls, config, spaces)
    pickled = pickled_entries(model_path)
    unknown = [k for k in pickled if k not in known]
    if unknown:
        raise ValueError(
            f"refusing to load {model_path}: it holds pickled entries smcspo-gym does not "
            f"replace ({', '.join(unknown)}), and unpickling them could run code"
        )
    _check_weights_only(model_path)
    try:
        custom = {k: known[k] for k in pickled}  # the file's JSON entries stay as they are
        return cls.load(model_path, custom_objects=custom, **kwargs)
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:  # noqa: BLE001 - see the docstring
        raise ValueError(
            f"cannot read the model {model_path}: {type(exc).__name__}: {exc}"
        ) from None


def _check_space(
    env: gym.Env, model: Any, name: str, model_path: str, config: dict[str, Any], env_id: str
) -> None:
    have, want = getattr(env, name).shape, getattr(model, name).shape
    if have != want:
        raise ValueError(
            f"{model_path} was trained on {config.get('env_id')} with an {name} of shape {want}; "
            f"{env_id} gives {have}"
        )


class TrainedPolicyLoader:
    """The loader of ``residual:PATH`` or ``rl:PATH``, handed down to the agent-name registry.

    Each refuses the other's model: ``config.json`` records ``residual`` (the
    :class:`~smcspo_gym.envs.wrappers.ResidualAction` settings, with its ``base``) for a residual
    policy and ``null`` for a pure-RL one (``smcspo-train --no-residual``).

    Args:
        prefix: ``"residual"`` or ``"rl"``.
    """

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.residual = prefix == "residual"

    def check(self, path: str) -> None:
        """Refuse a model of the other kind, or one without a readable ``config.json``.

        Raises:
            FileNotFoundError: If the model or its ``config.json`` is missing.
            ValueError: If ``config.json`` is unreadable, or records the other kind.
        """
        model_path, config_path = resolve_model_path(path)
        residual = read_config(config_path)["residual"]
        label = f"{self.prefix}:{path}"
        if self.residual and residual is None:
            raise ValueError(
                f"agent {label!r}: {model_path} is a pure-RL policy (its {CONFIG_NAME} records "
                f"residual: null, as smcspo-train --no-residual writes); name it rl:{path}"
            )
        if not self.residual and residual is not None:
            base = residual.get("base", "smcspo") if isinstance(residual, dict) else "?"
            raise ValueError(
                f"agent {label!r}: {model_path} is a residual policy on the base {base} (its "
                f"{CONFIG_NAME} records residual.base = {base!r}); name it residual:{path}"
            )

    def load(self, path: str, env_id: str, env_kwargs: dict[str, Any]) -> tuple[gym.Env, Any]:
        """:func:`load_trained`, after :meth:`check`."""
        self.check(path)
        return load_trained(path, env_id, env_kwargs)

    def env_id(self, path: str) -> str | None:
        """The ``env_id`` its ``config.json`` names (``None`` if none: not smcspo-train's).

        Raises:
            FileNotFoundError: If the model or its ``config.json`` is missing.
            ValueError: If ``config.json`` is unreadable.
        """
        env_id = read_config(resolve_model_path(path)[1]).get("env_id")
        return str(env_id) if env_id else None


# The RL layer hands its loaders down to the registry (which imports nothing above it).
register_loader("residual", TrainedPolicyLoader("residual"))
register_loader("rl", TrainedPolicyLoader("rl"))
