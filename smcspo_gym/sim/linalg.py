"""Small dense linear algebra on nested lists, for the per-physics-step hot path.

For the 2x2 and 3x3 matrices of the arms here, plain-float arithmetic is several times faster
than numpy's per-call overhead. :func:`inv` falls back to numpy for larger matrices;
:func:`inv_spd`, the simulator's, to the Cholesky kernel :mod:`agents.kernel`.
"""

from __future__ import annotations

import numpy as np

from agents import kernel

Matrix = list[list[float]]


def inv(m: Matrix, diag: list[float] | None = None) -> Matrix:
    """Inverse of a small nonsingular matrix ``m`` (plus ``diag(diag)``), closed form up to 3x3."""
    n = len(m)
    if diag is not None and n > 3:
        m = [[x + diag[i] if i == j else x for j, x in enumerate(row)] for i, row in enumerate(m)]
        diag = None
    if n == 1:
        return [[1.0 / (m[0][0] + (diag[0] if diag else 0.0))]]
    if n == 2:
        (a, b), (c, d) = m
        if diag is not None:
            a += diag[0]
            d += diag[1]
        det = a * d - b * c
        return [[d / det, -b / det], [-c / det, a / det]]
    if n == 3:
        (a, b, c), (d, e, f), (g, h, i) = m
        if diag is not None:
            a += diag[0]
            e += diag[1]
            i += diag[2]
        c00 = e * i - f * h
        c01 = f * g - d * i
        c02 = d * h - e * g
        det = a * c00 + b * c01 + c * c02
        r = 1.0 / det
        return [
            [c00 * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [c01 * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [c02 * r, (b * g - a * h) * r, (a * e - b * d) * r],
        ]
    return np.linalg.inv(np.asarray(m)).tolist()


def inv_spd(m: Matrix, diag: list[float] | None = None, *, name: str = "matrix") -> Matrix:
    """Inverse of a symmetric positive definite ``m`` (plus ``diag(diag)``): the simulator's.

    Up to 3x3 the closed forms of :func:`inv`, kept because the SCARA's and the PUMA's results
    (bit for bit, the default evaluation's) depend on them; above, :func:`agents.kernel.inv_spd`
    (Cholesky), whose C twin ``_substeps.c`` runs through the same header, so that the compiled
    substeps serve every arm. A non-SPD ``m`` above 3x3 is a ``ValueError`` naming ``name``.
    Beyond the kernel's size (``kernel.MAX_N``, which the compiled loop serves too), numpy's
    inverse, as before the kernel.
    """
    if len(m) <= 3 or len(m) > kernel.MAX_N:
        return inv(m, diag)
    return kernel.inv_spd(m, diag, name=name)


def matvec(m: Matrix, v: list[float]) -> list[float]:
    """``m @ v``: sums of 2 and 3 terms written out, else summed from 0.0 (``kernel.matvec``)."""
    n = len(v)
    if n == 3:
        v0, v1, v2 = v
        return [r[0] * v0 + r[1] * v1 + r[2] * v2 for r in m]
    if n == 2:
        v0, v1 = v
        return [r[0] * v0 + r[1] * v1 for r in m]
    out = []
    for row in m:
        acc = 0.0
        for mij, vj in zip(row, v):
            acc += mij * vj
        out.append(acc)
    return out
