"""The Stable-Baselines3 algorithms of ``smcspo-train``: their classes and constructor arguments.

:data:`ALGOS` names them; :func:`algo_class` imports SB3 only when called (with the install hint
when it is missing); :func:`sb3_kwargs` turns a run's flat hyperparameters
(:func:`smcspo_gym.rl.config.default_hyperparameters`) into SB3's constructor arguments; and
:func:`zero_initial_action` makes an untrained residual policy exactly its base.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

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


def sb3_kwargs(algo: str, hyper: Mapping[str, Any], n_actions: int) -> dict[str, Any]:
    """Split the flat hyperparameters into SB3's constructor arguments.

    ``net_arch`` and ``log_std_init`` go to ``policy_kwargs``; ``action_noise_sigma`` (TD3)
    becomes SB3's ``NormalActionNoise`` over the ``n_actions`` actions.
    """
    kwargs = dict(hyper)
    policy_kwargs: dict[str, Any] = {"net_arch": list(kwargs.pop("net_arch"))}
    if "log_std_init" in kwargs:
        policy_kwargs["log_std_init"] = kwargs.pop("log_std_init")
    sigma = kwargs.pop("action_noise_sigma", None)
    if sigma is not None:
        from stable_baselines3.common.noise import NormalActionNoise

        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), sigma * np.ones(n_actions))
    return kwargs | {"policy_kwargs": policy_kwargs}


def zero_initial_action(model: Any) -> None:
    """Zero the policy's output layer, so the untrained deterministic residual is exactly 0.

    A residual policy then starts as SMCSPO alone rather than as SMCSPO plus a random offset
    (the "residual that makes the base worse at initialisation" pitfall); gradients still reach
    the layer through its inputs. SAC: ``actor.mu``; TD3: the last linear layer of ``actor.mu``
    (and of the target actor); PPO: ``policy.action_net``.
    """
    import torch

    layers = []
    policy = model.policy
    if hasattr(policy, "action_net"):  # PPO
        layers.append(policy.action_net)
    else:
        for actor in (policy.actor, getattr(policy, "actor_target", None)):
            if actor is None:
                continue
            mu = actor.mu
            linear = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
            layers.append(linear[-1])
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()
