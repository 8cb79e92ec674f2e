"""A small dense kernel: Cholesky factor and solve of an SPD system, and a matrix-vector product.

The controllers, the observers and the nominal models solve ``I(q) v = u`` with the inertia
matrix ``I(q)`` of eq. (2) at every control step, and the simulator solves with ``M(q) + A`` at
every physics step. For the 2 to 12 joints of the arms here, numpy's per-call overhead costs more
than the arithmetic, so this kernel works on plain Python floats and lists.

Why it lives in ``agents``: ``agents`` is the lowest layer (it imports neither PyBullet nor
``smcspo_gym``, see docs/architecture.md), so every layer may import it: the simulator
(``smcspo_gym.sim``), the nominal models (``smcspo_gym.envs``) and the observers. Its C routines
are one header, ``agents/smallmat.h``, included both by the extension ``agents._kernel`` (this
module's fast path) and by the simulator's ``smcspo_gym/sim/_substeps.c``: one copy of the C code.

When ``agents._kernel`` is built (an optional extension, as ``_substeps``), the functions here
are its; otherwise they are the pure-Python twin ``agents._kernel_py``, which does the same
floating-point operations in the same order and gives the same bits
(``tests/controllers/test_kernel.py``). Matrices are sequences of rows (lists, tuples, or numpy
arrays, which are slower here), ``1 <= n <=`` :data:`MAX_N`.

Refusals are ``ValueError`` naming the matrix (``name=``, default ``"matrix"``):

- a non-finite entry: ``"I(q): entry (1, 2) is not finite (nan)"``;
- an asymmetric matrix (``|a_ij - a_ji| >`` :data:`SYMMETRY_TOL` ``sqrt(|a_ii a_jj|)``) or one that
  is not positive definite: ``"I(q) is not symmetric positive definite: pivot 2 is -0.5 (must
  be > 0)"``.

Example:
    >>> from agents import kernel
    >>> kernel.solve_spd([[4.0, 2.0], [2.0, 3.0]], [2.0, 1.0])
    [0.5, 0.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType

from agents import _kernel_py

try:
    from agents import _kernel as _native
except ImportError:  # not built (no C compiler at install time): the Python twin serves
    _native = None

#: Largest n served.
MAX_N: int = _kernel_py.MAX_N
#: Largest ``|a_ij - a_ji|`` accepted, relative to ``sqrt(|a_ii a_jj|)``.
SYMMETRY_TOL: float = _kernel_py.SYMMETRY_TOL

Matrix = list[list[float]]

#: The implementations, by name: ``"python"`` always, ``"c"`` when ``agents._kernel`` is built.
IMPLEMENTATIONS: dict[str, ModuleType] = {"python": _kernel_py}
if _native is not None:
    IMPLEMENTATIONS["c"] = _native

_impl = IMPLEMENTATIONS.get("c", _kernel_py)


def native_available() -> bool:
    """Whether the compiled kernel ``agents._kernel`` is built and importable."""
    return _native is not None


def cholesky(
    m: Sequence[Sequence[float]], diag: Sequence[float] | None = None, *, name: str | None = None
) -> Matrix:
    """The Cholesky factor ``L`` of ``m + diag(diag)``: ``L L^T = m + diag(diag)``.

    Computed by rows (Cholesky-Banachiewicz) from the lower triangle, after the checks of the
    module docstring. ``L`` is returned as ``n`` rows of ``n`` floats, zeros above the diagonal;
    pass it to :func:`cho_solve`.

    Raises:
        ValueError: A non-finite entry, an asymmetric matrix or a pivot ``<= 0`` (not positive
            definite), naming ``name`` and the entry or pivot.
    """
    return _impl.cholesky(m, diag, name=name)


def cho_solve(
    factor: Sequence[Sequence[float]], b: Sequence[float], *, name: str | None = None
) -> list[float]:
    """``x`` with ``L L^T x = b``, for the factor ``L`` of :func:`cholesky` (forward, then back).

    Raises:
        ValueError: A factor that is not square, or a ``b`` of the wrong length or not finite.
    """
    return _impl.cho_solve(factor, b, name=name)


def solve_spd(
    m: Sequence[Sequence[float]],
    b: Sequence[float],
    diag: Sequence[float] | None = None,
    *,
    name: str | None = None,
) -> list[float]:
    """``(m + diag(diag))^-1 b`` for a symmetric positive definite ``m``: factor, then solve.

    Raises:
        ValueError: As :func:`cholesky`, or a ``b`` of the wrong length or not finite.
    """
    return _impl.solve_spd(m, b, diag, name=name)


def inv_spd(
    m: Sequence[Sequence[float]], diag: Sequence[float] | None = None, *, name: str | None = None
) -> Matrix:
    """``(m + diag(diag))^-1`` for a symmetric positive definite ``m``, as rows.

    Column ``j`` is :func:`cho_solve` of the unit vector ``e_j``. Prefer :func:`solve_spd` where
    only products with the inverse are needed; this serves callers that need its entries (the
    simulator's Delassus matrix ``dt (M + A)^-1``).

    Raises:
        ValueError: As :func:`cholesky`.
    """
    return _impl.inv_spd(m, diag, name=name)


def matvec(m: Sequence[Sequence[float]], v: Sequence[float]) -> list[float]:
    """``m @ v`` for a square ``m``, each row summed from 0.0 left to right."""
    return _impl.matvec(m, v)


def axpy(a: float, x: Sequence[float], y: Sequence[float]) -> list[float]:
    """``a x + y``, elementwise."""
    return _impl.axpy(a, x, y)


__all__ = [
    "IMPLEMENTATIONS",
    "MAX_N",
    "SYMMETRY_TOL",
    "axpy",
    "cho_solve",
    "cholesky",
    "inv_spd",
    "matvec",
    "native_available",
    "solve_spd",
]
