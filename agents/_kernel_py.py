"""The pure-Python twin of ``agents._kernel`` (``agents/smallmat.h``), operation for operation.

Every routine here does the floating-point operations of its C counterpart in ``smallmat.h`` in
the same order (``acc = acc - x * y`` left to right, the same divisions, ``math.sqrt``, which is
correctly rounded as C's ``sqrt`` is), so that the two give the same bits. The refusals carry the
same messages. :mod:`agents.kernel` documents the API and picks the compiled one when it is built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: Largest n served (``SM_MAX_N`` in smallmat.h).
MAX_N = 16
#: Largest ``|a_ij - a_ji|`` accepted, relative to ``sqrt(|a_ii a_jj|)`` (``SM_SYMMETRY_TOL``).
SYMMETRY_TOL = 1e-9

Matrix = list[list[float]]


def _label(name: str | None) -> str:
    return "matrix" if name is None else name


def _square(m: Sequence[Sequence[float]], diag: Sequence[float] | None, name: str) -> Matrix:
    """``m + diag(diag)`` as floats, checked for shape, finite entries and symmetry."""
    n = len(m)
    if not 1 <= n <= MAX_N:
        raise ValueError(f"{name} must be a square matrix of 1 to {MAX_N} rows, got {n} rows")
    if diag is not None and len(diag) != n:
        raise ValueError(f"{name}: diag must have {n} entries, got {len(diag)}")
    s: Matrix = []
    for i in range(n):
        row = m[i]
        if len(row) != n:
            raise ValueError(f"{name} row {i} has {len(row)} entries, expected {n}")
        out = []
        for j in range(n):
            x = float(row[j])
            if diag is not None and i == j:
                x = x + float(diag[i])
            if not math.isfinite(x):
                raise ValueError(f"{name}: entry ({i}, {j}) is not finite ({x!r})")
            out.append(x)
        s.append(out)
    for i in range(n):
        for j in range(i):
            lower, upper = s[i][j], s[j][i]
            if abs(lower - upper) > SYMMETRY_TOL * math.sqrt(abs(s[i][i] * s[j][j])):
                raise ValueError(
                    f"{name} is not symmetric positive definite: entries ({i}, {j}) = {lower!r} "
                    f"and ({j}, {i}) = {upper!r} differ"
                )
    return s


def _vector(b: Sequence[float], n: int, name: str) -> list[float]:
    if len(b) != n:
        raise ValueError(f"{name}: right-hand side must have {n} entries, got {len(b)}")
    out = [float(x) for x in b]
    for i, x in enumerate(out):
        if not math.isfinite(x):
            raise ValueError(f"{name}: right-hand side entry {i} is not finite ({x!r})")
    return out


def _cholesky(s: Matrix, name: str) -> Matrix:
    """``sm_cholesky``: L by rows (Cholesky-Banachiewicz), the lower triangle of ``s`` only."""
    n = len(s)
    lo: Matrix = [[0.0] * n for _ in range(n)]
    for i in range(n):
        li = lo[i]
        for j in range(i + 1):
            lj = lo[j]
            acc = s[i][j]
            for k in range(j):
                acc = acc - li[k] * lj[k]
            if i == j:
                if not (acc > 0.0) or not math.isfinite(acc):
                    raise ValueError(
                        f"{name} is not symmetric positive definite: pivot {i} is {acc!r} "
                        "(must be > 0)"
                    )
                li[i] = math.sqrt(acc)
            else:
                li[j] = acc / lj[j]
    return lo


def _solve(lo: Matrix, b: list[float]) -> list[float]:
    """``sm_cho_solve``: forward, then back substitution."""
    n = len(b)
    y = [0.0] * n
    for i in range(n):
        li = lo[i]
        acc = b[i]
        for k in range(i):
            acc = acc - li[k] * y[k]
        y[i] = acc / li[i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, n):
            acc = acc - lo[k][i] * x[k]
        x[i] = acc / lo[i][i]
    return x


def cholesky(
    m: Sequence[Sequence[float]], diag: Sequence[float] | None = None, *, name: str | None = None
) -> Matrix:
    """See :func:`agents.kernel.cholesky`."""
    label = _label(name)
    return _cholesky(_square(m, diag, label), label)


def cho_solve(
    factor: Sequence[Sequence[float]], b: Sequence[float], *, name: str | None = None
) -> list[float]:
    """See :func:`agents.kernel.cho_solve`."""
    label = _label(name)
    n = len(factor)
    if not 1 <= n <= MAX_N or any(len(row) != n for row in factor):
        raise ValueError(f"{label}: a factor must be a square matrix of 1 to {MAX_N} rows")
    lo = [[float(x) for x in row] for row in factor]
    return _solve(lo, _vector(b, n, label))


def solve_spd(
    m: Sequence[Sequence[float]],
    b: Sequence[float],
    diag: Sequence[float] | None = None,
    *,
    name: str | None = None,
) -> list[float]:
    """See :func:`agents.kernel.solve_spd`."""
    label = _label(name)
    s = _square(m, diag, label)
    rhs = _vector(b, len(s), label)
    return _solve(_cholesky(s, label), rhs)


def inv_spd(
    m: Sequence[Sequence[float]], diag: Sequence[float] | None = None, *, name: str | None = None
) -> Matrix:
    """See :func:`agents.kernel.inv_spd`."""
    lo = cholesky(m, diag, name=name)
    n = len(lo)
    r: Matrix = [[0.0] * n for _ in range(n)]
    for j in range(n):
        x = _solve(lo, [1.0 if i == j else 0.0 for i in range(n)])
        for i in range(n):
            r[i][j] = x[i]
    return r


def matvec(m: Sequence[Sequence[float]], v: Sequence[float]) -> list[float]:
    """See :func:`agents.kernel.matvec`."""
    n = len(v)
    if not 1 <= n <= MAX_N or len(m) != n:
        raise ValueError(f"matvec: a square matrix of 1 to {MAX_N} rows and a vector as long")
    vf = [float(x) for x in v]
    out = []
    for i in range(n):
        row = m[i]
        if len(row) != n:
            raise ValueError(f"matvec: row {i} has {len(row)} entries, expected {n}")
        acc = 0.0
        for j in range(n):
            acc = acc + float(row[j]) * vf[j]
        out.append(acc)
    return out


def axpy(a: float, x: Sequence[float], y: Sequence[float]) -> list[float]:
    """See :func:`agents.kernel.axpy`."""
    n = len(x)
    if len(y) != n or n > MAX_N:
        raise ValueError(f"axpy: x and y must have the same length (at most {MAX_N})")
    af = float(a)
    return [af * float(xi) + float(yi) for xi, yi in zip(x, y)]
