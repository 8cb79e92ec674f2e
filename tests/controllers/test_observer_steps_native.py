"""The observers' compiled steps (Levant's period, the SO/SPO step) equal their Python twins."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.observers import nonlinear, sliding

native = pytest.importorskip("agents.observers._steps")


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


@pytest.mark.parametrize("states", [2, 3])
def test_the_compiled_sliding_step_equals_the_python_twin_bit_for_bit(states: int) -> None:
    rng = np.random.default_rng(states)
    outside = 0
    for trial in range(500):
        n = 1 + trial % 12
        z = rng.standard_normal((n, states))
        y0 = z[:, 0] + rng.standard_normal(n) * 1e-3
        y1 = y0 + rng.standard_normal(n) * 1e-3
        v = rng.standard_normal(n)
        block = rng.standard_normal((n, states, states + 3))
        block[:, 0, :] *= 1e-3  # x1's new value near y0 + (y1 - y0), inside or outside eps
        block[:, 0, states] += 1.0
        block[:, 0, states + 2] += 1.0
        rows = block.tolist()
        eps = rng.uniform(5e-4, 5e-3, n).tolist()
        args = (z.tolist(), y0.tolist(), y1.tolist(), v.tolist(), rows, eps)
        expected = sliding.sliding_linear_step_py(*args)
        assert native.sliding_linear_step(*args) == expected
        outside += expected is None
    assert 50 < outside < 450  # both branches taken


def test_the_sliding_observers_use_the_compiled_step() -> None:
    assert sliding.sliding_linear_step is native.sliding_linear_step


def test_the_compiled_smcspo_law_equals_the_python_twin_bit_for_bit() -> None:
    laws = pytest.importorskip("agents._laws")
    from agents import controllers

    assert controllers.smcspo_law is laws.smcspo_law
    rng = np.random.default_rng(7)
    branches = set()
    for trial in range(2000):
        n = 1 + trial % 12
        eps_o = rng.uniform(1e-4, 1e-2, n)
        y = rng.standard_normal(n)
        z = np.column_stack([y + rng.standard_normal(n) * eps_o * 2.0, rng.standard_normal((n, 2))])
        psi = rng.standard_normal(n).tolist()
        values = rng.standard_normal(5 * n).tolist()
        gains = [
            (k1, e, big_k, ec, c, xg, sg)
            for k1, e, big_k, ec, c, xg, sg in zip(
                *(rng.uniform(0.1, 50.0, n).tolist() for _ in range(2)),
                eps_o.tolist(),
                *(rng.uniform(0.01, 50.0, n).tolist() for _ in range(4)),
            )
        ]
        gains = [(g[0], g[2], g[1], g[3], g[4], g[5], g[6]) for g in gains]  # eps_o second
        args = (z.tolist(), y.tolist(), psi, values, n, gains)
        expected = controllers.smcspo_law_py(*args)
        assert laws.smcspo_law(*args) == expected
        branches.update(abs(zj[0] - yj) <= g[1] for zj, yj, g in zip(args[0], y.tolist(), gains))
    assert branches == {True, False}  # inside and outside the observer's boundary layer
