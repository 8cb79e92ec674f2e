"""Trained Stable-Baselines3 policies: loading one back with the env it needs.

A training run (:mod:`smcspo_gym.rl.train`) writes ``model.zip`` and, beside it, ``config.json``
holding the env id and options, the algorithm and, for a residual policy, the
:class:`~smcspo_gym.envs.wrappers.ResidualAction` settings. :func:`load_trained` reads both once
(a :class:`~smcspo_gym.rl.run_dir.SavedRun`) and returns the env the policy must act in together
with the model, so that ``smcspo-eval --agents residual:PATH`` or ``rl:PATH`` can run it like any
other agent: importing this module registers :class:`TrainedPolicyLoader` for both prefixes with
the agent-name registry (:func:`smcspo_gym.agent_names.register_loader`), which sits below the
RL layer and so does not import it.

The jobs this builds on have their own modules: the algorithms (:mod:`smcspo_gym.rl.algos`),
the env wrapper a run asks for (:mod:`smcspo_gym.rl.wrapping`) and reading model files without
unpickling them (:mod:`smcspo_gym.rl.model_files`, where the safety of model files is
explained). Their names stay importable from here, as before the split.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym

from smcspo_gym.agent_names import register_loader
from smcspo_gym.rl.algos import ALGOS, RL_HINT, algo_class
from smcspo_gym.rl.model_files import (
    UNTRUSTED_HINT,
    check_weights_only,
    load_model,
    pickled_entries,
    replacements,
)
from smcspo_gym.rl.run_dir import (
    CONFIG_NAME,
    MODEL_NAME,
    SavedRun,
    read_config,
    resolve_model_path,
)
from smcspo_gym.rl.wrapping import trained_spaces, wrap_env

__all__ = [
    "ALGOS",
    "CONFIG_NAME",
    "MODEL_NAME",
    "RL_HINT",
    "UNTRUSTED_HINT",
    "SavedRun",
    "TrainedPolicyLoader",
    "algo_class",
    "check_weights_only",
    "load_model",
    "load_trained",
    "pickled_entries",
    "read_config",
    "replacements",
    "resolve_model_path",
    "trained_spaces",
    "wrap_env",
]


def load_trained(
    path: str | os.PathLike[str] | SavedRun,
    env_id: str,
    env_kwargs: dict[str, Any] | None = None,
) -> tuple[gym.Env, Any]:
    """Rebuild the env a saved policy needs and load the policy (without unpickling it).

    Args:
        path: ``model.zip`` written by ``smcspo-train``, or its run directory, or the
            :class:`~smcspo_gym.rl.run_dir.SavedRun` already read from one.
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
            that cannot be replaced (:mod:`smcspo_gym.rl.model_files`), or the env's spaces do
            not match the model's.
        ImportError: If stable-baselines3 is not installed.
    """
    run = path if isinstance(path, SavedRun) else SavedRun.open(path)
    cls = algo_class(run.algo)
    env_kwargs = dict(env_kwargs or {})
    residual = run.residual
    if residual is not None:
        from smcspo_gym.rl.bases import needs_velocity

        if needs_velocity(residual.get("base", "smcspo")):  # SMC, CTM: the tachometer
            env_kwargs["velocity_sensor"] = True
    spaces = trained_spaces(run.config, env_id, env_kwargs)
    model = load_model(cls, run.model_path, config=run.config, spaces=spaces, device="cpu")
    env = gym.make(env_id, **env_kwargs)
    try:
        _check_space(env, model, "action_space", run, env_id)
        env = wrap_env(env, residual)
        _check_space(env, model, "observation_space", run, env_id)
    except ValueError:
        env.close()
        raise
    return env, model


def _check_space(env: gym.Env, model: Any, name: str, run: SavedRun, env_id: str) -> None:
    have, want = getattr(env, name).shape, getattr(model, name).shape
    if have != want:
        raise ValueError(
            f"{run.model_path} was trained on {run.env_id} with an {name} of shape {want}; "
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

    def check(self, path: str) -> SavedRun:
        """Refuse a model of the other kind, or one without a readable ``config.json``.

        Returns:
            The run, read once, for :func:`load_trained`.

        Raises:
            FileNotFoundError: If the model or its ``config.json`` is missing.
            ValueError: If ``config.json`` is unreadable, or records the other kind.
        """
        run = SavedRun.open(path)
        residual = run.config["residual"]
        label = f"{self.prefix}:{path}"
        if self.residual and residual is None:
            raise ValueError(
                f"agent {label!r}: {run.model_path} is a pure-RL policy (its {CONFIG_NAME} "
                f"records residual: null, as smcspo-train --no-residual writes); name it rl:{path}"
            )
        if not self.residual and residual is not None:
            base = residual.get("base", "smcspo") if isinstance(residual, dict) else "?"
            raise ValueError(
                f"agent {label!r}: {run.model_path} is a residual policy on the base {base} (its "
                f"{CONFIG_NAME} records residual.base = {base!r}); name it residual:{path}"
            )
        return run

    def load(self, path: str, env_id: str, env_kwargs: dict[str, Any]) -> tuple[gym.Env, Any]:
        """:func:`load_trained`, after :meth:`check` (``config.json`` is read once)."""
        return load_trained(self.check(path), env_id, env_kwargs)

    def env_id(self, path: str) -> str | None:
        """The ``env_id`` its ``config.json`` names (``None`` if none: not smcspo-train's).

        Raises:
            FileNotFoundError: If the model or its ``config.json`` is missing.
            ValueError: If ``config.json`` is unreadable.
        """
        return SavedRun.open(path).env_id


# The RL layer hands its loaders down to the registry (which imports nothing above it).
register_loader("residual", TrainedPolicyLoader("residual"))
register_loader("rl", TrainedPolicyLoader("rl"))
