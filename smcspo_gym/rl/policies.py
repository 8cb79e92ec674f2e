"""Trained Stable-Baselines3 policies: the env each one needs, and loading them back.

A training run (:mod:`smcspo_gym.rl.train`) writes ``model.zip`` and, beside it, ``config.json``
holding the env id and options, the algorithm and, for a residual policy, the
:class:`~smcspo_gym.envs.wrappers.ResidualAction` settings. :func:`load_trained` reads both and
returns the env the policy must act in together with the model, so that
``smcspo-eval --agents residual:PATH`` or ``rl:PATH`` can run it like any other agent.
"""

from __future__ import annotations

import json
import os
from typing import Any

import gymnasium as gym

CONFIG_NAME = "config.json"
MODEL_NAME = "model.zip"
ALGOS = ("sac", "td3", "ppo")
RL_HINT = 'stable-baselines3 is needed for trained policies: pip install ".[rl]"'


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
        ValueError: For a base controller other than SMCSPO.
    """
    if residual is None:
        return env
    from agents import SMCSPO
    from smcspo_gym.envs.wrappers import ResidualAction

    if residual.get("base", "SMCSPO") != "SMCSPO":
        raise ValueError(f"unknown residual base controller {residual['base']!r}")
    base = SMCSPO.from_env(env, **residual.get("base_kwargs", {}))
    return ResidualAction(
        env,
        base,
        scale=residual["scale"],
        hold_steps=residual["hold_steps"],
        estimate_scales=residual["estimate_scales"],
    )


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


def read_config(config_path: str) -> dict[str, Any]:
    """Read a run's ``config.json``.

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


def load_trained(
    path: str | os.PathLike[str], env_id: str, env_kwargs: dict[str, Any] | None = None
) -> tuple[gym.Env, Any]:
    """Rebuild the env a saved policy needs and load the policy.

    Args:
        path: ``model.zip`` written by ``smcspo-train``, or its run directory.
        env_id: The env to act in, e.g. ``"PUMA560-v0"``.
        env_kwargs: Options of that env (as from ``--set``).

    Returns:
        ``(env, model)``: ``gym.make(env_id, **env_kwargs)``, wrapped in
        :class:`~smcspo_gym.envs.wrappers.ResidualAction` with the saved settings for a residual
        policy (plain for pure RL), and the SB3 model, whose ``predict`` follows SB3's
        ``PolicyPredictor`` protocol on that env's observations.

    Raises:
        FileNotFoundError: If the model or its ``config.json`` is missing.
        ValueError: If either is corrupt or unreadable, or the env's spaces do not match the
            model's.
        ImportError: If stable-baselines3 is not installed.
    """
    model_path, config_path = resolve_model_path(path)
    config = read_config(config_path)
    cls = algo_class(config["algo"])
    model = load_model(cls, model_path, device="cpu")
    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        _check_space(env, model, "action_space", model_path, config, env_id)
        env = wrap_env(env, config["residual"])
        _check_space(env, model, "observation_space", model_path, config, env_id)
    except ValueError:
        env.close()
        raise
    return env, model


def load_model(cls: Any, model_path: str, **kwargs: Any) -> Any:
    """``cls.load(model_path, **kwargs)``, with any failure to read it as one ValueError.

    A file cut short can fail deep inside SB3 or torch with almost any exception (a zip record
    that ends inside ``policy.pth``'s own archive raises ``AssertionError``), so all of them are
    reported as the one fact that matters: the model file cannot be read.
    """
    try:
        return cls.load(model_path, **kwargs)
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
