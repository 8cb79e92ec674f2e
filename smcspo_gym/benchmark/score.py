"""The score and its statistics: normalized score, IQM, stratified bootstrap, P(improvement).

**The score of an episode** in cell ``c`` with tracking error ``e`` (its ``error_norm_rms``):

    score = 100 * log(e_low / e) / log(e_low / e_ref)

with ``e_low`` the mean error of ``pd-fd`` (the naive PD on finite differences) and ``e_ref``
that of ``smcspo`` (the paper's design rule) over the cell's seeds, as D4RL normalizes between
two named reference policies, on a log scale because the errors span decades: 0 is ``pd-fd``,
100 is SMCSPO, above 100 beats the paper. The rules at the edges, stated once:

- **a failed episode** scores ``min(score, 0)``: as ``e_low`` or worse (worse if its error, as
  far as it was measured, was worse); one without a finite error scores the floor;
- **the floor**: no score is below ``Protocol.score_floor`` (-100, an error as far above
  ``e_low`` as ``e_low`` is above ``e_ref``), so that one diverged episode cannot make a mean
  infinite;
- **a degenerate cell**: where an anchor has no finite mean error (it failed every seed) or
  ``e_low <= e_ref`` (the naive PD tracks as well as SMCSPO), the scale is undefined; where
  ``e_low < min_anchor_ratio * e_ref`` (1.5 in track-v1) it is too stretched to mean much
  (every score of the cell scaled by ``1 / log(e_low / e_ref)``). Either way the cell is left
  out of every entry's score and listed in the leaderboard with its anchors.

**The aggregates** follow rliable (Agarwal et al. 2021), written here on numpy/scipy:

- :func:`iqm`: the interquartile mean, ``scipy.stats.trim_mean(x, 0.25)`` over all episodes of
  all cells;
- :func:`stratified_bootstrap`: a 95 % percentile interval; each resample draws, within every
  cell (the strata), as many episodes as the cell has, with replacement;
- :func:`probability_of_improvement`: ``P(X > Y)``, the mean over cells of the Mann-Whitney
  statistic ``mean_ij [x_i > y_j] + 0.5 [x_i == y_j]`` of an entry's scores ``X`` against
  SMCSPO's ``Y``, with its stratified bootstrap interval (both resampled);
- :func:`pareto_front`: the entries no other beats on both score (higher) and activity (lower).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from scipy.stats import trim_mean

__all__ = [
    "anchor_scale",
    "episode_score",
    "iqm",
    "pareto_front",
    "probability_of_improvement",
    "stratified_bootstrap",
]


def episode_score(
    error: float | None, e_low: float, e_ref: float, failed: bool, floor: float = -100.0
) -> float:
    """The score of one episode (see the module docstring for the rules).

    Args:
        error: The episode's tracking error (``error_norm_rms``), or ``None`` if not measured.
        e_low: The cell's ``pd-fd`` mean error.
        e_ref: The cell's ``smcspo`` mean error.
        failed: Whether the episode failed.
        floor: The lowest score.

    Raises:
        ValueError: For anchors that give no scale (``e_low <= e_ref`` or not positive), or an
            error that is not positive.
    """
    if not (0.0 < e_ref < e_low and math.isfinite(e_low)):
        raise ValueError(
            f"no score scale: need 0 < e_ref < e_low, got e_ref={e_ref}, e_low={e_low}"
        )
    if error is None or not math.isfinite(error):
        return floor
    if error <= 0.0:
        raise ValueError(f"a tracking error must be positive, got {error}")
    score = 100.0 * math.log(e_low / error) / math.log(e_low / e_ref)
    if failed:
        score = min(score, 0.0)
    return max(score, floor)


def anchor_scale(
    low: Sequence[float | None], ref: Sequence[float | None], min_ratio: float = 1.0
) -> tuple[float, float] | None:
    """``(e_low, e_ref)``, the anchors' mean errors over a cell's seeds, or ``None`` if degenerate.

    Every anchor episode must have a finite error; ``e_low`` must be above ``e_ref``, by at least
    the factor ``min_ratio`` (the protocol's ``min_anchor_ratio``).
    """

    def mean(values: Sequence[float | None]) -> float:
        ok = [v for v in values if v is not None and math.isfinite(v)]
        return float(np.mean(ok)) if ok and len(ok) == len(values) else math.nan

    e_low, e_ref = mean(low), mean(ref)
    if not (math.isfinite(e_low) and math.isfinite(e_ref) and 0.0 < e_ref < e_low):
        return None
    if e_low < min_ratio * e_ref:
        return None
    return e_low, e_ref


def iqm(x: Sequence[float] | np.ndarray) -> float:
    """The interquartile mean: ``scipy.stats.trim_mean(x, 0.25)`` (the middle 50 %)."""
    values = np.asarray(x, dtype=float).ravel()
    if not len(values):
        return math.nan
    return float(trim_mean(values, 0.25))


def _resample(strata: Sequence[np.ndarray], rng: np.random.Generator) -> list[np.ndarray]:
    return [s[rng.integers(0, len(s), size=len(s))] for s in strata]


def stratified_bootstrap(
    strata: Sequence[Sequence[float]],
    statistic: Callable[[np.ndarray], float] = iqm,
    samples: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
) -> tuple[float, float, float]:
    """``(point, low, high)``: ``statistic`` of the pooled strata and its percentile interval.

    Each of ``samples`` resamples draws, within each stratum (a cell), as many values as it
    holds, with replacement, from ``numpy.random.default_rng(seed)``; the statistic of the
    pooled resample is one bootstrap value.

    Raises:
        ValueError: For no strata, an empty stratum, or fewer than 1 sample.
    """
    arrays = [np.asarray(s, dtype=float).ravel() for s in strata]
    if not arrays or any(len(a) == 0 for a in arrays):
        raise ValueError("the stratified bootstrap needs at least one stratum, none empty")
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    rng = np.random.default_rng(seed)
    point = statistic(np.concatenate(arrays))
    values = np.array([statistic(np.concatenate(_resample(arrays, rng))) for _ in range(samples)])
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(values, [tail, 100.0 - tail])
    return float(point), float(low), float(high)


def _improvement(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray]) -> float:
    parts = []
    for x, y in zip(xs, ys, strict=True):
        greater = (x[:, None] > y[None, :]).mean()
        equal = (x[:, None] == y[None, :]).mean()
        parts.append(greater + 0.5 * equal)
    return float(np.mean(parts))


def probability_of_improvement(
    x: Sequence[Sequence[float]],
    y: Sequence[Sequence[float]],
    samples: int = 2000,
    seed: int = 0,
    confidence: float = 0.95,
) -> tuple[float, float, float]:
    """``(P(X > Y), low, high)`` over paired strata (cells), with a stratified bootstrap interval.

    ``x[c]`` and ``y[c]`` are the two agents' scores in cell ``c``; each resample draws both
    within every cell.

    Raises:
        ValueError: For strata that do not pair, or an empty one.
    """
    xs = [np.asarray(s, dtype=float).ravel() for s in x]
    ys = [np.asarray(s, dtype=float).ravel() for s in y]
    if len(xs) != len(ys) or not xs or any(len(a) == 0 for a in (*xs, *ys)):
        raise ValueError("probability_of_improvement needs paired, non-empty strata")
    rng = np.random.default_rng(seed)
    point = _improvement(xs, ys)
    values = np.array(
        [_improvement(_resample(xs, rng), _resample(ys, rng)) for _ in range(samples)]
    )
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(values, [tail, 100.0 - tail])
    return point, float(low), float(high)


def pareto_front(points: Mapping[str, tuple[float, float]]) -> set[str]:
    """The names on the front of ``(score, activity)``: higher score and lower activity win.

    A name is on the front unless another has a score at least as high and an activity at least
    as low, one of them strictly.
    """
    front = set()
    for name, (score, activity) in points.items():
        beaten = any(
            s >= score and a <= activity and (s > score or a < activity)
            for other, (s, a) in points.items()
            if other != name
        )
        if not beaten:
            front.add(name)
    return front
