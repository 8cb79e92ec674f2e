"""The agents' common part: SB3's ``PolicyPredictor`` protocol over the paper's laws.

:class:`AgentBase` parses and checks observations, handles batches of one and episode starts,
and builds an agent from an env (:meth:`AgentBase.from_env`, by name only: the env's nominal
model, control period and observation size). The laws themselves are in
:mod:`agents.controllers`.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, Self

import numpy as np

from agents.design import model_gains, per_joint_gain
from agents.inertia import solver_for

FLOAT64 = np.dtype(np.float64)


class NominalModel(Protocol):
    """What an agent may know of the plant: the inertia matrix ``I(q)``."""

    n_joints: int

    def inertia(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix at ``q``, shape (n, n)."""
        ...


FLOAT64 = np.dtype(np.float64)


def starts(episode_start: Any) -> bool:
    """``episode_start[0]`` as a bool (an array of one bool, as SB3 and ``run_episode`` pass)."""
    if type(episode_start) is np.ndarray and episode_start.shape == (1,):
        return bool(episode_start[0])
    return bool(np.asarray(episode_start).ravel()[0])


def paper_defaults(model: Any, lambda_d: Any, robust_gain: Any) -> tuple[Any, Any]:
    """``lambda_d`` and ``robust_gain`` per joint, each defaulting to the model's paper gains.

    Raises:
        ValueError: If one is ``None`` and the model carries no default for it.
    """
    robot = getattr(model, "robot", None)
    paper = model_gains(model)  # the paper's, or those a URDF arm's model carries
    if lambda_d is None:
        lambda_d = paper.get("lambda_d")
    if robust_gain is None:
        robust_gain = paper.get("robust_gain")
    if lambda_d is None or robust_gain is None:
        raise ValueError(
            f"no paper defaults for robot {robot!r}: pass lambda_d and robust_gain explicitly"
        )
    n = int(model.n_joints)
    return per_joint_gain("lambda_d", lambda_d, n), per_joint_gain("robust_gain", robust_gain, n)


def check_single_env(env: Any, agent: str) -> None:
    """A TypeError if ``env`` is a vector env (gymnasium or SB3): one agent serves one env."""
    num_envs = getattr(env, "num_envs", None)
    if num_envs is None:
        return
    raise TypeError(
        f"{agent} serves one env, but got the vector env {type(env).__name__} of {num_envs} "
        f"sub-env(s): an agent is stateful (its observer follows one arm), so build one agent per "
        f"sub-env, e.g. [{agent}.from_env(e) for e in vec.envs] for a gymnasium SyncVectorEnv or "
        f"an SB3 DummyVecEnv, or [{agent}.from_env(gym.make(env_id)) for _ in range(n)]"
    )


def env_parts(
    env: Any, nominal: str | NominalModel | None, agent: str = "agent"
) -> tuple[NominalModel, float, int]:
    """Read the nominal model, control period and observation size of an env, by name only.

    ``nominal=None`` is the env's default model, ``env.unwrapped.nominal_model`` (the paper's
    on its arms, ``"rigid"`` on an arm from a URDF).
    """
    check_single_env(env, agent)
    base = env.unwrapped
    if nominal is None:
        nominal = base.nominal_model
    if isinstance(nominal, str):
        models = getattr(base, "nominal_models", {"paper": base.nominal_model})
        if nominal not in models:
            raise ValueError(f"nominal must be one of {sorted(models)}, got {nominal!r}")
        model = models[nominal]
    else:
        model = nominal
    return model, float(base.dt), int(np.prod(env.observation_space.shape))


class AgentBase:
    """Observation parsing, batching and reset handling shared by the three controllers."""

    needs_velocity = False

    def __init__(self, nominal_model: NominalModel, dt: float) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive control period in seconds, got {dt!r}")
        self.nominal_model = nominal_model
        self.dt = float(dt)
        self.n = int(nominal_model.n_joints)
        # I(q) once per q, shared with the env and the observers (agents.inertia).
        self._solver = solver_for(nominal_model)
        self._needs_reset = True
        n = self.n
        self._sizes = (5 * n,) if self.needs_velocity else (4 * n, 5 * n)
        self._shapes = tuple((size,) for size in self._sizes)

    @classmethod
    def from_env(cls, env: Any, nominal: str | NominalModel | None = None, **kwargs: Any) -> Self:
        """Build from ``env.unwrapped.nominal_model`` (or ``nominal_models[nominal]``) and ``dt``.

        Args:
            env: A smcspo-gym env (or any env exposing those attributes).
            nominal: ``None`` (default): the env's default model (``"paper"`` on the paper's
                arms, ``"rigid"`` on an arm from a URDF such as the Panda); or a name of
                ``env.unwrapped.nominal_models`` (``"paper"``, ``"paper+motor"`` (PUMA: plus
                reflected rotor inertia), ``"rigid"``, ``"diagonal"``), or a nominal model.
            **kwargs: Passed to the constructor (``lambda_d``, ``robust_gain``, ...).

        Raises:
            ValueError: If the env's observation does not suit the agent, e.g. SMC or CTM on a
                position-only env.
        """
        model, dt, size = env_parts(env, nominal, cls.__name__)
        agent = cls(model, dt, **kwargs)
        agent._check_obs_size(size)
        return agent

    def _check_obs_size(self, size: int) -> None:
        n = self.n
        allowed = self._sizes
        if size in allowed:
            return
        name = type(self).__name__
        if self.needs_velocity and size == 4 * n:
            raise ValueError(
                f"{name} uses measured joint velocity (eq. (53)/(54), the paper's tachometers), "
                f"but the observation has only {size} = 4n entries (position-only): make the env "
                f"with velocity_sensor=True, e.g. gym.make(env_id, velocity_sensor=True), or run "
                f"the law on an observer, e.g. {name}.from_env(env, observer='eso')"
            )
        raise ValueError(
            f"{name} expects an observation of {' or '.join(map(str, allowed))} entries "
            f"([q, q_ref, qd_ref, qdd_ref{', qd_measured' if self.needs_velocity else ''}] with "
            f"n = {n} joints), got {size}"
        )

    def reset(self) -> None:
        """Clear all internal state; the next ``predict`` starts a new episode."""
        self._needs_reset = True

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Joint torques (N*m) for an observation, SB3 ``PolicyPredictor`` style.

        A batch of one observation (shape ``(1, d)``, as from a one-env VecEnv) gives a batch of
        one action. ``episode_start[0]`` true resets the agent first; so does the first call.

        ``predict`` before :meth:`reset` is therefore safe, and not refused as an observer's
        ``update`` before ``reset(q0)`` is: an observer cannot start without the first measured
        position, which ``update`` is not given, while an agent takes it from its first
        observation and starts its observer there, exactly as after ``reset()`` (bit for bit;
        ``tests/controllers/test_agent_api.py``). SB3's ``evaluate_policy`` relies on this: it
        calls ``predict`` with ``episode_start`` and never ``reset``. What is not safe is a new
        episode without either: call ``reset()`` or pass ``episode_start`` at its first step.

        Args:
            observation: The env's observation, shape ``(d,)`` or ``(1, d)``.
            state: Unused (the agent keeps its own state); returned as given.
            episode_start: Optional array of one bool.
            deterministic: Unused: the controllers are deterministic.

        Returns:
            The torques and ``state``.

        Raises:
            ValueError: For an observation of the wrong size, a non-finite one, or a batch of
                more than one (an agent holds one observer: use one agent per env).
        """
        if (
            type(observation) is np.ndarray
            and observation.shape in self._shapes
            and observation.dtype is FLOAT64  # (another equal dtype object: the general path)
        ):
            values = observation.tolist()
            if math.isfinite(sum(values)):  # fast path: one valid observation, as run_episode's
                if episode_start is not None and starts(episode_start):
                    self._needs_reset = True
                return self._act(observation, values), state
        obs = np.asarray(observation, dtype=float)
        batched = obs.ndim == 2
        if batched:
            if obs.shape[0] != 1:
                raise ValueError(
                    f"{type(self).__name__} is stateful and serves one env; got a batch of "
                    f"{obs.shape[0]} observations: use one agent per env"
                )
            obs = obs[0]
        if obs.ndim != 1:
            raise ValueError(f"observation must be 1-D (or a batch of one), got shape {obs.shape}")
        self._check_obs_size(obs.size)
        if not np.all(np.isfinite(obs)):
            raise ValueError(f"observation has non-finite entries: {obs}")
        if episode_start is not None and starts(episode_start):
            self._needs_reset = True
        action = self._act(obs, obs.tolist())
        return (action[None, :] if batched else action), state

    def _act(self, obs: np.ndarray, values: list[float]) -> np.ndarray:
        """Torques for one valid observation, given also as plain floats (``obs.tolist()``)."""
        raise NotImplementedError
