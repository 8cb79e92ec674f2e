"""Levant's compiled period step equals its Python twin bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.observers import nonlinear

native = pytest.importorskip("agents.observers._levant")


@pytest.mark.parametrize("n", [1, 3, 7, 12])
def test_the_compiled_levant_step_equals_the_python_twin_bit_for_bit(n: int) -> None:
    rng = np.random.default_rng(n)
    for trial in range(200):
        z = rng.standard_normal((n, 3)) * rng.choice([1e-6, 1.0, 100.0])
        if trial % 5 == 0:
            z[:, 0] = 0.25  # on the measurement: the zero branch of |x|^p sign(x)
        y0 = rng.standard_normal(n)
        y1 = y0 + rng.standard_normal(n) * 1e-3
        if trial % 5 == 0:
            y0[:] = y1[:] = 0.25
        v = rng.standard_normal(n) * 10.0
        ell = rng.uniform(1.0, 1e4, n)
        gains = [(2.0 * e ** (1.0 / 3.0), 1.5 * math.sqrt(e), 1.1 * e) for e in ell.tolist()]
        args = (z.tolist(), y0.tolist(), y1.tolist(), v.tolist(), gains, 1e-5, 37)
        assert native.levant_advance(*args) == nonlinear.levant_advance_py(*args)


def test_the_levant_observer_uses_the_compiled_step() -> None:
    assert nonlinear.levant_advance is native.levant_advance


def test_the_compiled_step_refuses_mismatched_lengths() -> None:
    with pytest.raises(ValueError, match="y1 must have 2 entries"):
        native.levant_advance(
            [[0.0] * 3] * 2, [0.0, 0.0], [0.0], [0.0, 0.0], [(1, 1, 1)] * 2, 1e-3, 4
        )
