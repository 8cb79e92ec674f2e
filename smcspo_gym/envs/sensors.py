"""Sensor models: incremental encoders on the motor shaft and a tachometer with ripple."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


class Encoder:
    """Position quantisation of an encoder with ``counts`` per motor revolution.

    The joint-side resolution is ``2 pi / (counts |G|)``; the reading is the nearest count
    (zero-mean error within half a count). ``counts=None`` gives the ideal position. Noise, if
    given to :meth:`read_values`, is added in counts before the rounding.

    Args:
        counts: Counts per motor revolution, or ``None``.
        gear_ratio: Motor-to-joint gear ratio per joint.
    """

    def __init__(self, counts: float | None, gear_ratio: np.ndarray) -> None:
        self.counts = counts
        if counts is None:
            self.resolution = None
        else:
            self.resolution = (
                2.0 * math.pi / (float(counts) * np.abs(np.asarray(gear_ratio, float)))
            )
            self._resolution_list = self.resolution.tolist()

    def read(self, q: np.ndarray) -> np.ndarray:
        """The measured joint angles, rad."""
        return np.array(self.read_values(q.tolist()))

    def read_values(self, q: Sequence[float], noise: Sequence[float] | None = None) -> list[float]:
        """:meth:`read` in plain floats; ``noise`` (counts, per joint) is added before rounding.

        Raises:
            ValueError: For noise on an ideal-position encoder (``counts=None``).
        """
        if self.resolution is None:
            if noise is not None:
                raise ValueError("encoder noise is in counts: an ideal encoder has none")
            return list(q)
        # Python's round is round-half-even, as numpy's: the same counts, in plain floats.
        if noise is None:
            return [round(x / r) * r for x, r in zip(q, self._resolution_list)]
        return [round(x / r + e) * r for x, r, e in zip(q, self._resolution_list, noise)]


class Tachometer:
    """A tachometer on the motor shaft whose reading carries a commutator ripple.

    ``qd_measured = qd (1 + ripple sin(segments G q + phase))``: the ripple is proportional to the
    reading, as in the paper's "5 percent ripple", and periodic in the motor angle. The phases are
    drawn per episode from the env's random generator.

    Args:
        ripple: Relative ripple amplitude (0.05 for 5 %).
        gear_ratio: Motor-to-joint gear ratio per joint.
        segments: Ripple periods per motor revolution.
    """

    def __init__(self, ripple: float, gear_ratio: np.ndarray, segments: int) -> None:
        self.ripple = float(ripple)
        self.frequency = segments * np.abs(np.asarray(gear_ratio, float))
        self.phase = np.zeros(len(self.frequency))

    def reset(self, rng: np.random.Generator) -> None:
        """Draw new ripple phases."""
        self.phase = rng.uniform(0.0, 2.0 * math.pi, size=len(self.frequency))

    def read(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The measured joint velocities, rad/s."""
        return qd * (1.0 + self.ripple * np.sin(self.frequency * q + self.phase))
