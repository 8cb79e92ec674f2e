"""agents.kernel: the compiled kernel and its Python twin agree bit for bit, and both are right.

The grid: n = 1..12, random SPD matrices (well and ill conditioned, with and without a diagonal
added), every routine of the API. Right means: within a stated tolerance of numpy.linalg.solve
(relative to the condition number). The refusals (non-SPD, asymmetric, non-finite) name the
matrix and are the same in both twins.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents import _kernel_py, kernel

SIZES = range(1, 13)
#: The C-against-Python tests need the compiled kernel (skipped without it; a skip fails in CI).
needs_c = pytest.mark.skipif(
    not kernel.native_available(), reason="agents._kernel is not built (no C compiler)"
)
CONDITIONS = (1.0, 1e3, 1e8)


def _spd(n: int, cond: float, seed: int) -> np.ndarray:
    """A random SPD matrix of condition number ``cond`` (eigenvalues log-spaced 1..cond)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    lam = np.logspace(0.0, math.log10(cond), n) if n > 1 else np.array([2.5])
    m = (q * lam) @ q.T
    return 0.5 * (m + m.T)  # exactly symmetric


def _cases():
    for n in SIZES:
        for cond in CONDITIONS:
            for seed in range(3):
                yield n, cond, seed


@needs_c
def test_the_compiled_kernel_is_listed_beside_its_twin() -> None:
    assert set(kernel.IMPLEMENTATIONS) == {"python", "c"}
    assert kernel.IMPLEMENTATIONS["c"].MAX_N == kernel.MAX_N >= 12
    assert kernel.IMPLEMENTATIONS["c"].SYMMETRY_TOL == kernel.SYMMETRY_TOL


@needs_c
@pytest.mark.parametrize("n", SIZES)
def test_c_and_python_give_the_same_bits_over_the_grid(n: int) -> None:
    c, py = kernel.IMPLEMENTATIONS["c"], _kernel_py
    compared = 0
    for cond in CONDITIONS:
        for seed in range(3):
            m = _spd(n, cond, seed + 100 * n).tolist()
            rng = np.random.default_rng(seed)
            b = rng.normal(size=n).tolist()
            diag = rng.uniform(0.0, 2.0, size=n).tolist()
            v = rng.normal(size=n).tolist()
            for d in (None, diag):
                assert c.cholesky(m, d) == py.cholesky(m, d)
                assert c.solve_spd(m, b, d) == py.solve_spd(m, b, d)
                assert c.inv_spd(m, d) == py.inv_spd(m, d)
                factor = py.cholesky(m, d)
                assert c.cho_solve(factor, b) == py.cho_solve(factor, b)
                compared += 1
            assert c.matvec(m, v) == py.matvec(m, v)
            assert c.axpy(-0.37, v, b) == py.axpy(-0.37, v, b)
    assert compared == 2 * len(CONDITIONS) * 3


@pytest.mark.parametrize(("n", "cond", "seed"), list(_cases()))
def test_the_solve_matches_numpy_to_the_conditioning(n: int, cond: float, seed: int) -> None:
    m = _spd(n, cond, seed)
    b = np.random.default_rng(seed + 7).normal(size=n)
    expected = np.linalg.solve(m, b)
    # Backward-stable solvers: a forward error of a few ulps times the condition number.
    tol = 50.0 * n * cond * np.finfo(float).eps * np.linalg.norm(expected)
    for impl in kernel.IMPLEMENTATIONS.values():
        x = np.array(impl.solve_spd(m.tolist(), b.tolist()))
        assert np.linalg.norm(x - expected) <= tol
        lo = np.array(impl.cholesky(m.tolist()))
        assert np.all(np.triu(lo, 1) == 0.0)
        np.testing.assert_allclose(lo @ lo.T, m, rtol=0, atol=1e-13 * np.abs(m).max())
        inv = np.array(impl.inv_spd(m.tolist()))
        np.testing.assert_allclose(inv @ m, np.eye(n), rtol=0, atol=50.0 * n * cond * 1e-16)


def test_matvec_and_axpy_are_the_plain_sums() -> None:
    m = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]]
    for impl in kernel.IMPLEMENTATIONS.values():
        assert impl.matvec(m, [1.0, -1.0, 2.0]) == [5.0, 11.0, 19.0]
        assert impl.axpy(2.0, [1.0, 2.0], [0.5, -4.0]) == [2.5, 0.0]


@needs_c
def test_the_public_functions_dispatch_to_the_compiled_kernel() -> None:
    m, b = _spd(7, 1e3, 1).tolist(), [1.0] * 7
    assert kernel.solve_spd(m, b, name="I(q)") == kernel.IMPLEMENTATIONS["c"].solve_spd(m, b)
    assert kernel.cho_solve(kernel.cholesky(m), b) == kernel.solve_spd(m, b)
    assert kernel.inv_spd(m, [0.1] * 7) == _kernel_py.inv_spd(m, [0.1] * 7)


REFUSALS = [
    # (matrix, rhs, message fragment)
    ([[1.0, 2.0], [2.0, 1.0]], [1.0, 1.0], "I(q) is not symmetric positive definite: pivot 1"),
    ([[-1.0]], [1.0], "I(q) is not symmetric positive definite: pivot 0 is -1.0"),
    ([[0.0, 0.0], [0.0, 1.0]], [1.0, 1.0], "pivot 0 is 0.0 (must be > 0)"),
    ([[1.0, 0.5], [0.4, 1.0]], [1.0, 1.0], "entries (1, 0) = 0.4 and (0, 1) = 0.5 differ"),
    ([[1.0, math.nan], [0.0, 1.0]], [1.0, 1.0], "I(q): entry (0, 1) is not finite (nan)"),
    ([[math.inf]], [1.0], "I(q): entry (0, 0) is not finite (inf)"),
    ([[2.0, 0.0], [0.0, 2.0]], [1.0, math.nan], "I(q): right-hand side entry 1 is not finite"),
    ([[2.0, 0.0], [0.0, 2.0]], [1.0], "I(q): right-hand side must have 2 entries, got 1"),
    ([[2.0, 0.0], [0.0]], [1.0, 1.0], "I(q) row 1 has 1 entries, expected 2"),
    ([], [], "I(q) must be a square matrix of 1 to 16 rows, got 0 rows"),
]


@pytest.mark.parametrize(("m", "b", "fragment"), REFUSALS)
def test_bad_matrices_are_refused_by_name_alike_in_both(m, b, fragment: str) -> None:
    messages = []
    for impl in kernel.IMPLEMENTATIONS.values():
        with pytest.raises(ValueError) as err:
            impl.solve_spd(m, b, name="I(q)")
        messages.append(str(err.value))
    assert fragment in messages[0]
    assert len(set(messages)) == 1, messages


@pytest.mark.parametrize("impl", [pytest.param("c", marks=needs_c), "python"])
def test_the_refusals_of_the_factor_name_the_default_matrix(impl: str) -> None:
    k = kernel.IMPLEMENTATIONS[impl]
    with pytest.raises(ValueError, match=r"^matrix is not symmetric positive definite: pivot 2"):
        k.cholesky([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1e-3]])
    with pytest.raises(ValueError, match="M \\+ A: entry"):
        k.inv_spd([[1.0, 0.0], [0.0, 1.0]], [0.0, math.inf], name="M + A")
    # the diagonal makes an indefinite matrix definite: accepted
    assert k.cholesky([[1.0, 2.0], [2.0, 1.0]], [3.0, 3.0]) == k.cholesky([[4.0, 2.0], [2.0, 4.0]])
    big = np.eye(kernel.MAX_N + 1).tolist()
    with pytest.raises(ValueError, match="1 to 16 rows, got 17"):
        k.cholesky(big)


def test_a_nearly_singular_matrix_is_refused_not_answered_with_garbage() -> None:
    # rank 1 plus rounding: the second pivot is (numerically) zero or negative
    v = np.array([1.0, 1.0 / 3.0])
    m = np.outer(v, v).tolist()
    for impl in kernel.IMPLEMENTATIONS.values():
        with pytest.raises(ValueError, match="not symmetric positive definite: pivot 1"):
            impl.solve_spd(m, [1.0, 1.0])
