"""The agents against the paper's Sections 8 and 9, and their policy-like API.

- Section 8 (SCARA-v0, SMCSPO): the recorded true perturbation fed through eq. (45) predicts the
  velocity-estimation error (Fig. 7) and through eq. (48) the sliding function (Fig. 8).
- Section 8: the SCARA robust gain of ``PAPER_GAINS`` bounds the measured ``|Psi|``, eq. (9).
- Section 9 (PUMA560-v0): SMC and CTM are almost identical; SMCSPO, on position only, beats both.
- The agents' API: reset, episode_start, batches of one, estimate, gains, errors.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import scipy.signal

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import CTM, PAPER_GAINS, SMC, SMCSPO, design, lambda_from_delay

SETTLE = 0.2  # s, the transient excluded in Figs. 7 and 8 ("filter transients")

# ---------------------------------------------------------------------------- SCARA, Section 8


@dataclass(frozen=True)
class ScaraRun:
    """Per control step k: the time t_k, the estimate made from obs(t_k), the truth at t_k."""

    t: np.ndarray
    qd_hat: np.ndarray
    qd: np.ndarray
    s: np.ndarray  # (qd - qd_ref) + c (q - q_ref), the actual sliding function (32)
    psi: np.ndarray  # info['perturbation'] of the step [t_k, t_{k+1}]
    lambda_d: float


@pytest.fixture(scope="module")
def scara_run() -> ScaraRun:
    """The paper's Section 8 run: SCARA-v0 (1 kHz, 8 s), ``SMCSPO.from_env(env)`` as shipped."""
    env = gym.make("SCARA-v0")
    try:
        agent = SMCSPO.from_env(env)
        obs, info = env.reset(seed=0)
        agent.reset()
        c = agent.gains.c
        rows: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "qd_hat", "qd", "s", "psi")}
        done = False
        while not done:
            action, _ = agent.predict(obs)
            rows["t"].append(np.array(info["time"]))
            rows["qd_hat"].append(agent.estimate.qd_hat)
            rows["qd"].append(info["qd"])
            rows["s"].append(info["qd"] - info["qd_ref"] + c * (info["q"] - info["q_ref"]))
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            rows["psi"].append(info["perturbation"])
            done = truncated
    finally:
        env.close()
    arrays = {k: np.asarray(v) for k, v in rows.items()}
    return ScaraRun(**arrays, lambda_d=float(agent.lambda_d[0]))


def _zoh_response(num: list[float], den: np.ndarray, psi: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``num/den`` driven by the per-step Psi held over each step, sampled at t_k."""
    _, y, _ = scipy.signal.lsim(scipy.signal.lti(num, den), psi, t, interp=False)
    return np.asarray(y)


def _eq45(lam: float) -> tuple[list[float], np.ndarray]:
    return [-1.0, -3.0 * lam, 0.0], np.poly([-lam] * 3)


def _eq48(lam: float) -> tuple[list[float], np.ndarray]:
    return [1.0, 5.0 * lam, 10.0 * lam**2, 0.0], np.poly([-lam] * 4)


def _rel_rms(measured: np.ndarray, predicted: np.ndarray) -> float:
    return float(np.sqrt(np.mean((measured - predicted) ** 2)) / np.sqrt(np.mean(predicted**2)))


#: Tolerance of the Figs. 7/8 checks: the accuracy agents/observers.py states for its default
#: discretisation ("about 1 %"). Measured: x2~ 0.14 % and 0.05 %, s 0.36 % and 0.34 % (joints 1,
#: 2). The x2~ residual is PyBullet's semi-implicit position update (a half-physics-step lead of
#: q, proportional to qdd: it shrinks 4x at 4x the physics rate); the s residual is the
#: controller's zero-order hold (proportional to lambda_d * dt). A 10 % error in lambda_d gives
#: mismatches of 4-13 %, so 1 % resolves the design.
FIG78_TOLERANCE = 0.01


@pytest.mark.parametrize("joint", [0, 1])
def test_fig7_velocity_estimation_error_follows_eq45(scara_run: ScaraRun, joint: int) -> None:
    """Fig. 7: qd_hat - qd = -p(p + 3 l)/(p + l)^3 Psi, after the first 0.2 s."""
    r = scara_run
    m = r.t >= SETTLE
    measured = r.qd_hat[:, joint] - r.qd[:, joint]
    predicted = _zoh_response(*_eq45(r.lambda_d), r.psi[:, joint], r.t)
    mismatch = _rel_rms(measured[m], predicted[m])
    detuned = [
        _rel_rms(measured[m], _zoh_response(*_eq45(f * r.lambda_d), r.psi[:, joint], r.t)[m])
        for f in (0.9, 1.1)
    ]
    print(f"\nFig. 7 joint {joint + 1}: rel. RMS {mismatch:.4%} (lambda_d -/+10 %: {detuned})")
    assert mismatch < FIG78_TOLERANCE
    assert min(detuned) > 3 * FIG78_TOLERANCE  # the check resolves the designed pole location


@pytest.mark.parametrize("joint", [0, 1])
def test_fig8_sliding_function_follows_eq48(scara_run: ScaraRun, joint: int) -> None:
    """Fig. 8: s = (qd - qd_ref) + c (q - q_ref) = p(p^2 + 5lp + 10l^2)/(p + l)^4 Psi."""
    r = scara_run
    m = r.t >= SETTLE
    measured = r.s[:, joint]
    predicted = _zoh_response(*_eq48(r.lambda_d), r.psi[:, joint], r.t)
    mismatch = _rel_rms(measured[m], predicted[m])
    detuned = [
        _rel_rms(measured[m], _zoh_response(*_eq48(f * r.lambda_d), r.psi[:, joint], r.t)[m])
        for f in (0.9, 1.1)
    ]
    print(f"\nFig. 8 joint {joint + 1}: rel. RMS {mismatch:.4%} (lambda_d -/+10 %: {detuned})")
    assert mismatch < FIG78_TOLERANCE
    assert min(detuned) > 3 * FIG78_TOLERANCE


def test_scara_robust_gain_bounds_the_perturbation(scara_run: ScaraRun) -> None:
    """Eq. (9): k2 = Gamma >= |Psi|. PAPER_GAINS['SCARA'] must bound the Section 8 perturbation.

    Measured peaks of |info['perturbation']| after 0.2 s: 15.67 (joint 1) and 49.00 (joint 2)
    rad/s^2; over the whole run including the start: printed below.
    """
    r = scara_run
    gain = np.asarray(PAPER_GAINS["SCARA"]["robust_gain"], dtype=float)
    m = r.t >= SETTLE
    peak = np.max(np.abs(r.psi[m]), axis=0)
    peak_all = np.max(np.abs(r.psi), axis=0)
    print(
        f"\nSCARA max |Psi| after {SETTLE} s: {np.round(peak, 3)} rad/s^2 "
        f"(whole run: {np.round(peak_all, 3)}); robust gain {gain}, "
        f"ratio {np.round(gain / peak, 2)}"
    )
    assert np.all(peak < gain)
    assert np.all(peak_all < gain)
    # The bound is informative, not arbitrary: joint 2's perturbation is larger (it carries the
    # coupling through I^-1), and the gains are ordered the same way.
    assert peak[1] > peak[0] and gain[1] > gain[0]


def test_scara_paper_lambda_is_eq47_at_1khz() -> None:
    env = gym.make("SCARA-v0")
    try:
        agent = SMCSPO.from_env(env)
    finally:
        env.close()
    np.testing.assert_allclose(agent.lambda_d, lambda_from_delay(1e-3), rtol=1e-15)
    np.testing.assert_allclose(agent.gains.k2, PAPER_GAINS["SCARA"]["robust_gain"], rtol=0)


# ---------------------------------------------------------------------------- PUMA, Section 9


@dataclass(frozen=True)
class PumaRun:
    """One PUMA560-v0 episode: the true tracking error per step, and the SMC's max |s|/eps."""

    t: np.ndarray
    e: np.ndarray
    s_over_eps: float

    def rms(self, start: float, stop: float) -> float:
        """RMS over [start, stop] of the norm of the joint tracking-error vector, rad."""
        m = (self.t >= start - 1e-9) & (self.t <= stop + 1e-9)
        return float(np.sqrt(np.mean(np.sum(self.e[m] ** 2, axis=1))))


AGENTS: dict[str, Any] = {"SMCSPO": SMCSPO, "SMC": SMC, "CTM": CTM}


@functools.cache
def puma_run(agent: str, coulomb: bool, nominal: str, seconds: float) -> PumaRun:
    """SMCSPO on the position-only env, SMC and CTM on ``velocity_sensor=True``; seed 0."""
    cls = AGENTS[agent]
    env = gym.make(
        "PUMA560-v0",
        coulomb_friction=coulomb,
        velocity_sensor=cls is not SMCSPO,
        episode_seconds=seconds,
    )
    try:
        policy = cls.from_env(env, nominal=nominal)
        obs, info = env.reset(seed=0)
        policy.reset()
        t, e = [], []
        s_over_eps = 0.0
        done = False
        while not done:
            if cls is SMC:  # s = e' + c e on the measured velocity, eq. (53)
                n = 3
                q, q_ref, qd_ref, qd = obs[:n], obs[n : 2 * n], obs[2 * n : 3 * n], obs[4 * n :]
                s = qd - qd_ref + policy.gains["c"] * (q - q_ref)
                s_over_eps = max(s_over_eps, float(np.max(np.abs(s) / policy.gains["eps"])))
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            t.append(info["time"])
            e.append(info["q"] - info["q_ref"])
            done = truncated
    finally:
        env.close()
    return PumaRun(np.asarray(t), np.asarray(e), s_over_eps)


def _ratios(coulomb: bool, nominal: str, seconds: float) -> dict[str, float]:
    window = (1.0, seconds)
    rms = {name: puma_run(name, coulomb, nominal, seconds).rms(*window) for name in AGENTS}
    return {
        "SMCSPO": rms["SMCSPO"],
        "SMC": rms["SMC"],
        "CTM": rms["CTM"],
        "SMC/SMCSPO": rms["SMC"] / rms["SMCSPO"],
        "CTM/SMCSPO": rms["CTM"] / rms["SMCSPO"],
        "SMC/CTM": rms["SMC"] / rms["CTM"],
    }


def _print_ratios(title: str, r: dict[str, float]) -> None:
    print(
        f"\n{title}: RMS |e| SMCSPO {r['SMCSPO']:.3e}, SMC {r['SMC']:.3e}, CTM {r['CTM']:.3e} rad;"
        f" ratios SMC/SMCSPO {r['SMC/SMCSPO']:.2f}, CTM/SMCSPO {r['CTM/SMCSPO']:.2f}, "
        f"SMC/CTM {r['SMC/CTM']:.6f}"
    )


#: Ratio thresholds of the issue, with the paper's nominal model. The paper reports at least an
#: order of magnitude; its analysis assumes continuous perturbations (Assumption 1), which Coulomb
#: friction breaks at every velocity reversal.
THRESHOLD = {False: 8.0, True: 1.5}
#: SMC and CTM: the laws (53) and (54) coincide while |s| <= eps (K/eps = c = lambda_d gives
#: -K s/eps - c e' = -2 lambda_d e' - lambda_d^2 e), so any difference is rounding. Measured:
#: SMC/CTM = 1.000000; the issue's bound is 20 %, this checks 1 %.
SMC_CTM_TOLERANCE = 0.01


@pytest.mark.parametrize("coulomb", [False, True], ids=["no-coulomb", "corke-coulomb"])
def test_puma_smcspo_beats_smc_and_ctm_first_reversal(coulomb: bool) -> None:
    """Quick check over 1-3 s (3 s episodes; one velocity reversal, at t = 2 s).

    Measured with the paper's nominal model: 12.2 (no Coulomb) and 1.98 (Corke Coulomb).
    The full 1-8 s claim is ``test_puma_smcspo_beats_smc_and_ctm_full`` (slow).
    """
    r = _ratios(coulomb, "paper", 3.0)
    _print_ratios(f"PUMA 1-3 s, coulomb={coulomb}, nominal=paper", r)
    assert r["SMC/SMCSPO"] >= THRESHOLD[coulomb]
    assert r["CTM/SMCSPO"] >= THRESHOLD[coulomb]


@pytest.mark.parametrize("coulomb", [False, True], ids=["no-coulomb", "corke-coulomb"])
def test_puma_smc_and_ctm_almost_identical(coulomb: bool) -> None:
    """Section 9: "The results of CTM and SMC are almost identical" (sliding regime obtained)."""
    r = _ratios(coulomb, "paper", 3.0)
    smc = puma_run("SMC", coulomb, "paper", 3.0)
    ctm = puma_run("CTM", coulomb, "paper", 3.0)
    diff = float(np.max(np.abs(smc.e - ctm.e)))
    print(
        f"\nSMC vs CTM, coulomb={coulomb}: SMC/CTM = {r['SMC/CTM']:.9f}, "
        f"max |e_SMC - e_CTM| = {diff:.2e} rad, SMC max |s|/eps = {smc.s_over_eps:.3f}"
    )
    assert smc.s_over_eps < 1.0  # the SMC stays in its boundary layer: the premise of the claim
    assert r["SMC/CTM"] == pytest.approx(1.0, abs=SMC_CTM_TOLERANCE)


@pytest.mark.slow
@pytest.mark.parametrize("coulomb", [False, True], ids=["no-coulomb", "corke-coulomb"])
def test_puma_smcspo_beats_smc_and_ctm_full(coulomb: bool) -> None:
    """The issue's claim, 1-8 s: >= 8 without Coulomb friction, >= 1.5 with the Corke levels.

    Measured (paper nominal): 10.6 and 2.19; the paper reports ~10. With 'paper+motor' (the
    paper's model plus the reflected rotor inertia Jm G^2): 8.5 and 2.15 -- both printed; with
    that model only the issue's robust claim (>= 1.5) is asserted.
    """
    r = _ratios(coulomb, "paper", 8.0)
    _print_ratios(f"PUMA 1-8 s, coulomb={coulomb}, nominal=paper", r)
    rm = _ratios(coulomb, "paper+motor", 8.0)
    _print_ratios(f"PUMA 1-8 s, coulomb={coulomb}, nominal=paper+motor", rm)
    assert r["SMC/SMCSPO"] >= THRESHOLD[coulomb]
    assert r["CTM/SMCSPO"] >= THRESHOLD[coulomb]
    assert rm["SMC/SMCSPO"] >= THRESHOLD[True]
    assert rm["CTM/SMCSPO"] >= THRESHOLD[True]
    for ratios in (r, rm):
        assert ratios["SMC/CTM"] == pytest.approx(1.0, abs=SMC_CTM_TOLERANCE)

    # Why Coulomb friction costs the order of magnitude: SMCSPO's error concentrates in the
    # 0.5 s after each velocity reversal (t = 2, 4, 6 s; 21 % of the window), where the friction
    # jumps and Assumption 1 fails. Measured share of the squared error there: 0.93 with Coulomb
    # friction, 0.10 without (CTM: 0.22 and 0.23, i.e. no concentration).
    share = _share_after_reversals(puma_run("SMCSPO", coulomb, "paper", 8.0))
    print(f"SMCSPO squared error in the 0.5 s after reversals: {share:.3f}")
    if coulomb:
        assert share > 0.75
    else:
        assert share < 0.25


def _share_after_reversals(run: PumaRun, width: float = 0.5) -> float:
    """Share of the squared error over 1-8 s that falls within ``width`` after a reversal."""
    window = (run.t >= 1.0 - 1e-9) & (run.t <= 8.0 + 1e-9)
    after = np.zeros_like(window)
    for reversal in (2.0, 4.0, 6.0):  # qd_ref = 0.34 (pi/2) sin(pi t/2) changes sign
        after |= (run.t >= reversal) & (run.t < reversal + width)
    e2 = np.sum(run.e**2, axis=1)
    return float(np.sum(e2[window & after]) / np.sum(e2[window]))


# ---------------------------------------------------------------------------- API


def _make(env_id: str, agent: str, seconds: float = 0.2) -> gym.Env:
    return gym.make(env_id, velocity_sensor=agent != "SMCSPO", episode_seconds=seconds)


def _episode(env: gym.Env, policy: Any, reset_agent: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Actions and (for SMCSPO) estimates of one whole episode, seed 0."""
    obs, _ = env.reset(seed=0)
    if reset_agent:
        policy.reset()
    actions, estimates = [], []
    done = False
    while not done:
        action, _ = policy.predict(obs)
        actions.append(action)
        if isinstance(policy, SMCSPO):
            est = policy.estimate
            estimates.append(
                np.concatenate([est.q_hat, est.qd_hat, est.perturbation_hat, est.s_hat])
            )
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    return np.asarray(actions), np.asarray(estimates)


@pytest.mark.parametrize("env_id", ["SCARA-v0", "PUMA560-v0"])
@pytest.mark.parametrize("agent", list(AGENTS))
def test_reset_makes_two_episodes_identical(env_id: str, agent: str) -> None:
    env = _make(env_id, agent)
    try:
        policy = AGENTS[agent].from_env(env)
        a1, e1 = _episode(env, policy)
        a2, e2 = _episode(env, policy)
        np.testing.assert_array_equal(a1, a2)
        np.testing.assert_array_equal(e1, e2)
        if agent == "SMCSPO":
            # Without reset the observer carries the last episode's state: the check has teeth.
            a3, _ = _episode(env, policy, reset_agent=False)
            assert not np.array_equal(a1, a3)
    finally:
        env.close()


def test_predict_before_reset_self_resets_and_initial_estimate() -> None:
    """The first predict initialises: q_hat = measured q, zero velocity and Psi estimates."""
    env = _make("SCARA-v0", "SMCSPO")
    try:
        obs, _ = env.reset(seed=0)
        fresh = SMCSPO.from_env(env)
        a_fresh, _ = fresh.predict(obs)
        est = fresh.estimate
        np.testing.assert_array_equal(est.q_hat, obs[:2])
        np.testing.assert_array_equal(est.qd_hat, 0.0)
        np.testing.assert_array_equal(est.perturbation_hat, 0.0)
        reset = SMCSPO.from_env(env)
        reset.reset()
        a_reset, _ = reset.predict(obs)
        np.testing.assert_array_equal(a_fresh, a_reset)
    finally:
        env.close()


def test_episode_start_resets() -> None:
    env = _make("SCARA-v0", "SMCSPO")
    try:
        policy = SMCSPO.from_env(env)
        obs0, _ = env.reset(seed=0)
        first, _ = policy.predict(obs0)
        obs = obs0
        for _ in range(50):
            action, _ = policy.predict(obs, episode_start=np.array([False]))
            obs, *_ = env.step(action)
        not_reset, _ = policy.predict(obs0, episode_start=np.array([False]))
        assert not np.array_equal(not_reset, first)
        again, _ = policy.predict(obs0, episode_start=np.array([True]))
        np.testing.assert_array_equal(again, first)
    finally:
        env.close()


@pytest.mark.parametrize("agent", list(AGENTS))
def test_batch_of_one(agent: str) -> None:
    env = _make("PUMA560-v0", agent)
    try:
        single, batched = AGENTS[agent].from_env(env), AGENTS[agent].from_env(env)
        obs, _ = env.reset(seed=0)
        for _ in range(5):
            a, state = single.predict(obs)
            b, state_b = batched.predict(obs[None, :], state=None, episode_start=None)
            assert a.shape == (3,) and b.shape == (1, 3)
            assert state is None and state_b is None
            np.testing.assert_array_equal(b[0], a)
            obs, *_ = env.step(a)
        with pytest.raises(ValueError, match="batch"):
            single.predict(np.stack([obs, obs]))
    finally:
        env.close()


def test_estimate_fields_and_sliding_function() -> None:
    """estimate: arrays of shape (n,); s_hat is eq. (31) with the errata's e^' (along the SPO)."""
    env = _make("SCARA-v0", "SMCSPO")
    try:
        policy = SMCSPO.from_env(env)
        obs, _ = env.reset(seed=0)
        for _ in range(30):
            action, _ = policy.predict(obs)
            obs_used = obs
            obs, *_ = env.step(action)
        est = policy.estimate
        for name in ("q_hat", "qd_hat", "perturbation_hat", "s_hat"):
            value = getattr(est, name)
            assert isinstance(value, np.ndarray) and value.shape == (2,), name
            np.testing.assert_array_equal(est[name], value)
        g = policy.gains
        q, q_ref, qd_ref = obs_used[:2], obs_used[2:4], obs_used[4:6]
        sat = np.clip((est.q_hat - q) / g.eps_o, -1.0, 1.0)
        s_hat = (est.qd_hat - g.k1 * sat - qd_ref) + g.c * (est.q_hat - q_ref)
        np.testing.assert_allclose(est.s_hat, s_hat, rtol=1e-12, atol=1e-15)
        # Copies: editing the estimate does not touch the agent.
        est.qd_hat[:] = 1e6
        assert np.all(policy.estimate.qd_hat != 1e6)
    finally:
        env.close()


def test_public_gains_follow_table1() -> None:
    """agent.lambda_d and agent.gains: SMCSPO = design(), SMC K/eps = c = 50, CTM 2500 / 100."""
    env = gym.make("PUMA560-v0", velocity_sensor=True)
    try:
        smcspo, smc, ctm = SMCSPO.from_env(env), SMC.from_env(env), CTM.from_env(env)
    finally:
        env.close()
    paper = PAPER_GAINS["PUMA560"]
    expected = design(paper["lambda_d"], paper["robust_gain"])
    for name in ("lambda_d", "k1", "k2", "eps_o", "alpha3", "K", "eps_c", "c"):
        np.testing.assert_allclose(getattr(smcspo.gains, name), getattr(expected, name), rtol=0)
    for agent in (smcspo, smc, ctm):
        np.testing.assert_array_equal(agent.lambda_d, [50.0, 50.0, 50.0])
    np.testing.assert_allclose(smc.gains["K"], paper["robust_gain"], rtol=0)
    np.testing.assert_allclose(smc.gains["K"] / smc.gains["eps"], 50.0, rtol=1e-14)
    np.testing.assert_allclose(smc.gains["c"], 50.0, rtol=0)
    np.testing.assert_allclose(ctm.gains["Kp"], 2500.0, rtol=0)
    np.testing.assert_allclose(ctm.gains["Kv"], 100.0, rtol=0)


@pytest.mark.parametrize("cls", [SMC, CTM])
@pytest.mark.parametrize("env_id", ["SCARA-v0", "PUMA560-v0"])
def test_smc_ctm_refuse_position_only_env(cls: type, env_id: str) -> None:
    env = gym.make(env_id)
    try:
        with pytest.raises(ValueError, match=r"velocity_sensor=True"):
            cls.from_env(env)
        # The same message when built directly and fed a position-only observation.
        agent = cls(env.unwrapped.nominal_model, env.unwrapped.dt)
        obs, _ = env.reset(seed=0)
        with pytest.raises(ValueError, match=r"velocity_sensor=True"):
            agent.predict(obs)
    finally:
        env.close()


@pytest.mark.parametrize("agent", list(AGENTS))
def test_wrong_observation_size_raises(agent: str) -> None:
    env = _make("SCARA-v0", agent)
    try:
        policy = AGENTS[agent].from_env(env)
        obs, _ = env.reset(seed=0)
        for bad in (obs[:-1], np.concatenate([obs, [0.0]]), np.zeros(3)):
            with pytest.raises(ValueError, match="observation"):
                policy.predict(bad)
        with pytest.raises(ValueError):
            policy.predict(np.full_like(obs, math.nan))
    finally:
        env.close()
