"""The picklable parts of a :class:`~smcspo_gym.envs.spec.RobotSpec`: camera and factories.

A spec travels to vector-env workers by pickle (``spawn`` too), so what it calls is plain data
here: :class:`NominalModels` hands out models built beforehand, :class:`CopyOf` a fresh copy of a
trajectory, :class:`DefaultReference` a new :func:`default_reference`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from smcspo_gym.envs import trajectories


@dataclass(frozen=True)
class Camera:
    """Where ``render()`` looks from: PyBullet's ``computeViewMatrixFromYawPitchRoll`` inputs.

    Attributes:
        target: The point looked at, m.
        distance: Camera distance from the target, m.
        yaw: Degrees about the vertical.
        pitch: Degrees of elevation (negative: looking down).
    """

    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    distance: float = 1.0
    yaw: float = 0.0
    pitch: float = -30.0

    def as_kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments of :meth:`Simulator.render`."""
        return {
            "target": self.target,
            "distance": self.distance,
            "yaw": self.yaw,
            "pitch": self.pitch,
        }


@dataclass(frozen=True)
class NominalModels:
    """A spec's ``nominal_models`` that hands out models built beforehand (picklable).

    Attributes:
        models: ``(name, model)`` pairs; the first is the default.
    """

    models: tuple[tuple[str, Any], ...]

    def __call__(self, spec: Any) -> dict[str, Any]:
        """The models by name, in order."""
        return dict(self.models)


@dataclass(frozen=True)
class CopyOf:
    """A spec's ``reference`` factory that hands out a fresh copy of one trajectory (picklable)."""

    trajectory: Any

    def __call__(self) -> Any:
        """A deep copy of the trajectory (a stateful reference is never shared between envs)."""
        return copy.deepcopy(self.trajectory)


@dataclass(frozen=True)
class DefaultReference:
    """A spec's ``reference`` factory for :func:`default_reference` (picklable, comparable)."""

    home: tuple[float, ...]
    limits: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float, ...]
    amplitude: float
    omega: float

    def __call__(self) -> trajectories.Harmonic:
        """A new default reference."""
        return default_reference(
            self.home, self.limits, self.velocity_limits, self.amplitude, self.omega
        )


def default_reference(
    home: Sequence[float],
    limits: Sequence[tuple[float, float]],
    velocity_limits: Sequence[float],
    amplitude: float = 0.25,
    omega: float = math.pi / 2,
) -> trajectories.Harmonic:
    """The default reference of an arm from a URDF: a cosine excursion from the home pose.

    ``q_j(t) = home_j + a_j (1 - cos(omega t))``, eq. (57)'s form: it starts at rest at the home
    pose and swings out to ``home_j + 2 a_j`` and back every ``2 pi / omega``. Each joint swings
    to the side with more room, with ``|a_j| = min(amplitude, 0.4 room_j, 0.5 vmax_j / omega)``:
    the far end stays within 80 % of the room to the limit, and the peak speed ``|a_j| omega``
    within half the joint's velocity limit.
    """
    offsets, amplitudes = [], []
    for h, (lo, hi), vmax in zip(home, limits, velocity_limits):
        up, down = hi - h, h - lo
        room = max(up, down)
        a = min(amplitude, 0.4 * room, 0.5 * vmax / omega)
        a = a if up >= down else -a
        offsets.append(h + a)
        amplitudes.append(a)
    return trajectories.Harmonic(
        offset=offsets, amplitude=amplitudes, omega=omega, phase=-math.pi / 2
    )
