"""The naive baseline: a PD law on finite-differenced positions (``pd-fd``), no model, no observer.

It is the 0 anchor of the ``track-v1`` benchmark score (``smcspo_gym.benchmark``): what a
controller does that knows the reference and the encoders and nothing of the arm's dynamics.

The law, per joint ``j``, at control step ``k`` (period ``dt``):

    e_k  = q_k - q_ref,k
    ed_k = (q_k - q_(k-1)) / dt - qd_ref,k          (backward difference; 0 velocity at k = 0)
    u_k  = -Kp_j e_k - Kd_j ed_k

with no gravity, friction or inertia compensation and no feedforward of ``qdd_ref``. The gains
come from the arm's pole ``lambda_d`` (eq. (47), the paper's design rule for the same arm) by
the stated rule

    Kp_j = m_j lambda_d^2,   Kd_j = 2 m_j lambda_d,

which places a double pole at ``-lambda_d`` for a decoupled joint of inertia ``m_j``: ``m_j``
is the diagonal of the nominal inertia matrix at the episode's first measured position, frozen
for the episode (the scale a PD needs to be in N*m; the model is not used again).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.design import model_gains, per_joint_gain

__all__ = ["FiniteDifferencePD"]


class FiniteDifferencePD:
    """PD on finite-differenced positions, gains from ``lambda_d`` (see the module docstring).

    Follows Stable-Baselines3's ``predict`` protocol, as the other agents do.

    Args:
        nominal_model: The nominal model (only ``inertia(q)`` at the first position, for the
            gains' scale, and its default ``lambda_d``).
        dt: Control period, s.
        lambda_d: Pole location, rad/s, one or per joint. Default: the arm's (the paper's).
    """

    needs_velocity = False

    def __init__(
        self, nominal_model: Any, dt: float, lambda_d: float | Sequence[float] | None = None
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive control period in seconds, got {dt!r}")
        self.nominal_model = nominal_model
        self.dt = float(dt)
        self.n = int(nominal_model.n_joints)
        if lambda_d is None:
            lambda_d = model_gains(nominal_model).get("lambda_d")
        if lambda_d is None:
            raise ValueError("no default lambda_d for this nominal model: pass lambda_d")
        self.lambda_d = per_joint_gain("lambda_d", lambda_d, self.n)
        self.gains: dict[str, np.ndarray] | None = None
        self._previous: np.ndarray | None = None

    @classmethod
    def from_env(
        cls, env: Any, nominal: str | Any | None = None, **kwargs: Any
    ) -> FiniteDifferencePD:
        """Build from ``env.unwrapped.nominal_model`` (or ``nominal_models[nominal]``) and ``dt``.

        Raises:
            ValueError: For an unknown nominal model name, or an observation that is not the
                position-only ``4 n`` entries.
        """
        base = env.unwrapped
        model = base.nominal_model if nominal is None else nominal
        if isinstance(model, str):
            models = getattr(base, "nominal_models", {"paper": base.nominal_model})
            if model not in models:
                raise ValueError(f"nominal must be one of {sorted(models)}, got {model!r}")
            model = models[model]
        agent = cls(model, float(base.dt), **kwargs)
        size = int(np.prod(env.observation_space.shape))
        if size != 4 * agent.n:
            raise ValueError(
                f"pd-fd reads positions only: expected an observation of {4 * agent.n} entries "
                f"([q, q_ref, qd_ref, qdd_ref]), got {size}"
            )
        return agent

    def reset(self) -> None:
        """Forget the previous position and the gains; the next ``predict`` starts afresh."""
        self._previous = None
        self.gains = None

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Joint torques (N*m) for one observation ``[q, q_ref, qd_ref, qdd_ref]``.

        Raises:
            ValueError: For an observation of the wrong size or with non-finite entries.
        """
        obs = np.asarray(observation, dtype=float)
        batched = obs.ndim == 2 and obs.shape[0] == 1
        obs = obs[0] if batched else obs
        n = self.n
        if obs.shape != (4 * n,):
            raise ValueError(f"pd-fd expects an observation of {4 * n} entries, got {obs.shape}")
        if not np.all(np.isfinite(obs)):
            raise ValueError(f"observation has non-finite entries: {obs}")
        if episode_start is not None and bool(np.asarray(episode_start).ravel()[0]):
            self.reset()
        q, q_ref, qd_ref = obs[:n], obs[n : 2 * n], obs[2 * n : 3 * n]
        if self.gains is None or self._previous is None:
            m = np.abs(np.diag(np.asarray(self.nominal_model.inertia(q), dtype=float)))
            lam = self.lambda_d
            self.gains = {"Kp": m * lam * lam, "Kd": 2.0 * m * lam}
            self._previous = q.copy()
        qd_fd = (q - self._previous) / self.dt
        self._previous = q.copy()
        u = -self.gains["Kp"] * (q - q_ref) - self.gains["Kd"] * (qd_fd - qd_ref)
        return (u[None, :] if batched else u), state
