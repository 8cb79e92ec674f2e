"""Reference trajectories: any callable ``t -> (q, qd, qdd)``, each an array of length n.

The paper's references are both :class:`Harmonic` (``q = offset + amplitude sin(omega t + phase)``):

- Section 8 (SCARA): ``theta1d = (pi/18) sin(pi t / 2)``, ``theta2d = (pi/18) cos(pi t / 2)``.
- Section 9 (PUMA), eq. (57): ``theta_jd = 0.34 (1 - cos(pi t / 2))`` on all three joints,
  applied by default to the toolbox's joint angles from ``q = 0`` (see :func:`paper_puma` for
  the alternative start at the paper's own zero, the stretched-out arm).

A trajectory may also define ``reset(rng: numpy.random.Generator)``: the env calls it at every
``reset`` with its own ``np_random``, which is how a randomised reference stays reproducible under
a seed (see :class:`RandomHarmonic`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass
class Harmonic:
    """``q(t) = offset + amplitude * sin(omega * t + phase)`` per joint.

    Args:
        offset: Per-joint offset, rad.
        amplitude: Per-joint amplitude, rad.
        omega: Per-joint angular frequency, rad/s.
        phase: Per-joint phase, rad.
    """

    offset: Sequence[float]
    amplitude: Sequence[float]
    omega: Sequence[float]
    phase: Sequence[float]

    def __post_init__(self) -> None:
        arrays = [
            np.asarray(v, dtype=float).ravel()
            for v in (self.offset, self.amplitude, self.omega, self.phase)
        ]
        n = max(len(a) for a in arrays)
        self._offset, self._amplitude, self._omega, self._phase = (
            np.broadcast_to(a, (n,)).copy() for a in arrays
        )
        # a sin(w t + phase) = (a cos phase) sin(w t) + (a sin phase) cos(w t); phases that are
        # whole multiples of pi/2 get exact 0/1 coefficients, so that eq. (57) starts exactly
        # at rest (qd(0) == 0), not at a rounding error of cos(-pi/2).
        self._rows = []
        for off, a, w, ph in zip(
            *(x.tolist() for x in (self._offset, self._amplitude, self._omega, self._phase))
        ):
            quarter = ph / (math.pi / 2)
            if abs(quarter - round(quarter)) < 1e-12:
                cos_ph, sin_ph = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[
                    round(quarter) % 4
                ]
            else:
                cos_ph, sin_ph = math.cos(ph), math.sin(ph)
            self._rows.append((off, a * cos_ph, a * sin_ph, w))

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration at time ``t`` (s)."""
        values = self.values(t)
        n = len(self._rows)
        return np.array(values[:n]), np.array(values[n : 2 * n]), np.array(values[2 * n :])

    def values(self, t: float) -> list[float]:
        """``q, qd, qdd`` at ``t`` as one flat list of plain floats (the env's hot path)."""
        q, qd, qdd = [], [], []
        for off, a_sin, a_cos, w in self._rows:
            s, c = math.sin(w * t), math.cos(w * t)
            q.append(off + a_sin * s + a_cos * c)
            qd.append(w * (a_sin * c - a_cos * s))
            qdd.append(-w * w * (a_sin * s + a_cos * c))
        return q + qd + qdd


def paper_scara() -> Harmonic:
    """Section 8: ``theta1d = (pi/18) sin(pi t/2)``, ``theta2d = (pi/18) cos(pi t/2)``."""
    return Harmonic(offset=0.0, amplitude=math.pi / 18, omega=math.pi / 2, phase=(0.0, math.pi / 2))


#: The toolbox joint angles of the paper's zero, the stretched-out arm (``theta = q - this``).
PUMA_STRETCHED = (0.0, 0.0, -math.pi / 2)


def paper_puma(
    amplitude: float = 0.34, omega: float = math.pi / 2, start: str = "toolbox-zero"
) -> Harmonic:
    """Eq. (57): ``A (1 - cos(omega t))`` on every joint, from a start pose.

    Args:
        amplitude: ``A``, rad (paper: 0.34).
        omega: rad/s (paper: pi/2).
        start: ``"toolbox-zero"`` (default): the reference is applied to the toolbox's joint
            angles from ``q = 0`` (upper arm horizontal, forearm vertical), which keeps the
            paper's motion within its stated 50 N*m of torque. ``"stretched"``: applied to the
            paper's own angles ``theta``, whose zero is the stretched-out arm,
            ``q = (0, 0, -pi/2) + theta``.
    """
    if start == "toolbox-zero":
        base = (0.0, 0.0, 0.0)
    elif start == "stretched":
        base = PUMA_STRETCHED
    else:
        raise ValueError(f"start must be 'toolbox-zero' or 'stretched', got {start!r}")
    return Harmonic(
        offset=[b + amplitude for b in base], amplitude=amplitude, omega=omega, phase=-math.pi / 2
    )


@dataclass
class RandomHarmonic:
    """A :class:`Harmonic` whose amplitude and period are drawn afresh at every env reset.

    The shape is the paper's: ``q = base + A_j (1 - cos(2 pi t / T))`` (``cosine=True``, eq. (57))
    or ``base + A_j sin(2 pi t / T + phase_j)``. ``A_j`` is drawn per joint from
    ``amplitude_range`` (rad) and one period ``T`` from ``period_range`` (s).

    Args:
        base: Per-joint start pose, rad.
        amplitude_range: (low, high) of the amplitude, rad.
        period_range: (low, high) of the period, s.
        cosine: Use the eq. (57) ``1 - cos`` shape; otherwise a sine with the given phases.
        phase: Per-joint phases of the sine shape, rad.
    """

    base: Sequence[float]
    amplitude_range: tuple[float, float] = (0.1, 0.5)
    period_range: tuple[float, float] = (2.0, 8.0)
    cosine: bool = True
    phase: Sequence[float] | float = 0.0
    _current: Harmonic | None = field(default=None, init=False, repr=False)

    def reset(self, rng: np.random.Generator) -> None:
        """Draw a new amplitude and period from ``rng``."""
        n = len(self.base)
        amplitude = rng.uniform(*self.amplitude_range, size=n)
        omega = 2.0 * math.pi / rng.uniform(*self.period_range)
        if self.cosine:
            self._current = Harmonic(
                np.asarray(self.base) + amplitude, amplitude, omega, -math.pi / 2
            )
        else:
            self._current = Harmonic(self.base, amplitude, omega, self.phase)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The current draw's reference at time ``t`` (s)."""
        return self._harmonic()(t)

    def values(self, t: float) -> list[float]:
        """:meth:`Harmonic.values` of the current draw."""
        return self._harmonic().values(t)

    def _harmonic(self) -> Harmonic:
        if self._current is None:
            self.reset(np.random.default_rng(0))
        assert self._current is not None
        return self._current


def evaluate(trajectory: Trajectory, t: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Call a trajectory and check its output: three finite float arrays of shape (n,).

    Raises:
        ValueError: If the trajectory returns anything else, naming what was wrong.
    """
    try:
        out = trajectory(t)
        q, qd, qdd = out
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"trajectory must return (q, qd, qdd), three arrays of shape ({n},); calling it at "
            f"t={t} gave {exc}"
        ) from exc
    arrays = []
    for name, value in (("q", q), ("qd", qd), ("qdd", qdd)):
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(
                f"trajectory returned {name} that is not numbers at t={t}: {value!r}; expected "
                f"({n},) floats"
            ) from None
        if a.shape != (n,):
            raise ValueError(
                f"trajectory returned {name} of shape {a.shape} at t={t}; expected ({n},)"
            )
        if not np.all(np.isfinite(a)):
            raise ValueError(f"trajectory returned a non-finite {name} at t={t}: {a}")
        arrays.append(a)
    return arrays[0], arrays[1], arrays[2]


@dataclass
class Multisine:
    """A band-limited multisine per joint: ``q_j = centre_j + sum_i a_ij sin(i w0 t + phi_ij)``.

    The exciting trajectories of identification work (Gaz et al. 2019's Panda, Swevers et al.'s
    periodic excitation): harmonics ``i = 1 .. H`` of the base frequency ``w0``. The benchmark
    draws the amplitudes and phases from a seed (:mod:`smcspo_gym.benchmark`). It starts at
    ``q(0)`` with the velocity ``qd(0)`` (the env starts the arm on the reference).

    Args:
        centre: Per-joint centre, rad.
        amplitude: ``(n, H)`` amplitudes, rad.
        phase: ``(n, H)`` phases, rad.
        omega: The base angular frequency ``w0``, rad/s.
    """

    centre: Sequence[float]
    amplitude: Sequence[Sequence[float]]
    phase: Sequence[Sequence[float]]
    omega: float

    def __post_init__(self) -> None:
        self._centre = np.asarray(self.centre, dtype=float).ravel()
        self._amplitude = np.asarray(self.amplitude, dtype=float)
        self._phase = np.asarray(self.phase, dtype=float)
        n = len(self._centre)
        if self._amplitude.ndim != 2 or self._amplitude.shape[0] != n:
            raise ValueError(f"amplitude must have shape ({n}, H), got {self._amplitude.shape}")
        if self._phase.shape != self._amplitude.shape:
            raise ValueError(
                f"phase must have shape {self._amplitude.shape}, got {self._phase.shape}"
            )
        if not (math.isfinite(self.omega) and self.omega > 0):
            raise ValueError(f"omega must be a positive frequency in rad/s, got {self.omega!r}")
        self._w = self.omega * np.arange(1, self._amplitude.shape[1] + 1, dtype=float)

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bounds of ``|q - centre|``, ``|qd|``, ``|qdd|`` per joint: ``sum_i |a_i| (i w0)^k``."""
        a = np.abs(self._amplitude)
        return a.sum(axis=1), (a * self._w).sum(axis=1), (a * self._w**2).sum(axis=1)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration at time ``t`` (s)."""
        arg = self._w * t + self._phase
        s, c = np.sin(arg), np.cos(arg)
        a = self._amplitude
        return (
            self._centre + (a * s).sum(axis=1),
            (a * self._w * c).sum(axis=1),
            -(a * self._w**2 * s).sum(axis=1),
        )


@dataclass
class PointToPoint:
    """Quintic moves between poses with rests between them, all joints moving together.

    Segment ``m`` goes from ``poses[m]`` to ``poses[m + 1]`` in ``move_seconds[m]`` along
    ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` (zero velocity and acceleration at both ends),
    after a rest of ``rest_seconds``; the first rest starts at ``t = 0``. After the last move the
    arm rests at the last pose. At rest the joints stick under Coulomb friction, and each move
    makes them slip again (the regime the benchmark's ``point-to-point`` family tests).

    Args:
        poses: ``(M + 1, n)`` poses, rad.
        move_seconds: ``M`` move durations, s (each > 0).
        rest_seconds: The rest before each move, s (>= 0).
    """

    poses: Sequence[Sequence[float]]
    move_seconds: Sequence[float]
    rest_seconds: float

    def __post_init__(self) -> None:
        self._poses = np.asarray(self.poses, dtype=float)
        self._moves = np.asarray(self.move_seconds, dtype=float).ravel()
        if self._poses.ndim != 2 or len(self._poses) != len(self._moves) + 1:
            raise ValueError("poses must be (M + 1, n) for M move_seconds")
        if np.any(~np.isfinite(self._moves)) or np.any(self._moves <= 0):
            raise ValueError(f"move_seconds must be positive, got {self._moves}")
        if not (math.isfinite(self.rest_seconds) and self.rest_seconds >= 0):
            raise ValueError(f"rest_seconds must be >= 0, got {self.rest_seconds!r}")
        ends = np.cumsum(self.rest_seconds + self._moves)
        self._starts = ends - self._moves  # each move's start

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reference position, velocity and acceleration at time ``t`` (s)."""
        n = self._poses.shape[1]
        for m, (start, length) in enumerate(zip(self._starts.tolist(), self._moves.tolist())):
            if t < start:
                return self._poses[m].copy(), np.zeros(n), np.zeros(n)
            if t < start + length:
                tau = (t - start) / length
                s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
                sd = 30.0 * tau**2 * (1.0 - tau) ** 2 / length
                sdd = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau**2) / length**2
                delta = self._poses[m + 1] - self._poses[m]
                return self._poses[m] + s * delta, sd * delta, sdd * delta
        return self._poses[-1].copy(), np.zeros(n), np.zeros(n)
