"""The design procedure of Section 6 as a pure function: eqs. (39), (42), (43), (45)-(48).

``design(lambda_d, robust_gain)`` must reproduce Table 1 at ``lambda_d = 50`` rad/s, and the gains
it returns must place every pole of the double-sliding dynamics (41) at ``-lambda_d``. The error
dynamics are built here from the observer equations (23) (with ``sat(x1~) = x1~ / eps_o``) and the
closed-loop sliding function, not from the package's code, so the test checks the design against
the paper's analysis.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from agents import PAPER_GAINS, Gains, design, lambda_from_delay
from agents.observers import expm

LAMBDA = 50.0  # rad/s, Table 1

# ---------------------------------------------------------------------------- helpers


def observer_error_matrix(g: Gains, j: int = 0) -> np.ndarray:
    """Eq. (23) inside the boundary layer, state ``[x1~, x2~, x3~]``.

    ``x1~' = x2~ - (k1/eps_o) x1~``
    ``x2~' = -(k2/eps_o) x1~ + Psi~`` with ``Psi~ = alpha3^2 x2~ - alpha3 x3~`` (from eq. (22))
    ``x3~' = alpha3^2 (-x3~ + alpha3 x2~) + Psi'/alpha3``
    """
    a = g.k1[j] / g.eps_o[j]
    b = g.k2[j] / g.eps_o[j]
    al = g.alpha3[j]
    return np.array([[-a, 1.0, 0.0], [-b, al**2, -al], [0.0, al**3, -(al**2)]])


def double_sliding_matrix(g: Gains, j: int = 0) -> np.ndarray:
    """Eq. (41): the observer errors plus the actual sliding function ``s``, state ``[x~, s]``.

    The ``s`` row is eq. (40) re-derived from (31), (33), (37) and (23) (inside both boundary
    layers, ``L = K/eps_c``, ``a = k1/eps_o``, ``b = k2/eps_o``):
    ``s' = -L s + [b + (a - L)(c - a)] x1~ - (L + c) x2~ - Psi~``.
    With ``c = L`` this is the row ``[b - (c - a)^2, -(2c + alpha3^2), alpha3, -c]``.
    """
    a = g.k1[j] / g.eps_o[j]
    b = g.k2[j] / g.eps_o[j]
    al = g.alpha3[j]
    big_l = g.K[j] / g.eps_c[j]
    c = g.c[j]
    m = np.zeros((4, 4))
    m[:3, :3] = observer_error_matrix(g, j)
    # -Psi~ = -alpha3^2 x2~ + alpha3 x3~
    m[3] = [b + (a - big_l) * (c - a), -(big_l + c) - al**2, al, -big_l]
    return m


def transfer(m: np.ndarray, out: int, p: complex, alpha3: float) -> complex:
    """Psi(p) -> state ``out``: the input is ``Psi'/alpha3`` on the x3~ row, so ``p/alpha3``."""
    n = len(m)
    b = np.zeros(n)
    b[2] = 1.0 / alpha3
    x = np.linalg.solve(p * np.eye(n) - m, b)
    return complex(p * x[out])


# ---------------------------------------------------------------------------- Table 1, eq. (39)


@pytest.mark.parametrize("robust_gain", [1.0, 150.0, 500.0, 2000.0])
def test_table1_at_lambda_50(robust_gain: float) -> None:
    """Table 1: k1/eps_o = 150, k2/k1 = 50, alpha3 = sqrt(50/3), K/eps_c = 50, c = 50 (rad/s)."""
    g = design(LAMBDA, robust_gain)
    np.testing.assert_allclose(g.k1 / g.eps_o, 150.0, rtol=1e-14)
    np.testing.assert_allclose(g.k2 / g.k1, 50.0, rtol=1e-14)
    np.testing.assert_allclose(g.alpha3, math.sqrt(50.0 / 3.0), rtol=1e-14)
    np.testing.assert_allclose(g.K / g.eps_c, 50.0, rtol=1e-14)
    np.testing.assert_allclose(g.c, 50.0, rtol=0)
    np.testing.assert_allclose(g.lambda_d, 50.0, rtol=0)
    # The robust gain is k2, eq. (9), and sets the remaining scale: eps_o = k1/(3 lambda_d).
    np.testing.assert_allclose(g.k2, robust_gain, rtol=0)
    np.testing.assert_allclose(g.k1, robust_gain / 50.0, rtol=1e-14)
    np.testing.assert_allclose(g.eps_o, robust_gain / (50.0 * 150.0), rtol=1e-14)


@pytest.mark.parametrize(
    ("lambda_d", "robust_gain"), [(50.0, 500.0), (200.0 / 3.0, 150.0), (7.0, 3.0)]
)
def test_eq39_controller_gain_at_equality(lambda_d: float, robust_gain: float) -> None:
    """Eq. (39) at equality: K = k1^2/eps_o; with (43) this is K = 3 k2 and eps_c = K/lambda_d."""
    g = design(lambda_d, robust_gain)
    np.testing.assert_allclose(g.K, g.k1**2 / g.eps_o, rtol=1e-14)
    np.testing.assert_allclose(g.K, 3.0 * robust_gain, rtol=1e-14)
    np.testing.assert_allclose(g.eps_c, g.K / lambda_d, rtol=1e-14)


def test_per_joint_broadcasting() -> None:
    """A scalar and a per-joint value broadcast; each joint is the scalar design of its values."""
    g = design(LAMBDA, (500.0, 1000.0, 2000.0))
    assert g.n_joints == 3
    for field in ("lambda_d", "k1", "k2", "eps_o", "alpha3", "K", "eps_c", "c"):
        assert getattr(g, field).shape == (3,), field

    lams, gammas = (40.0, 50.0), (100.0, 300.0)
    g2 = design(lams, gammas)
    assert g2.n_joints == 2
    for j, (lam, gamma) in enumerate(zip(lams, gammas)):
        single = design(lam, gamma)
        for field in ("lambda_d", "k1", "k2", "eps_o", "alpha3", "K", "eps_c", "c"):
            assert getattr(g2, field)[j] == pytest.approx(getattr(single, field)[0], rel=1e-15)

    g3 = design((40.0, 50.0), 100.0)
    np.testing.assert_allclose(g3.k2, [100.0, 100.0])
    np.testing.assert_allclose(g3.k1, [2.5, 2.0])

    with pytest.raises(ValueError):
        design((40.0, 50.0), (1.0, 2.0, 3.0))


def test_puma_paper_gains() -> None:
    """Section 9: lambda_d = 50 rad/s, robust gains 500, 1000, 2000 rad/s^2 (Fig. 10 bounds)."""
    paper = PAPER_GAINS["PUMA560"]
    assert paper["lambda_d"] == 50.0
    assert tuple(paper["robust_gain"]) == (500.0, 1000.0, 2000.0)
    g = design(paper["lambda_d"], paper["robust_gain"])
    np.testing.assert_allclose(g.k2, [500.0, 1000.0, 2000.0], rtol=0)
    np.testing.assert_allclose(g.k1, [10.0, 20.0, 40.0], rtol=1e-14)
    np.testing.assert_allclose(g.eps_o, [1.0 / 15.0, 2.0 / 15.0, 4.0 / 15.0], rtol=1e-14)
    np.testing.assert_allclose(g.K, [1500.0, 3000.0, 6000.0], rtol=1e-14)
    np.testing.assert_allclose(g.eps_c, [30.0, 60.0, 120.0], rtol=1e-14)


def test_scara_paper_lambda_from_sampling_period() -> None:
    """Section 8: 1 kHz sampling is the dominant delay, so eq. (47) gives 1/(15 ms) = 66.7 rad/s."""
    assert PAPER_GAINS["SCARA"]["lambda_d"] == pytest.approx(1000.0 / 15.0, rel=1e-15)


# ---------------------------------------------------------------------------- poles, eq. (42)


@pytest.mark.parametrize("lambda_d", [50.0, 200.0 / 3.0, 3.2])
@pytest.mark.parametrize("robust_gain", [150.0, 2000.0])
def test_observer_poles_triple_at_minus_lambda(lambda_d: float, robust_gain: float) -> None:
    """The SPO error dynamics (23) have characteristic polynomial (lambda + lambda_d)^3."""
    g = design(lambda_d, robust_gain)
    coeffs = np.poly(observer_error_matrix(g))
    np.testing.assert_allclose(coeffs, np.poly([-lambda_d] * 3), rtol=1e-9)


def test_observer_char_poly_is_the_cubic_of_eq42_for_any_gains() -> None:
    """Eq. (42)'s cubic: p^3 + (k1/eps_o) p^2 + (k2/eps_o) p + alpha3^2 k2/eps_o, any gains."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        k1, k2, eps, al = rng.uniform(0.5, 20.0, size=4)
        g = Gains(*(np.array([x]) for x in (10.0, k1, k2, eps, al, 1.0, 1.0, 1.0)))
        a, b = k1 / eps, k2 / eps
        np.testing.assert_allclose(
            np.poly(observer_error_matrix(g)), [1.0, a, b, al * al * b], rtol=1e-9
        )


@pytest.mark.parametrize("lambda_d", [50.0, 200.0 / 3.0])
def test_double_sliding_poles_quadruple_at_minus_lambda(lambda_d: float) -> None:
    """Eq. (41)-(43): with c = K/eps_c = lambda_d the 4th pole joins: (lambda + lambda_d)^4."""
    g = design(lambda_d, 500.0)
    m = double_sliding_matrix(g)
    np.testing.assert_allclose(np.poly(m), np.poly([-lambda_d] * 4), rtol=1e-9)
    # Block-triangular: the s row adds the pole -c to the observer's cubic, eq. (42).
    assert np.all(m[:3, 3] == 0.0)
    assert m[3, 3] == pytest.approx(-g.c[0])


@pytest.mark.parametrize("w_over_lambda", [0.01, 0.1, 0.4, 1.0, 3.0, 30.0])
def test_state_space_gives_transfer_functions_45_and_48(w_over_lambda: float) -> None:
    """The designed error dynamics give eqs. (44), (45) and (48) at p = j w."""
    lam = LAMBDA
    g = design(lam, 500.0)
    m = double_sliding_matrix(g)
    al = float(g.alpha3[0])
    p = 1j * w_over_lambda * lam
    x2 = transfer(m, 1, p, al)
    s = transfer(m, 3, p, al)
    psi_err = al**2 * x2 - al * transfer(m, 2, p, al)
    assert x2 == pytest.approx(-p * (p + 3 * lam) / (p + lam) ** 3, rel=1e-10)
    assert s == pytest.approx(p * (p * p + 5 * lam * p + 10 * lam**2) / (p + lam) ** 4, rel=1e-10)
    assert psi_err == pytest.approx(
        -p * (p * p + 3 * lam * p + 3 * lam**2) / (p + lam) ** 3, rel=1e-10
    )


def test_so_error_dynamics_give_eq46() -> None:
    """The SO (15) inside its boundary layer: x2~(p) = -(p + 3l)/(p^2 + 3l p + 3l^2) Psi(p)."""
    lam = LAMBDA
    g = design(lam, 500.0)
    a, b = g.k1[0] / g.eps_o[0], g.k2[0] / g.eps_o[0]
    m = np.array([[-a, 1.0], [-b, 0.0]])  # x2~' = -(k2/eps_o) x1~ - Psi
    np.testing.assert_allclose(np.poly(m), [1.0, 3 * lam, 3 * lam**2], rtol=1e-12)
    for w in (0.5, 20.0, 50.0, 500.0):
        p = 1j * w
        x2 = np.linalg.solve(p * np.eye(2) - m, np.array([0.0, -1.0]))[1]
        assert x2 == pytest.approx(-(p + 3 * lam) / (p * p + 3 * lam * p + 3 * lam**2), rel=1e-10)


def test_fig3_spo_beats_so_below_0p4_lambda() -> None:
    """Fig. 3: |(45)| < |(46)| exactly below w = lambda_d/sqrt(6) = 0.408 lambda_d, > above."""
    lam = LAMBDA

    def ratio(w: float) -> float:
        p = 1j * w
        g45 = -p * (p + 3 * lam) / (p + lam) ** 3
        g46 = -(p + 3 * lam) / (p * p + 3 * lam * p + 3 * lam**2)
        return abs(g45) / abs(g46)

    cross = lam / math.sqrt(6.0)
    assert ratio(cross) == pytest.approx(1.0, rel=1e-12)
    for w in np.geomspace(1e-3 * lam, 0.99 * cross, 25):
        assert ratio(w) < 1.0
    for w in np.geomspace(1.01 * cross, 1e3 * lam, 25):
        assert ratio(w) > 1.0
    assert ratio(1e4 * lam) == pytest.approx(1.0, abs=1e-3)  # "minimal discrepancy" at high w


# ---------------------------------------------------------------------------- eq. (47), errors


@pytest.mark.parametrize(
    ("tau", "expected"), [(1e-3, 1000.0 / 15.0), (1.0 / 600.0, 40.0), (1.0 / 750.0, 50.0)]
)
def test_lambda_from_delay_eq47(tau: float, expected: float) -> None:
    """Eq. (47): lambda_d = 1/(15 tau_hw); 600 Hz gives 40 rad/s (the paper then takes 50)."""
    assert lambda_from_delay(tau) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("tau", [0.0, -1e-3, math.nan, math.inf])
def test_lambda_from_delay_rejects_non_positive(tau: float) -> None:
    with pytest.raises(ValueError, match="tau_hw"):
        lambda_from_delay(tau)


@pytest.mark.parametrize(
    ("lambda_d", "robust_gain", "name"),
    [
        (0.0, 1.0, "lambda_d"),
        (-50.0, 1.0, "lambda_d"),
        (math.nan, 1.0, "lambda_d"),
        (math.inf, 1.0, "lambda_d"),
        (50.0, 0.0, "robust_gain"),
        (50.0, -1.0, "robust_gain"),
        (50.0, (500.0, 0.0, 2000.0), "robust_gain"),
        ((50.0, -1.0), 10.0, "lambda_d"),
    ],
)
def test_design_rejects_non_positive(lambda_d: object, robust_gain: object, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        design(lambda_d, robust_gain)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- expm


def _augmented(lam: float, gamma: float, h: float) -> np.ndarray:
    """The block matrix the observers exponentiate: [[A h, B h, 0], [0, 0, I], [0, 0, 0]]."""
    g = design(lam, gamma)
    a = observer_error_matrix(g)
    b = np.array([[g.k1[0] / g.eps_o[0], 0.0], [g.k2[0] / g.eps_o[0], 1.0], [0.0, g.alpha3[0]]])
    big = np.zeros((7, 7))
    big[:3, :3] = a * h
    big[:3, 3:5] = b * h
    big[3:5, 5:] = np.eye(2)
    return big


@pytest.mark.parametrize(
    ("lam", "h"),
    # lambda_d * h from 0.005 to 5: eq. (47) puts it at 1/15; 0.083 for the PUMA at 600 Hz.
    [
        (3.2, 1e-2),
        (3.2, 0.1),
        (50.0, 1.0 / 600.0),
        (50.0, 1e-3),
        (50.0, 0.1),
        (500.0, 1e-3),
        (500.0, 1e-2),
        (1000.0 / 15.0, 1e-3),
    ],
)
def test_expm_matches_scipy_on_observer_matrices(lam: float, h: float) -> None:
    big = _augmented(lam, 1000.0, h)
    ref = scipy.linalg.expm(big)
    np.testing.assert_allclose(expm(big), ref, rtol=1e-11, atol=1e-13 * np.abs(ref).max())


def test_expm_matches_scipy_on_random_and_special_matrices() -> None:
    rng = np.random.default_rng(7)
    cases = [
        np.zeros((3, 3)),
        np.array([[0.0, 1.0], [0.0, 0.0]]),
        np.array([[0.0, 5.0], [-5.0, 0.0]]),
    ]
    cases.append(np.array([[-1000.0, 1.0], [0.0, -1.0]]))
    for scale in (1e-6, 0.1, 0.5, 1.0, 3.0, 10.0, 30.0):
        for n in (2, 3, 7):
            cases.append(rng.standard_normal((n, n)) * scale / math.sqrt(n))
    for a in cases:
        ref = scipy.linalg.expm(a)
        got = expm(a)
        err = np.linalg.norm(got - ref) / np.linalg.norm(ref)
        assert err < 1e-11, (a, err)
