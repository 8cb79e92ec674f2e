"""The base controllers a residual policy can learn on top of (``smcspo-train --base``).

Named as in ``smcspo-eval``, by the one registry :mod:`smcspo_gym.agent_names`, which also says
which agents are no base (``base_refusal``: the oracle ``smcspo-ff-oracle``, the trained
policies ``residual:PATH`` and ``rl:PATH``), and why:

- ``smcspo``: SMCSPO, eqs. (21)-(37), position-only;
- ``smcspo-so``: SMCSPO on the sliding observer of eq. (15), position-only;
- ``smcspo-ff`` (the default): SMCSPO plus the Coulomb feedforward whose levels one calibration
  episode on the robot's default reference identifies
  (:mod:`smcspo_gym.evaluation.calibration`); the training calibrates once and records the
  levels in config.json (``base_kwargs``), so the saved policy always runs on the same base;
- ``smc``, ``ctm``: eqs. (53)/(54) on measured velocity; their env gets the tachometer
  (``velocity_sensor=True``), as in ``smcspo-eval``;
- ``LAW:OBSERVER`` (``smc:eso``, ``ctm:dob``, ... for every name of
  :data:`agents.observers.NAMES`) and ``adrc`` (``ctm:eso``): the laws on an observer,
  position-only;
- ``package.module:factory``: ``factory(env)`` returns the base (:mod:`smcspo_gym.factories`);
  its env gets the tachometer if the factory has ``velocity_sensor = True``, as in
  ``smcspo-eval`` and ``smcspo-sweep``.

The residual's observation appends the base's ``estimate`` (``qd_hat``, ``perturbation_hat``,
``s_hat``) where it has one; see :class:`~smcspo_gym.envs.wrappers.ResidualAction`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from smcspo_gym import agent_names
from smcspo_gym.agent_names import base_names

#: The base names besides ``LAW:OBSERVER`` and ``package.module:factory`` (from the registry).
BASES = tuple(n for n in base_names() if ":" not in n)
#: The laws that take ``:OBSERVER``.
LAWS = agent_names.LAWS


def _split(name: str) -> tuple[str, str | None]:
    law, sep, observer = name.partition(":")
    return law, (observer if sep else None)


def check_base(name: str) -> str:
    """``name`` if it can be the base of a residual, as the agent-name registry says.

    Every agent of :data:`smcspo_gym.agent_names.AGENT_NAMES` is named as in ``smcspo-eval``;
    those with a ``base_refusal`` (the oracle, the trained policies) are refused with it.

    Raises:
        ValueError: For an unknown name, observer or factory, or an agent that is no base,
            naming it and why.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"base must be a controller name, got {name!r}")
    key = name.lower() if name.upper() == "SMCSPO" else name  # "SMCSPO": configs before 0.2
    law, observer = _split(key)
    if observer is not None and law in agent_names.TRAINED_PREFIXES:  # no file read for this
        raise ValueError(f"base {name!r} cannot carry a residual: {agent_names.TRAINED_REFUSAL}")
    try:
        refusal = agent_names.base_refusal(key)
    except ValueError as exc:
        if not str(exc).startswith("unknown agent"):  # a bad observer or factory, named
            raise ValueError(str(exc).replace(f"agent {key!r}", f"base {name!r}")) from None
        raise ValueError(f"unknown base {name!r}: bases are {', '.join(base_names())}") from None
    if refusal is not None:
        raise ValueError(f"base {name!r} cannot carry a residual: {refusal}")
    return key


def needs_velocity(name: str) -> bool:
    """Whether the base's env needs a tachometer (the registry's one answer).

    Plain SMC and CTM read measured velocity (eqs. (53)-(54)); a factory with
    ``velocity_sensor = True`` asks for it.
    """
    return agent_names.needs_velocity(check_base(name))


def base_kwargs(name: str, env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """What a base needs recorded to be rebuilt exactly: ``smcspo-ff``'s identified levels.

    ``smcspo-ff`` is calibrated here, once, on ``gym.make(env_id, **env_kwargs)`` with its
    default reference (the paper's) and default episode length, as a classical engineer would
    before training (and as the RL evaluation calibrates its ``smcspo_ff``).
    """
    if check_base(name) != "smcspo-ff":
        return {}
    import gymnasium as gym

    from smcspo_gym.evaluation.calibration import identify_coulomb

    options = {k: v for k, v in env_kwargs.items() if k not in ("trajectory", "episode_seconds")}
    env = gym.make(env_id, **options)
    try:
        return {"levels": identify_coulomb(env).levels.tolist()}
    finally:
        env.close()


def _env_id(env: Any) -> str:
    """The registered id an env was made from (``gym.make``), for a fresh one like it."""
    spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
    if spec is None:
        raise ValueError(
            "smcspo-ff needs its calibration levels (base_kwargs={'levels': ...}) for an env "
            "not made by gym.make"
        )
    return spec.id.split(":")[-1]


def lambda_scalable(name: str) -> bool:
    """Whether base ``name`` has the paper's ``lambda_d`` to scale (the classical laws do)."""
    key = check_base(name)
    law = _split("ctm:eso" if key == "adrc" else key)[0]
    return law in (*LAWS, "smcspo", "smcspo-so", "smcspo-ff")


def build_base(name: str, env: Any, lambda_scale: float = 1.0, **kwargs: Any) -> Any:
    """The base controller ``name`` for ``env`` (``kwargs`` go to the controller's ``from_env``).

    Args:
        name: The base (see the module docstring).
        env: The env it controls.
        lambda_scale: The factor on the paper's ``lambda_d`` (SMCSPO's design rule, which the
            frontier suite scales the same way: ``smcspo x2``); 1 leaves the base as it is.
        **kwargs: The controller's own (``smcspo-ff``: ``levels``).

    Raises:
        ValueError: For an unknown base, SMC/CTM on a position-only env (saying to give the
            env a tachometer, ``velocity_sensor=True``), or a ``lambda_scale`` on a factory.
    """
    from agents import SMCSPO

    key = check_base(name)
    if lambda_scale != 1.0:
        if not lambda_scalable(key):
            raise ValueError(f"a lambda_d scale is for the classical laws, not base {name!r}")
        paper = np.asarray(SMCSPO.from_env(env).lambda_d, float)
        kwargs = {**kwargs, "lambda_d": paper * float(lambda_scale)}
    return _build(key, env, **kwargs)


def _build(key: str, env: Any, **kwargs: Any) -> Any:
    """The base ``key`` (checked) for ``env``."""
    from agents import CTM, SMC, SMCSPO

    law, observer = _split(key)
    if key == "smcspo":
        return SMCSPO.from_env(env, **kwargs)
    if key == "smcspo-so":  # SMCSPO on the sliding observer of eq. (15)
        return SMCSPO.from_env(env, observer="so", **kwargs)
    if key == "smcspo-ff":
        from agents import FeedforwardSMCSPO
        from smcspo_gym.evaluation.calibration import feedforward_agent

        levels = kwargs.pop("levels", None)
        if levels is None:  # not recorded: calibrate once on a fresh env of the same options
            base = env.unwrapped
            options = {k: v for k, v in base.options.as_kwargs().items() if k != "render_mode"}
            levels = base_kwargs(key, f"smcspo_gym:{_env_id(env)}", options)["levels"]
        if kwargs:  # a scaled lambda_d: the same agent, built with it
            return FeedforwardSMCSPO.from_env(env, levels=np.array(levels), **kwargs)
        return feedforward_agent(key, env, levels=np.array(levels))
    if key == "adrc":
        law, observer = "ctm", "eso"
    if law in LAWS:
        cls = SMC if law == "smc" else CTM
        extra = {} if observer is None else {"observer": observer}
        return cls.from_env(env, **extra, **kwargs)
    from smcspo_gym.factories import build_agent

    return build_agent(key, env)
