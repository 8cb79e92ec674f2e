"""The protocol's reference families, drawn from a seed: ``paper``, ``fourier``, ``point-to-point``.

A family's draw depends only on the protocol's data, the arm, the family and the evaluation
seed (:func:`draw_rng`), so that every entry tracks the same references and no one can tune to
one trajectory. Each drawn reference stays inside 80 % (:data:`LIMIT_SHARE`) of:

- the position envelope: the arm's ``amplitude`` around the start of its paper reference, and
  the distance from there to the joint limits;
- the arm's ``velocity`` and ``acceleration`` limits (:class:`~smcspo_gym.benchmark.track_v1.Arm`).

The reference is handed to the env as its ``trajectory`` option at reset (the mechanism that
``smcspo-train``'s held-out references use), so the env's defaults are untouched.
"""

from __future__ import annotations

import math
import zlib
from typing import Any

import numpy as np

from smcspo_gym.benchmark.track_v1 import Arm, Protocol
from smcspo_gym.envs.trajectories import Multisine, PointToPoint

__all__ = ["LIMIT_SHARE", "draw_reference", "draw_rng", "envelope"]

#: The share of each limit a drawn reference may use.
LIMIT_SHARE = 0.8


def draw_rng(protocol: Protocol, env_id: str, family: str, seed: int) -> np.random.Generator:
    """The generator of one draw: seeded by the protocol, the arm, the family and the seed."""
    words = [zlib.crc32(text.encode()) for text in (protocol.base_version, env_id, family)]
    return np.random.default_rng([*words, int(seed)])


def envelope(arm: Arm, centre: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The half-width of the position envelope per joint, rad (before the 80 % share)."""
    room = np.minimum(centre - lower, upper - centre)
    return np.minimum(np.asarray(arm.amplitude, float), room)


def _fourier(
    arm: Arm, centre: np.ndarray, half: np.ndarray, params: dict[str, Any], rng: Any
) -> Multisine:
    """A multisine with random amplitudes (``U(0, 1) / i`` on harmonic ``i``) and phases.

    Scaled per joint so that its bounds are inside 80 % of the envelope, velocity and acceleration.
    """
    n, harmonics = len(centre), int(params["harmonics"])
    omega = 2.0 * math.pi / float(params["period_seconds"])
    raw = rng.uniform(0.0, 1.0, size=(n, harmonics)) / np.arange(1, harmonics + 1)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n, harmonics))
    probe = Multisine(centre, raw, phase, omega)
    b_q, b_qd, b_qdd = probe.bounds()
    limits = (half, np.asarray(arm.velocity, float), np.asarray(arm.acceleration, float))
    scale = LIMIT_SHARE * np.min(
        np.vstack([lim / b for lim, b in zip(limits, (b_q, b_qd, b_qdd))]), 0
    )
    return Multisine(centre, raw * scale[:, None], phase, omega)


def _point_to_point(
    arm: Arm, centre: np.ndarray, half: np.ndarray, params: dict[str, Any], rng: Any, seconds: float
) -> PointToPoint:
    """Quintic moves from the centre between random poses in 80 % of the envelope.

    Each move is as long as the 80 % velocity and acceleration limits ask (at least
    ``min_move_seconds``).
    """
    rest, shortest = float(params["rest_seconds"]), float(params["min_move_seconds"])
    vmax = LIMIT_SHARE * np.asarray(arm.velocity, float)
    amax = LIMIT_SHARE * np.asarray(arm.acceleration, float)
    poses, moves, t = [centre.copy()], [], 0.0
    while t < seconds:
        target = centre + rng.uniform(-1.0, 1.0, size=len(centre)) * LIMIT_SHARE * half
        delta = np.abs(target - poses[-1])
        # The quintic's peaks: |qd| = 15/8 delta / T, |qdd| = 10 / sqrt(3) delta / T^2.
        need_v = float(np.max(15.0 / 8.0 * delta / vmax))
        need_a = float(np.max(np.sqrt(10.0 / math.sqrt(3.0) * delta / amax)))
        length = max(shortest, need_v, need_a)
        poses.append(target)
        moves.append(length)
        t += rest + length
    return PointToPoint(np.array(poses), moves, rest)


def draw_reference(
    protocol: Protocol,
    env_id: str,
    family: str,
    seed: int,
    start: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> Any | None:
    """The reference of one episode, or ``None`` for ``paper`` (the env's own).

    Args:
        protocol: The protocol.
        env_id: The arm.
        family: The reference family.
        seed: The evaluation seed.
        start: The start of the arm's paper reference, rad (the envelope's centre).
        lower: The lower joint limits, rad.
        upper: The upper joint limits, rad.

    Raises:
        ValueError: For an unknown family.
    """
    ref = protocol.reference(family)
    if ref.name == "paper":
        return None
    arm = protocol.arm(env_id)
    centre = np.asarray(start, float)
    half = envelope(arm, centre, np.asarray(lower, float), np.asarray(upper, float))
    rng = draw_rng(protocol, env_id, family, seed)
    if ref.name == "fourier":
        return _fourier(arm, centre, half, ref.params, rng)
    if ref.name == "point-to-point":
        return _point_to_point(arm, centre, half, ref.params, rng, protocol.episode_seconds)
    raise ValueError(f"no reference family {family!r}")
