"""The default residual-RL scale of an arm: what each joint can take in one control step.

A residual policy explores with torques drawn across ``[-scale, scale]`` per joint
(:class:`~smcspo_gym.envs.wrappers.ResidualAction`), on top of a base controller. A scale that
is a fixed fraction of the torque limits ignores the joint it drives: on the Panda a tenth of
the limits (1.2 N*m on the wrist) throws joint 7 (about 0.0016 kg*m^2 on the diagonal of its
mass matrix) past its 2.61 rad/s velocity limit within a few control steps, so every training
episode ended after about two agent steps and the policy never saw the task.

:func:`default_residual_scale` sizes the residual by the joints instead, through the plant's
inverse inertia ``M^-1`` (which holds the coupling: a shoulder torque also swings the wrist). A
torque ``s_j`` on joint ``j`` alone changes joint ``i``'s speed in one control step ``dt`` by
``dt |M^-1_ij| s_j``. Each joint gets the largest ``s_j`` that changes no joint's speed by more
than ``SPEED_FRACTION / n`` of that joint's velocity limit ``v_i``:

    ``s_j = min_i SPEED_FRACTION v_i / (n dt |M^-1_ij|)``,

so that all ``n`` residuals together, at their worst corner, change no joint's speed by more
than :data:`SPEED_FRACTION` of its limit in one control step. The scale is then
capped at a tenth of the torque limits (the earlier default). ``M`` is the plant's
inertia at the home pose, rotor inertia included (``armature``).

:data:`SPEED_FRACTION` was calibrated on the Panda: uniform random residuals at the scale it
gives survive whole 8 s training episodes (``smcspo-train``'s default episode, randomised
references and payloads) on SMCSPO plus feedforward, ``tests/rl/test_residual_scale.py``. The
paper arms keep their own calibrated scales (PUMA 560: comparable to its Coulomb levels; SCARA:
about ten times its peak perturbation torque), which that test holds to the same standard.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: The largest change of a joint's speed, as a fraction of its velocity limit, that the worst
#: corner of the default residual box may cause in one control step (see the module docstring).
SPEED_FRACTION = 0.02
#: The cap: a tenth of the torque limits (the default before the scale looked at the joints).
TORQUE_FRACTION = 0.1


def default_residual_scale(
    inertia: np.ndarray,
    velocity_limit: Sequence[float] | np.ndarray,
    control_hz: float,
    torque_limit: Sequence[float] | np.ndarray,
    armature: Sequence[float] | np.ndarray | None = None,
) -> np.ndarray:
    """The default residual torque per unit action of each joint, N*m (module docstring).

    Args:
        inertia: The rigid body's joint-space inertia at the home pose, ``(n, n)`` kg*m^2
            (the URDF's mass matrix).
        velocity_limit: Per-joint velocity limit, rad/s.
        control_hz: The control rate, Hz (one control step is ``1 / control_hz``).
        torque_limit: Per-joint torque limit, N*m.
        armature: The reflected rotor inertia per joint, kg*m^2, added to the diagonal
            (``None``: none).

    Returns:
        ``(n,)``: ``s_j`` of the module docstring, at most ``TORQUE_FRACTION * torque_limit_j``.

    Raises:
        ValueError: For a mass matrix that is not square and positive definite, or limits or a
            rate that are not positive and finite, or whose lengths differ.
    """
    v = np.asarray(velocity_limit, dtype=float)
    tau = np.asarray(torque_limit, dtype=float)
    n = len(v)
    m = np.asarray(inertia, dtype=float)
    if armature is not None and m.shape == (n, n):
        m = m + np.diag(np.asarray(armature, dtype=float))
    if m.shape != (n, n) or tau.shape != (n,):
        raise ValueError(
            f"inertia must be ({n}, {n}) and torque_limit {n} long for {n} velocity limits, got "
            f"{m.shape} and {tau.shape}"
        )
    for name, value in (("velocity_limit", v), ("torque_limit", tau)):
        if not np.all(np.isfinite(value) & (value > 0.0)):
            raise ValueError(f"{name} must be positive and finite, got {value.tolist()}")
    if not (np.isfinite(control_hz) and control_hz > 0.0):
        raise ValueError(f"control_hz must be positive and finite, got {control_hz!r}")
    if not np.all(np.isfinite(m)) or np.min(np.linalg.eigvalsh(0.5 * (m + m.T))) <= 0.0:
        raise ValueError(f"inertia must be positive definite, got diagonal {np.diag(m).tolist()}")
    dt = 1.0 / float(control_hz)
    with np.errstate(divide="ignore"):  # an exact zero of M^-1 puts no bound on that pair
        bound = SPEED_FRACTION * v[:, None] / (n * dt * np.abs(np.linalg.inv(m)))
    return np.minimum(np.min(bound, axis=0), TORQUE_FRACTION * tau)
