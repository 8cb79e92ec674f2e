"""The SO (eq. 15) and the SPO (eqs. 21-22) against the paper's analysis, eqs. (44)-(48).

The synthetic plant is the paper's decoupled joint, eq. (13): ``x1'' = v + Psi`` with a known
nominal acceleration ``v`` and an injected perturbation ``Psi``. It is integrated exactly between
samples (``v`` is held, ``Psi`` is a constant or a sum of sinusoids integrated in closed form), so
the measurement the observer reads is exact and every mismatch is the observer's own.

The predicted responses are exact too: the continuous transfer functions are driven by an
exosystem that generates ``Psi`` (a constant and sinusoids), and the augmented autonomous system is
propagated with ``scipy.linalg.expm``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
import scipy.signal

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import SMCSPO, SlidingObserver, SlidingPerturbationObserver, design

LAMBDA = 50.0  # rad/s, the paper's PUMA design
HZ = 600.0  # the paper's PUMA sampling rate: the hardest rate in the paper for the observer
ROBUST_GAIN = 100.0  # k2, rad/s^2: an upper bound of every |Psi| injected below

# ---------------------------------------------------------------------------- helpers


@dataclass(frozen=True)
class Sines:
    """``Psi(t) = offset + sum_i amp_i sin(w_i t + phase_i)`` with closed-form integrals."""

    offset: float = 0.0
    terms: tuple[tuple[float, float, float], ...] = ()  # (amplitude, omega, phase)

    def __call__(self, t: float) -> float:
        return self.offset + sum(a * math.sin(w * t + f) for a, w, f in self.terms)

    def int1(self, t0: float, t1: float) -> float:
        """Integral of Psi over [t0, t1]."""
        out = self.offset * (t1 - t0)
        for a, w, f in self.terms:
            out -= a / w * (math.cos(w * t1 + f) - math.cos(w * t0 + f))
        return out

    def int2(self, t0: float, t1: float) -> float:
        """Double integral: int_t0^t1 int_t0^tau Psi."""
        h = t1 - t0
        out = 0.5 * self.offset * h * h
        for a, w, f in self.terms:
            out += -a / w**2 * (math.sin(w * t1 + f) - math.sin(w * t0 + f))
            out += a / w * math.cos(w * t0 + f) * h
        return out


def exact_response(
    num: Sequence[float], den: Sequence[float], psi: Sines, t: np.ndarray
) -> np.ndarray:
    """Zero-state response of ``num/den`` (strictly proper) to ``psi`` (for t >= 0) at ``t``.

    ``t`` must be uniformly spaced from 0. Exact up to rounding: the exosystem generating ``psi``
    is appended to the filter's state and the autonomous system is stepped with its expm.
    """
    a, b, c, d = scipy.signal.tf2ss(num, den)
    assert np.allclose(d, 0.0), "strictly proper filters only"
    n = a.shape[0]
    blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = [
        (np.zeros((1, 1)), np.array([psi.offset]), np.array([1.0]))
    ]
    for amp, w, f in psi.terms:  # state (sin(wt+f), cos(wt+f))
        blocks.append(
            (
                np.array([[0.0, w], [-w, 0.0]]),
                np.array([amp, 0.0]),
                np.array([math.sin(f), math.cos(f)]),
            )
        )
    m = n + sum(len(blk[1]) for blk in blocks)
    big = np.zeros((m, m))
    big[:n, :n] = a
    z = np.zeros(m)
    i = n
    for s, out, w0 in blocks:
        k = len(out)
        big[i : i + k, i : i + k] = s
        big[:n, i : i + k] = b @ out[None, :]
        z[i : i + k] = w0
        i += k
    step = scipy.linalg.expm(big * (t[1] - t[0]))
    y = np.empty(len(t))
    for k in range(len(t)):
        y[k] = float((c @ z[:n])[0])
        z = step @ z
    return y


def poly_pow(lam: float, n: int) -> np.ndarray:
    """Coefficients of (p + lam)^n."""
    return np.poly([-lam] * n)


def eq45(lam: float) -> tuple[list[float], np.ndarray]:
    """SPO: x2~(p)/Psi(p) = -p (p + 3 lam) / (p + lam)^3."""
    return [-1.0, -3.0 * lam, 0.0], poly_pow(lam, 3)


def eq46(lam: float) -> tuple[list[float], list[float]]:
    """SO: x2~(p)/Psi(p) = -(p + 3 lam) / (p^2 + 3 lam p + 3 lam^2)."""
    return [-1.0, -3.0 * lam], [1.0, 3.0 * lam, 3.0 * lam**2]


def eq48(lam: float) -> tuple[list[float], np.ndarray]:
    """SMCSPO: s(p)/Psi(p) = p (p^2 + 5 lam p + 10 lam^2) / (p + lam)^4."""
    return [1.0, 5.0 * lam, 10.0 * lam**2, 0.0], poly_pow(lam, 4)


def magnitude(num: Sequence[float], den: Sequence[float], w: float) -> float:
    """|num(jw)/den(jw)|."""
    p = 1j * w
    return abs(np.polyval(num, p) / np.polyval(den, p))


def rel_rms(measured: np.ndarray, predicted: np.ndarray) -> float:
    """RMS of the mismatch relative to the RMS of the prediction."""
    return float(np.sqrt(np.mean((measured - predicted) ** 2)) / np.sqrt(np.mean(predicted**2)))


def designed_step(lam: float, t: np.ndarray) -> np.ndarray:
    """Step response of lambda^3/(p + lambda)^3: 1 - e^{-lt} (1 + lt + (lt)^2/2)."""
    x = lam * t
    return 1.0 - np.exp(-x) * (1.0 + x + 0.5 * x * x)


@dataclass
class ObserverRun:
    """Samples of an observer run on the synthetic plant, at t_k = k h (k = 0..N)."""

    t: np.ndarray
    x1_err: np.ndarray  # x1^ - x1
    x2_err: np.ndarray  # x2^ - x2
    psi_hat: np.ndarray
    eps_o: float


def run_observer(
    observer: SlidingObserver,
    psi: Sines,
    v_of_t: Any,
    seconds: float,
    x0: tuple[float, float],
) -> ObserverRun:
    """Drive ``observer`` with the exact samples of ``x1'' = v_k + Psi(t)``, ``v`` held per step.

    The observer starts on the true state (x~ = 0) with zero perturbation estimate.
    """
    h = observer.dt
    n = int(round(seconds / h))
    x1, x2 = x0
    observer.reset(np.array([x1]), np.array([x2]))
    out = np.zeros((3, n + 1))  # x1~, x2~, Psi^ at t_k
    out[:, 0] = [0.0, 0.0, observer.perturbation_hat[0]]
    for k in range(n):
        t0, t1 = k * h, (k + 1) * h
        v = float(v_of_t(t0))
        x1, x2 = x1 + x2 * h + 0.5 * v * h * h + psi.int2(t0, t1), x2 + v * h + psi.int1(t0, t1)
        observer.update(np.array([x1]), np.array([v]))
        out[:, k + 1] = [
            observer.error[0],
            observer.qd_hat[0] - x2,
            observer.perturbation_hat[0],
        ]
    return ObserverRun(np.arange(n + 1) * h, out[0], out[1], out[2], float(observer.gains.eps_o[0]))


# ---------------------------------------------------------------------------- (1) DC rejection

PSI0 = 30.0  # rad/s^2, below ROBUST_GAIN so the observer stays in its boundary layer
V_AMP, V_W = 0.3, 3.0  # the known nominal motion: v = -Psi0 - A w^2 sin(w t), so |x1| stays small


def _v_smooth(t: float) -> float:
    return -PSI0 - V_AMP * V_W**2 * math.sin(V_W * t)


def test_spo_estimates_constant_perturbation_at_designed_rate() -> None:
    """SPO alone, injected Psi0: Psi^/Psi0 is the step response of lambda_d^3/(p + lambda_d)^3.

    From eq. (44), Psi^ = Psi + Psi~ = lambda_d^3/(p + lambda_d)^3 Psi: the triple pole of (42).
    Measured at 600 Hz: max |Psi^/Psi0 - step| = 8.4e-7; the tolerance 1e-5 is 12x that and
    6000x below the 0.064 that a 10 % error in the pole location would give.
    """
    g = design(LAMBDA, ROBUST_GAIN)
    obs = SlidingPerturbationObserver(g, 1.0 / HZ)
    run = run_observer(obs, Sines(PSI0), _v_smooth, 1.0, (0.0, V_AMP * V_W))

    # The linear analysis holds: the observer never left its boundary layer |x1~| <= eps_o.
    assert np.max(np.abs(run.x1_err)) < 0.5 * run.eps_o
    ratio = run.psi_hat / PSI0
    err = np.max(np.abs(ratio - designed_step(LAMBDA, run.t)))
    assert err < 1e-5, f"max |Psi^/Psi0 - designed step| = {err:.2e}"

    # The rate itself: a least-squares fit of lambda in the step response recovers lambda_d.
    fit = scipy.optimize.minimize_scalar(
        lambda lam: float(np.sum((ratio - designed_step(lam, run.t)) ** 2)),
        bounds=(0.5 * LAMBDA, 2.0 * LAMBDA),
        method="bounded",
        options={"xatol": 1e-8},
    )
    assert fit.x == pytest.approx(LAMBDA, rel=1e-4)

    # DC rejection: no steady-state error in Psi^ (eq. (44) has a zero at p = 0).
    assert abs(ratio[-1] - 1.0) < 1e-6
    print(f"\nSPO step: max|Psi^/Psi0 - step| = {err:.2e}, fitted lambda = {fit.x:.6f} rad/s")


def test_so_has_steady_velocity_error_spo_has_none() -> None:
    """Constant Psi0: SO's x2~ -> -Psi0/lambda_d (DC gain of eq. (46)); SPO's -> 0 (eq. (45))."""
    g = design(LAMBDA, ROBUST_GAIN)
    x0 = (0.0, V_AMP * V_W)
    so = run_observer(SlidingObserver(g, 1.0 / HZ), Sines(PSI0), _v_smooth, 1.0, x0)
    spo = run_observer(SlidingPerturbationObserver(g, 1.0 / HZ), Sines(PSI0), _v_smooth, 1.0, x0)
    for run in (so, spo):
        assert np.max(np.abs(run.x1_err)) < run.eps_o
    dc = -PSI0 / LAMBDA
    num, den = eq46(LAMBDA)
    assert num[-1] / den[-1] * PSI0 == pytest.approx(dc, rel=1e-15)  # (46) at p = 0
    # Measured: SO 3.1e-6 relative to -Psi0/lambda_d; SPO 3.1e-6 of Psi0/lambda_d.
    assert so.x2_err[-1] == pytest.approx(dc, rel=1e-4)
    assert abs(spo.x2_err[-1]) < 1e-4 * abs(dc)
    # The SO also carries no perturbation estimate.
    assert np.all(so.psi_hat == 0.0)
    print(f"\nDC: SO x2~ = {so.x2_err[-1]:.6g} (pred {dc:.6g}); SPO x2~ = {spo.x2_err[-1]:.3g}")


# ---------------------------------------------------------------------------- (3) Fig. 3

PSI_AMP = 50.0  # rad/s^2: half the robust gain, so |x1~| stays inside eps_o for both observers


def _sinusoid_amplitude(observer: SlidingObserver, w: float) -> tuple[float, float]:
    """|x2~|/|Psi| in steady state under Psi = A sin(w t), and max |x1~|/eps_o."""
    psi = Sines(0.0, ((PSI_AMP, w, 0.0),))
    period = 2.0 * math.pi / w
    periods = max(2, math.ceil(1.0 / period))
    seconds = 0.5 + periods * period  # 0.5 s = 25/lambda_d: transients below 1e-8
    # x1 = -(A/w^2) sin(w t), v = 0: x1'' = Psi exactly; start on the true velocity.
    run = run_observer(observer, psi, lambda t: 0.0, seconds, (0.0, -PSI_AMP / w))
    m = run.t >= run.t[-1] - periods * period
    basis = np.stack([np.sin(w * run.t[m]), np.cos(w * run.t[m])], axis=1)
    coef, *_ = np.linalg.lstsq(basis, run.x2_err[m], rcond=None)
    return float(np.hypot(*coef)) / PSI_AMP, float(np.max(np.abs(run.x1_err)) / run.eps_o)


CROSSOVER = 1.0 / math.sqrt(6.0)  # |(45)| = |(46)| at w = lambda_d / sqrt(6) = 0.408 lambda_d


@pytest.mark.parametrize("w_over_lambda", [0.05, 0.1, 0.2, 0.6, 1.0, 2.0])
def test_frequency_response_matches_eqs_45_and_46(w_over_lambda: float) -> None:
    """Sinusoidal Psi: measured |x2~|/|Psi| of each observer is its eq. (45)/(46) magnitude.

    Measured at 600 Hz: within 0.07 % up to 2 lambda_d (worst at 2 lambda_d); tolerance 0.3 %.
    The SPO attenuates more than the SO below 0.408 lambda_d and slightly less above (Fig. 3).
    """
    w = w_over_lambda * LAMBDA
    g = design(LAMBDA, ROBUST_GAIN)
    spo, spo_in = _sinusoid_amplitude(SlidingPerturbationObserver(g, 1.0 / HZ), w)
    so, so_in = _sinusoid_amplitude(SlidingObserver(g, 1.0 / HZ), w)
    assert spo_in < 1.0 and so_in < 1.0  # inside the boundary layer: the linear analysis holds
    pred_spo = magnitude(*eq45(LAMBDA), w)
    pred_so = magnitude(*eq46(LAMBDA), w)
    print(
        f"\nw = {w_over_lambda} lambda_d: SPO {spo:.6g} (eq. 45: {pred_spo:.6g}, "
        f"{spo / pred_spo - 1:+.2e}); SO {so:.6g} (eq. 46: {pred_so:.6g}, {so / pred_so - 1:+.2e})"
    )
    assert spo == pytest.approx(pred_spo, rel=3e-3)
    assert so == pytest.approx(pred_so, rel=3e-3)
    if w_over_lambda < CROSSOVER:
        assert spo < so
    else:
        assert spo > so


# ---------------------------------------------------------------------------- misc API


def test_reset_sets_initial_estimates() -> None:
    """reset(y, qd_hat, perturbation_hat) starts there; defaults are zero velocity and Psi^."""
    g = design((50.0, 60.0), (100.0, 200.0))
    spo = SlidingPerturbationObserver(g, 1e-3)
    spo.reset(np.array([0.1, -0.2]), np.array([1.0, 2.0]), np.array([3.0, -4.0]))
    np.testing.assert_allclose(spo.q_hat, [0.1, -0.2])
    np.testing.assert_allclose(spo.qd_hat, [1.0, 2.0])
    np.testing.assert_allclose(spo.perturbation_hat, [3.0, -4.0], rtol=1e-14)
    spo.reset(np.array([0.5, 0.5]))
    np.testing.assert_allclose(spo.qd_hat, 0.0)
    np.testing.assert_allclose(spo.perturbation_hat, 0.0)


@pytest.mark.parametrize("cls", [SlidingObserver, SlidingPerturbationObserver])
def test_observer_rejects_bad_arguments(cls: type[SlidingObserver]) -> None:
    g = design(LAMBDA, ROBUST_GAIN)
    with pytest.raises(ValueError, match="discretisation"):
        cls(g, 1e-3, "tustin")
    for dt in (0.0, -1e-3, math.nan):
        with pytest.raises(ValueError, match="dt"):
            cls(g, dt)


# ---------------------------------------------------------------------------- (4) discretisation

DISCRETISATIONS = ("foh", "zoh", "euler")
#: The accuracy that agents/observers.py states for its default ("to about 1 %"), and the issue's
#: ceiling for the Section 8 check is 20 %. It is the tolerance for 'foh' here.
FOH_TOLERANCE = 0.01
SETTLE = 0.2  # s: the transient excluded from the comparison, as in the paper's Figs. 7 and 8


@dataclass(frozen=True)
class _UnitInertia:
    """Nominal model of the synthetic plant: one joint with I = 1, so torque = acceleration."""

    n_joints: int = field(default=1)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        return np.eye(1)


#: Synthetic perturbation: a bias plus the reference frequency and two harmonics; |Psi| <= 65.
SYNTH_PSI = Sines(20.0, ((30.0, math.pi / 2, 0.0), (10.0, 3 * math.pi / 2, 0.3), (5.0, 10.0, 1.0)))
SYNTH_GAIN = 150.0  # robust gain > max |Psi|


def _synthetic_mismatch(discretisation: str) -> tuple[float, float]:
    """SMCSPO on x1'' = u + Psi(t) at 600 Hz: rel. RMS of x2~ vs eq. (45) and s vs eq. (48)."""
    dt = 1.0 / HZ
    agent = SMCSPO(_UnitInertia(), dt, LAMBDA, SYNTH_GAIN, discretisation=discretisation)
    amp, w = 0.2, math.pi / 2
    seconds = 4.0
    n = int(round(seconds * HZ))
    t = np.arange(n) * dt
    x1, x2 = 0.0, amp * w
    agent.reset(qd_hat=np.array([x2]))  # the paper's x~(0) = 0 (Section 4.4)
    x2_err, s = np.empty(n), np.empty(n)
    for k in range(n):
        tk = t[k]
        q_ref, qd_ref = amp * math.sin(w * tk), amp * w * math.cos(w * tk)
        qdd_ref = -amp * w * w * math.sin(w * tk)
        u = float(agent.predict(np.array([x1, q_ref, qd_ref, qdd_ref]))[0][0])
        x2_err[k] = agent.estimate.qd_hat[0] - x2
        s[k] = (x2 - qd_ref) + LAMBDA * (x1 - q_ref)
        x1, x2 = (
            x1 + x2 * dt + 0.5 * u * dt * dt + SYNTH_PSI.int2(tk, tk + dt),
            x2 + u * dt + SYNTH_PSI.int1(tk, tk + dt),
        )
    m = t >= SETTLE
    y45 = exact_response(*eq45(LAMBDA), SYNTH_PSI, t)
    y48 = exact_response(*eq48(LAMBDA), SYNTH_PSI, t)
    return rel_rms(x2_err[m], y45[m]), rel_rms(s[m], y48[m])


def _scara_mismatch(discretisation: str) -> list[tuple[float, float]]:
    """SMCSPO on SCARA-v0 (one 4 s period of the reference): per joint (x2~ vs 45, s vs 48).

    Psi[k] is info['perturbation'], the mean over [t_k, t_{k+1}], applied as a zero-order hold;
    the responses are compared at t_k with the estimate made from the observation at t_k.
    """
    env = gym.make("SCARA-v0", episode_seconds=4.0)
    try:
        agent = SMCSPO.from_env(env, discretisation=discretisation)
        obs, info = env.reset(seed=0)
        agent.reset()
        c = agent.gains.c
        t, x2_err, s, psi = [], [], [], []
        done = False
        while not done:
            action, _ = agent.predict(obs)
            t.append(info["time"])
            x2_err.append(agent.estimate.qd_hat - info["qd"])
            s.append(info["qd"] - info["qd_ref"] + c * (info["q"] - info["q_ref"]))
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            psi.append(info["perturbation"])
            done = truncated
    finally:
        env.close()
    tt, e2, ss, pp = (np.asarray(a) for a in (t, x2_err, s, psi))
    lam = float(agent.lambda_d[0])
    m = tt >= SETTLE
    out = []
    for j in range(pp.shape[1]):
        _, y45, _ = scipy.signal.lsim(scipy.signal.lti(*eq45(lam)), pp[:, j], tt, interp=False)
        _, y48, _ = scipy.signal.lsim(scipy.signal.lti(*eq48(lam)), pp[:, j], tt, interp=False)
        out.append((rel_rms(e2[m, j], y45[m]), rel_rms(ss[m, j], y48[m])))
    return out


def test_discretisation_choices() -> None:
    """'foh' vs 'zoh' vs 'euler': relative RMS mismatch with eqs. (45) and (48).

    Measured (rel. RMS after 0.2 s), x2~ vs (45) / s vs (48):

    ==============  =================  =================  =================
    case            foh                zoh                euler
    ==============  =================  =================  =================
    600 Hz synth    0.002 % / 0.44 %   0.88 % / 5.1 %     1.27 % / 1.26 %
    SCARA joint 1   0.14 % / 0.38 %    2.2 % / 17.7 %     1.7 % / 1.04 %
    SCARA joint 2   0.05 % / 0.340 %   0.71 % / 6.3 %     0.49 % / 0.339 %
    ==============  =================  =================  =================

    On x2~, the observer's own output, 'foh' is the most accurate everywhere; its SCARA residual
    is PyBullet's half-physics-step position lead. On s the residual of 'foh' (~0.3-0.4 %) comes
    from the controller's zero-order hold (it scales with lambda_d * dt, and the observer alone
    is exact to 2e-5 on the synthetic plant); there 'euler' ties 'foh' on SCARA joint 2
    (0.339 % vs 0.340 %), so on SCARA the s comparison asserts the worst case over joints.
    """
    table: dict[str, list[tuple[float, float]]] = {}
    for disc in DISCRETISATIONS:
        table[disc] = [_synthetic_mismatch(disc), *_scara_mismatch(disc)]
    rows = ("600 Hz synthetic", "SCARA-v0 joint 1", "SCARA-v0 joint 2")
    print("\nrelative RMS mismatch after 0.2 s: x2~ vs eq. (45) | s vs eq. (48)")
    print(f"{'case':18s}" + "".join(f"{d:>24s}" for d in DISCRETISATIONS))
    for i, row in enumerate(rows):
        cells = "".join(
            f"{table[d][i][0]:>11.4%} |{table[d][i][1]:>10.4%}" for d in DISCRETISATIONS
        )
        print(f"{row:18s}{cells}")

    foh = table["foh"]
    # 'foh' is within the accuracy it states, on every case and both transfer functions.
    assert max(max(cell) for cell in foh) < FOH_TOLERANCE
    for other in ("zoh", "euler"):
        # x2~ (the observer's output): 'foh' is the most accurate in every case.
        for i in range(len(rows)):
            assert foh[i][0] < table[other][i][0], (rows[i], other)
        # s at 600 Hz, the PUMA rate: 'foh' is the most accurate.
        assert foh[0][1] < table[other][0][1], other
        # Worst case over all cases and both transfer functions: 'foh' is the most accurate.
        assert max(max(cell) for cell in foh) < max(max(cell) for cell in table[other]), other
