"""The words of an episode's end: what was seen, and what to check.

``ArmTrackingEnv`` ends an episode (``terminated``, ``info["failure"]``) when a joint leaves its
velocity limit. The physics is rarely at fault: the usual cause is a closed loop made unstable
by the controller or by its nominal model (one that leaves out the drive's armature, say), or a
drive value that the explicit friction step cannot take (``RobotSpec.from_urdf`` refuses the
latter; see :func:`~smcspo_gym.envs.robots.explicit_step_check`).
"""

from __future__ import annotations


def speed_failure(joint: str, speed: float, limit: float) -> str:
    """The failure of a joint ``speed`` (rad/s) beyond its velocity ``limit`` (rad/s)."""
    return (
        f"{joint} speed {speed:.4g} rad/s exceeds the velocity limit {limit:.4g} rad/s: the "
        "closed loop went unstable; check the controller and its nominal model (does it hold "
        "the arm's inertia, armature included?) and its gains, or a drive value (viscous "
        "friction, armature) against the physics rate"
    )


__all__ = ["speed_failure"]
