"""The observer protocol of agents.observers and the control laws on any observer.

The linear observers are checked against their own analytic transfer functions
(:mod:`agents.observers.analysis`) in the way ``tests/controllers/test_observers.py`` checks the
SPO against eq. (45): one SMCSPO closed-loop run on SCARA-v0 is recorded (the measured
positions, the applied torques and the true ``Psi`` of ``info["perturbation"]``), each observer
is driven by that ``(q_meas, u)`` stream, and its ``Psi~`` and ``x2~`` are compared with the
analytic transfer function fed with the recorded ``Psi`` (a zero-order hold, as ``info``
averages over the step).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import pytest
import scipy.signal
from stable_baselines3.common.vec_env import DummyVecEnv

import smcspo_gym  # noqa: F401  (registers the envs)
from agents import CTM, SMC, SMCSPO, observers
from agents.observers import analysis
from agents.observers.linear import kalman_unit_gains

SETTLE = 0.2  # s: the transient excluded, as in tests/controllers/test_observers.py
TF_TOLERANCE = 0.02  # the 2 % relative RMS


@dataclass(frozen=True)
class Stream:
    """A recorded closed-loop run: ``q_meas[k]`` at ``t[k]`` (k = 0..N), ``u``/``psi`` over
    ``[t_k, t_k+1]`` (k = 0..N-1), the true velocity ``qd[k]``."""

    model: object
    dt: float
    lambda_d: np.ndarray
    t: np.ndarray
    q_meas: np.ndarray
    u: np.ndarray
    psi: np.ndarray
    qd: np.ndarray


def record(env_id: str, seconds: float | None = None, **env_kwargs: object) -> Stream:
    """One SMCSPO closed-loop episode, seed 0."""
    kwargs = dict(env_kwargs)
    if seconds is not None:
        kwargs["episode_seconds"] = seconds
    env = gym.make(env_id, **kwargs)
    try:
        agent = SMCSPO.from_env(env)
        obs, info = env.reset(seed=0)
        n = agent.n
        q, u, psi, qd, t = [obs[:n].copy()], [], [], [info["qd"].copy()], [info["time"]]
        done = False
        while not done:
            action, _ = agent.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            assert not terminated, info.get("failure")
            q.append(obs[:n].copy())
            u.append(info["torque"].copy())
            psi.append(info["perturbation"].copy())
            qd.append(info["qd"].copy())
            t.append(info["time"])
            done = truncated
        base = env.unwrapped
        return Stream(
            base.nominal_model,
            float(base.dt),
            agent.lambda_d.copy(),
            *(np.asarray(a) for a in (t, q, u, psi, qd)),
        )
    finally:
        env.close()


def drive(ob: observers.Observer, s: Stream) -> tuple[np.ndarray, np.ndarray]:
    """``Psi^`` and ``qd^`` at ``t[0..N-1]`` of an observer driven by the stream."""
    est = ob.reset(s.q_meas[0])
    psi_hat, qd_hat = [est.perturbation_hat], [est.qd_hat]
    for k in range(len(s.u)):
        est = ob.update(s.q_meas[k + 1], s.u[k])
        psi_hat.append(est.perturbation_hat)
        qd_hat.append(est.qd_hat)
    n = len(s.u)
    return np.asarray(psi_hat)[:n], np.asarray(qd_hat)[:n]


def rel_rms(measured: np.ndarray, predicted: np.ndarray) -> float:
    """RMS of the mismatch relative to the RMS of the prediction."""
    return float(np.sqrt(np.mean((measured - predicted) ** 2)) / np.sqrt(np.mean(predicted**2)))


@pytest.fixture(scope="module")
def scara() -> Stream:
    return record("SCARA-v0", seconds=4.0)


@pytest.fixture(scope="module")
def puma_1000() -> Stream:
    return record("PUMA560-v0", seconds=2.0, encoder_counts=1000)


@dataclass(frozen=True)
class _UnitInertia:
    """One joint with ``I = 1`` (torque = acceleration), no robot name (no paper defaults)."""

    n_joints: int = field(default=1)

    def inertia(self, q: np.ndarray) -> np.ndarray:
        return np.eye(1)


#: Options the observers need on a model without paper defaults (|Psi| bound 100 rad/s^2).
UNIT_OPTIONS: dict[str, dict[str, float]] = {
    "so": {"robust_gain": 100.0},
    "spo": {"robust_gain": 100.0},
    "hgo": {"psi_max": 100.0},
    "levant": {"psi_bound": 100.0},
}


# ---------------------------------------------------------------------------- the protocol


@pytest.mark.parametrize("name", observers.NAMES)
def test_every_observer_follows_the_protocol_and_reads_only_position_and_torque(
    name: str, scara: Stream
) -> None:
    """make/reset/update give per-joint arrays; ``update`` takes ``(q_meas, u)`` only."""
    assert set(observers.NAMES) >= {"so", "spo", "eso", "dob", "tde", "hgo", "levant", "kalman"}
    ob = observers.make(name, scara.model, scara.dt, scara.lambda_d)
    assert ob.name == name
    assert list(inspect.signature(ob.update).parameters) == ["q_meas", "u"]
    assert list(inspect.signature(ob.reset).parameters) == ["q0"]
    est = ob.reset(scara.q_meas[0])
    np.testing.assert_array_equal(est.q_hat, ob.estimate.q_hat)
    for k in range(50):
        est = ob.update(scara.q_meas[k + 1], scara.u[k])
    for arr in (est.q_hat, est.qd_hat, est.perturbation_hat):
        assert isinstance(arr, np.ndarray) and arr.shape == (2,) and np.all(np.isfinite(arr))
    # The position estimate follows the measurement (50 samples in, well within a degree).
    assert np.max(np.abs(est.q_hat - scara.q_meas[50])) < 1e-2
    # Per-joint lambda_d is accepted.
    assert np.array_equal(
        observers.make(name, scara.model, scara.dt, [60.0, 70.0]).lambda_d, [60.0, 70.0]
    )


def test_make_and_update_reject_bad_arguments_with_clear_errors(scara: Stream) -> None:
    m, dt = scara.model, scara.dt
    with pytest.raises(ValueError, match="unknown observer 'luenberger'"):
        observers.make("luenberger", m, dt, 50.0)
    with pytest.raises(TypeError, match="observer name must be a string"):
        observers.make(3, m, dt, 50.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="tuning must be one of"):
        observers.make("eso", m, dt, 50.0, tuning="fast")
    with pytest.raises(ValueError, match="lambda_d must be positive"):
        observers.make("eso", m, dt, -1.0)
    with pytest.raises(ValueError, match="lambda_d must be a number or 2 numbers"):
        observers.make("eso", m, dt, [1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="lambda_d must be a number"):
        observers.make("eso", m, dt, "50")
    with pytest.raises(ValueError, match="dt must be a positive"):
        observers.make("dob", m, 0.0, 50.0)
    with pytest.raises(TypeError, match="takes no option 'robust_gain'"):
        observers.make("eso", m, dt, 50.0, robust_gain=10.0)
    with pytest.raises(TypeError, match="n_joints"):
        observers.make("eso", object(), dt, 50.0)
    with pytest.raises(ValueError, match="no paper robust gain"):
        observers.make("spo", _UnitInertia(), dt, 50.0)
    with pytest.raises(ValueError, match="tuning='bandwidth' is not defined for 'levant'"):
        observers.make("levant", m, dt, 50.0, tuning="bandwidth")
    ob = observers.make("eso", m, dt, 50.0)
    with pytest.raises(RuntimeError, match="reset"):
        ob.update(np.zeros(2), np.zeros(2))
    ob.reset(np.zeros(2))
    with pytest.raises(ValueError, match=r"q_meas must have one value per joint \(shape \(2,\)\)"):
        ob.update(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="u has non-finite"):
        ob.update(np.zeros(2), np.array([0.0, math.nan]))


# ---------------------------------------------------------------------------- transfer functions


@pytest.mark.parametrize("name", observers.LINEAR_NAMES)
def test_linear_observer_on_scara_follows_its_own_transfer_function(
    name: str, scara: Stream
) -> None:
    """Measured ``Psi~`` and ``x2~`` vs the analytic ones fed with the true ``Psi``: within 2 %.

    Measured (rel. RMS after 0.2 s, joint 1 / joint 2), ``Psi~`` | ``x2~``:
    so -- | 0.011 % / 0.003 %; spo and eso 0.041 % / 0.037 % | 0.141 % / 0.053 %;
    dob 0.066 % / 0.051 % | 0.332 % / 0.132 %; kalman 0.294 % / 0.056 % | 0.504 % / 0.080 %.
    """
    ob = observers.make(name, scara.model, scara.dt, scara.lambda_d)
    psi_hat, qd_hat = drive(ob, scara)
    n = len(scara.u)
    t = scara.t[:n]
    mask = t >= SETTLE
    figures = []
    for j in range(2):
        w = float(ob.omega[j])
        psi = scara.psi[:, j]
        _, x2_pred, _ = scipy.signal.lsim(
            analysis.transfer_function(name, w, "x2_tilde"), psi, t, interp=False
        )
        x2 = rel_rms((qd_hat[:, j] - scara.qd[:n, j])[mask], x2_pred[mask])
        if name == "so":
            # The SO has no perturbation estimate: Psi^ = 0, Psi~ = -Psi exactly.
            assert np.all(psi_hat[:, j] == 0.0)
            figures.append(f"x2~ {x2:.3%}")
            assert x2 < TF_TOLERANCE
            continue
        # Psi~ = Psi^ - Psi with Psi over the period that just ended; Psi^/Psi strictly proper.
        _, hat_pred, _ = scipy.signal.lsim(
            analysis.transfer_function(name, w, "psi_hat"), psi, t, interp=False
        )
        psi_now = np.concatenate([[0.0], psi[:-1]])
        tilde = rel_rms((psi_hat[:, j] - psi_now)[mask], (hat_pred - psi_now)[mask])
        figures.append(f"Psi~ {tilde:.3%}, x2~ {x2:.3%}")
        assert tilde < TF_TOLERANCE, (j, tilde)
        assert x2 < TF_TOLERANCE, (j, x2)
    print(f"\n{name}: " + "; ".join(figures))


@pytest.mark.parametrize("name", observers.LINEAR_NAMES + ("hgo",))
def test_analytic_transfer_function_is_the_observers_own_state_space(name: str) -> None:
    """``Psi^/Psi`` and ``x2~/Psi`` of analysis equal those of the observer's matrices (A, B, C).

    With ``v = 0`` the plant is ``y = Psi/s^2``, so ``Psi^/Psi = (c (sI - A)^-1 b_y + d)/s^2`` and
    ``x2~/Psi = (qd^ - s y)/Psi``.
    """
    model = _UnitInertia()
    ob = observers.make(name, model, 1e-3, 40.0, **UNIT_OPTIONS.get(name, {}))
    if name in ("so", "spo"):
        g = ob.gains
        a1, b1 = g.k1[0] / g.eps_o[0], g.k2[0] / g.eps_o[0]
        if name == "so":
            a = np.array([[-a1, 1.0], [-b1, 0.0]])
            b_y, c_psi, c_v = np.array([a1, b1]), np.zeros(2), np.array([0.0, 1.0])
        else:
            al = g.alpha3[0]
            a = np.array([[-a1, 1.0, 0.0], [-b1, al * al, -al], [0.0, al**3, -al * al]])
            b_y = np.array([a1, b1, 0.0])
            c_psi, c_v = np.array([0.0, al * al, -al]), np.array([0.0, 1.0, 0.0])
        d_psi, d_v = 0.0, 0.0
    else:
        a, b, c_psi, d_psi = ob.continuous(0)
        b_y = b[:, 0]
        c_v, d_v = np.eye(len(a))[1], 0.0
        if name == "dob":  # qd^ = z2 + 2w (y - z1)
            c_v, d_v = np.array([-2.0 * 40.0, 1.0]), 2.0 * 40.0
    for w in (3.0, 20.0, 40.0, 150.0):
        s = 1j * w
        resolvent = np.linalg.solve(s * np.eye(len(a)) - a, b_y)
        hat = (c_psi @ resolvent + d_psi) / s**2
        x2 = (c_v @ resolvent + d_v) / s**2 - 1.0 / s
        np.testing.assert_allclose(
            analysis.frequency_response(name, 40.0, [w])[0], hat, rtol=1e-12, atol=1e-15
        )
        np.testing.assert_allclose(
            analysis.frequency_response(name, 40.0, [w], "x2_tilde")[0], x2, rtol=1e-12
        )


def test_bandwidths_and_the_bandwidth_tuning_rule() -> None:
    """-3 dB of ``Psi^/Psi``: ESO/SPO ``sqrt(2^(1/3) - 1) w``, DOB ``sqrt(sqrt 2 - 1) w``,
    Kalman ``w``; ``tuning="bandwidth"`` makes every one the ESO's at ``lambda_d``."""
    lam, dt = 50.0, 1.0 / 600.0
    eso = analysis.bandwidth_3db("eso", lam)
    assert eso == pytest.approx(lam * math.sqrt(2.0 ** (1 / 3) - 1.0), rel=1e-9)
    assert analysis.bandwidth_3db("spo", lam) == eso
    assert analysis.bandwidth_3db("dob", lam) == pytest.approx(
        lam * math.sqrt(math.sqrt(2.0) - 1.0), rel=1e-9
    )
    assert analysis.bandwidth_3db("kalman", lam) == pytest.approx(lam, rel=1e-9)
    assert analysis.bandwidth_3db("so", lam) == 0.0
    # The TDE: about its low-pass corner (the delay and sinc^2 cost 0.06 % at 600 Hz).
    assert analysis.bandwidth_3db("tde", lam, dt) == pytest.approx(lam, rel=2e-3)
    np.testing.assert_allclose(kalman_unit_gains(), [2.0, 2.0, 1.0], rtol=1e-9)
    model = _UnitInertia()
    for name in ("eso", "dob", "kalman", "tde", "spo", "hgo"):
        ob = observers.make(name, model, dt, lam, tuning="bandwidth", **UNIT_OPTIONS.get(name, {}))
        bw = analysis.bandwidth_3db(name, float(ob.omega[0]), dt)
        assert bw == pytest.approx(eso, rel=1e-6), name


def test_noise_gain_is_exact_for_the_raw_tde_and_matches_a_simulation_for_the_eso() -> None:
    """Raw TDE: ``sqrt(6)/h^2`` per count exactly. ESO: the impulse-response sum agrees with
    the RMS of a long run on white noise (200 000 samples: 1 % statistical scatter)."""
    model, dt, count = _UnitInertia(), 1.0 / 600.0, 2e-5
    raw = observers.make("tde", model, dt, 50.0, lowpass=False)
    assert analysis.noise_gain(raw, count)[0] == pytest.approx(
        math.sqrt(6.0) / dt**2 * count, rel=1e-12
    )
    eso = observers.make("eso", model, dt, 50.0)
    gain = float(analysis.noise_gain(eso, count)[0])
    rng = np.random.default_rng(1)
    eso.reset(np.zeros(1))
    zero = np.zeros(1)
    out = np.array(
        [
            eso.update(rng.standard_normal(1) * count, zero).perturbation_hat[0]
            for _ in range(200000)
        ]
    )
    assert float(np.sqrt(np.mean(out[1000:] ** 2))) == pytest.approx(gain, rel=0.03)


# ---------------------------------------------------------------------------- SPO vs ESO


def test_spo_and_eso_agree_wherever_the_spo_does_not_saturate(scara: Stream) -> None:
    """Inside its boundary layer the SPO is the ESO at ``w = lambda_d`` (eq. (45) for both).

    On SCARA-v0 the SPO never leaves its boundary layer: the two ``Psi^`` agree to 4.5e-10
    rad/s^2 (RMS of Psi: 11 and 34). On the unit plant with a step in ``Psi`` above the SPO's
    robust gain, the SPO saturates and then differs from the ESO (which has no saturation).
    """
    spo = observers.make("spo", scara.model, scara.dt, scara.lambda_d)
    eso = observers.make("eso", scara.model, scara.dt, scara.lambda_d)
    spo.reset(scara.q_meas[0])
    eso.reset(scara.q_meas[0])
    worst = 0.0
    for k in range(len(scara.u)):
        a = spo.update(scara.q_meas[k + 1], scara.u[k])
        b = eso.update(scara.q_meas[k + 1], scara.u[k])
        assert np.all(np.abs(spo.core.error) <= spo.gains.eps_o)
        worst = max(worst, float(np.max(np.abs(a.perturbation_hat - b.perturbation_hat))))
        np.testing.assert_allclose(a.qd_hat, b.qd_hat, rtol=0, atol=1e-9)
    assert worst < 1e-8 * float(np.sqrt(np.mean(scara.psi**2)))
    # A step of 300 rad/s^2 against k2 = 100: the SPO saturates, the ESO does not.
    psi_hat, sat = _unit_step_run(("spo", "eso"), 300.0)
    assert sat.any()
    first = int(np.argmax(sat))
    np.testing.assert_allclose(psi_hat["spo"][:first], psi_hat["eso"][:first], atol=1e-9)
    diff = float(np.max(np.abs(psi_hat["spo"] - psi_hat["eso"])))
    print(f"\nSCARA: max |Psi^_spo - Psi^_eso| = {worst:.2e}; 300 rad/s^2 step: {diff:.1f}")
    assert diff > 1.0


def _unit_step_run(
    names: tuple[str, ...], step: float, seconds: float = 0.6, dt: float = 1.0 / 600.0
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Observers on ``q'' = Psi`` (``u = 0``) with ``Psi`` stepping to ``step`` at 0.1 s.

    The plant is integrated exactly. Returns each ``Psi^`` per sample and whether the SPO (if
    any) was outside its boundary layer.
    """
    model = _UnitInertia()
    obs = {n: observers.make(n, model, dt, 50.0, **UNIT_OPTIONS.get(n, {})) for n in names}
    x1, x2 = 0.0, 0.0
    for ob in obs.values():
        ob.reset(np.array([x1]))
    out: dict[str, list[float]] = {n: [] for n in names}
    sat = []
    zero = np.zeros(1)
    for k in range(int(round(seconds / dt))):
        p = step if k * dt >= 0.1 else 0.0
        x1, x2 = x1 + x2 * dt + 0.5 * p * dt * dt, x2 + p * dt
        for n, ob in obs.items():
            out[n].append(float(ob.update(np.array([x1]), zero).perturbation_hat[0]))
        spo = obs.get("spo")
        sat.append(bool(spo is not None and abs(spo.core.error[0]) > spo.gains.eps_o[0]))
    return {n: np.array(v) for n, v in out.items()}, np.array(sat)


@pytest.mark.parametrize("name", observers.NAMES)
def test_every_observer_stays_finite_and_converges_on_a_step_in_psi(name: str) -> None:
    """A 30 rad/s^2 step: finite throughout; 0.5 s later every ``Psi^`` is the step (the SO: 0).

    Within 0.1 % for the linear ones; Levant's within 2 % (measured 1.9 %, the bias of its
    interpolation). The HGO's ``Psi^`` is saturated at ``psi_max`` = 100 rad/s^2, above the step.
    """
    psi_hat, _ = _unit_step_run((name,), 30.0)
    est = psi_hat[name]
    assert np.all(np.isfinite(est))
    if name == "so":
        assert np.all(est == 0.0)
    else:
        rel = 0.02 if name == "levant" else 1e-3
        assert est[-1] == pytest.approx(30.0, rel=rel), est[-1]


@pytest.mark.parametrize("name", observers.NAMES)
def test_every_observer_stays_finite_on_a_1000_count_encoder(name: str, puma_1000: Stream) -> None:
    """PUMA560-v0 with ``encoder_counts=1000`` (5x coarser than the paper's): no NaN, and the
    error of ``Psi^`` stays below 3 x RMS(Psi) on every joint (raw noise: TDE ~ 10 rad/s^2)."""
    ob = observers.make(name, puma_1000.model, puma_1000.dt, puma_1000.lambda_d)
    psi_hat, qd_hat = drive(ob, puma_1000)
    assert np.all(np.isfinite(psi_hat)) and np.all(np.isfinite(qd_hat))
    n = len(puma_1000.u)
    mask = puma_1000.t[:n] >= SETTLE
    psi_now = np.concatenate([np.zeros((1, 3)), puma_1000.psi[:-1]])
    err = np.sqrt(np.mean((psi_hat - psi_now)[mask] ** 2, axis=0))
    rms = np.sqrt(np.mean(psi_now[mask] ** 2, axis=0))
    print(f"\n{name} at 1000 counts: RMS(Psi^ - Psi)/RMS(Psi) = {np.round(err / rms, 3)}")
    assert np.all(err < 3.0 * rms)


def test_levant_default_substeps_are_converged() -> None:
    """Levant on a 30 rad/s^2 step: the default 100 substeps agree with 1000 to 0.5 %.

    Measured: 29.425 (100) and 29.361 (1000), 0.22 % apart; both about 2 % below the step,
    the bias of the linear interpolation documented in LevantDifferentiator.
    """
    model = _UnitInertia()
    dt = 1.0 / 600.0
    results = []
    for substeps in (None, 1000):
        kwargs = {} if substeps is None else {"substeps": substeps}
        ob = observers.make("levant", model, dt, 50.0, psi_bound=100.0, **kwargs)
        x1 = x2 = 0.0
        ob.reset(np.zeros(1))
        for k in range(360):
            p = 30.0 if k * dt >= 0.1 else 0.0
            x1, x2 = x1 + x2 * dt + 0.5 * p * dt * dt, x2 + p * dt
            est = ob.update(np.array([x1]), np.zeros(1))
        results.append(float(est.perturbation_hat[0]))
    assert results[0] == pytest.approx(results[1], rel=5e-3)
    assert results[1] == pytest.approx(30.0, rel=0.03)


# ---------------------------------------------------------------------------- laws on observers


def _episode(env: gym.Env, agent: object) -> tuple[np.ndarray, list[np.ndarray], str | None]:
    obs, info = env.reset(seed=0)
    agent.reset()  # type: ignore[attr-defined]
    errors, torques = [], []
    while True:
        action, _ = agent.predict(obs)  # type: ignore[attr-defined]
        torques.append(np.array(action))
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["q"] - info["q_ref"])
        if terminated:
            return np.asarray(errors), torques, info.get("failure")
        if truncated:
            return np.asarray(errors), torques, None


def test_ctm_on_the_eso_completes_the_paper_puma_episode() -> None:
    """ADRC (CTM on the ESO) on PUMA560-v0 (Corke Coulomb friction, position only): no failure.

    Its RMS error equals SMCSPO's to 0.1 %: inside both boundary layers SMCSPO's eq. (37) is
    CTM on the SPO's estimates (the bracket of eq. (37) plus ``c k1/eps_o`` from ``s^`` is
    ``3 lambda^2 - 3 lambda^2 = 0``), and the SPO is the ESO there. Measured RMS errors
    (deg, joints 1-3): ADRC 0.1917, 0.1277, 0.3287; SMCSPO 0.1917, 0.1277, 0.3287.
    """
    env = gym.make("PUMA560-v0")
    try:
        assert env.observation_space.shape == (12,)  # position only
        adrc = CTM.from_env(env, observer="eso")
        err, _, failure = _episode(env, adrc)
        assert failure is None
        assert len(err) == 4800  # the paper's 8 s at 600 Hz
        est = adrc.estimate
        assert est.q_hat.shape == est.qd_hat.shape == est.perturbation_hat.shape == (3,)
        ref, _, failure = _episode(env, SMCSPO.from_env(env))
        assert failure is None
    finally:
        env.close()
    rms, rms_ref = np.sqrt(np.mean(err**2, axis=0)), np.sqrt(np.mean(ref**2, axis=0))
    print(f"\nRMS error (deg): ADRC {np.degrees(rms)}, SMCSPO {np.degrees(rms_ref)}")
    np.testing.assert_allclose(rms, rms_ref, rtol=1e-3)


@pytest.mark.parametrize("law", [SMC, CTM])
@pytest.mark.parametrize("name", observers.NAMES)
def test_laws_on_any_observer_run_position_only_and_ignore_a_tachometer(
    law: type, name: str
) -> None:
    """SMC/CTM on each observer: positions only, the estimate carried, and a tachometer reading
    in the observation changes nothing (the law does not read velocity)."""
    torques = []
    for velocity_sensor in (False, True):
        env = gym.make("SCARA-v0", episode_seconds=0.5, velocity_sensor=velocity_sensor)
        try:
            agent = law.from_env(env, observer=name)
            err, u, failure = _episode(env, agent)
        finally:
            env.close()
        assert failure is None
        est = agent.estimate
        assert est.q_hat.shape == est.qd_hat.shape == est.perturbation_hat.shape == (2,)
        torques.append(np.asarray(u))
    np.testing.assert_array_equal(torques[0], torques[1])


def test_smc_and_ctm_without_an_observer_still_need_the_tachometer() -> None:
    env = gym.make("SCARA-v0")
    try:
        for law in (SMC, CTM):
            with pytest.raises(ValueError, match=r"velocity_sensor=True.*observer='eso'"):
                law.from_env(env)
            assert law.from_env(env, observer="eso").needs_velocity is False
            with pytest.raises(AttributeError, match="no estimate"):
                _ = law.from_env(gym.make("SCARA-v0", velocity_sensor=True)).estimate
            with pytest.raises(ValueError, match="unknown observer"):
                law.from_env(env, observer="nope")
    finally:
        env.close()


@pytest.mark.parametrize("agent_cls", [SMCSPO, SMC, CTM])
def test_from_env_on_a_vector_env_says_one_agent_serves_one_env(agent_cls: type) -> None:
    vec = gym.make_vec("SCARA-v0", num_envs=2, vectorization_mode="sync")
    try:
        with pytest.raises(TypeError, match=r"serves one env.*SyncVectorEnv of 2.*vec\.envs"):
            agent_cls.from_env(vec)
        # The hint works: one agent per sub-env.
        agents = [SMCSPO.from_env(e) for e in vec.envs]
        assert len(agents) == 2
    finally:
        vec.close()
    sb3 = DummyVecEnv([lambda: gym.make("SCARA-v0")])
    try:
        with pytest.raises(TypeError, match=r"serves one env.*DummyVecEnv of 1.*vec\.envs"):
            agent_cls.from_env(sb3)
    finally:
        sb3.close()


def test_tde_follows_its_analytic_frequency_response() -> None:
    """Sinusoidal ``Psi`` on the unit plant: the TDE's sampled response is exactly
    ``e^{-j w h} sinc^2(w h/2)`` times its discrete low-pass, with and without the low-pass."""
    model, dt, amp = _UnitInertia(), 1.0 / 600.0, 20.0
    for lowpass in (True, False):
        for w in (5.0, 50.0, 400.0):
            ob = observers.make("tde", model, dt, 50.0, lowpass=lowpass)
            # q = -(A/w^2) sin(w t), q'' = A sin(w t) = Psi, u = 0: exact samples.
            ob.reset(np.zeros(1))
            n = 1800
            t = np.arange(1, n + 1) * dt
            out = np.array(
                [
                    ob.update(
                        np.array([-amp / w**2 * math.sin(w * tk)]), np.zeros(1)
                    ).perturbation_hat[0]
                    for tk in t
                ]
            )
            m = t >= 1.0  # 50 low-pass time constants
            basis = np.stack([np.sin(w * t[m]), np.cos(w * t[m])], axis=1)
            (a, b), *_ = np.linalg.lstsq(basis, out[m], rcond=None)
            measured = complex(a, b) / amp  # a sin + b cos = Im[(a + j b) e^{j w t}]
            predicted = analysis.frequency_response("tde", 50.0, [w], dt=dt, lowpass=lowpass)[0]
            assert abs(measured - predicted) < 1e-9 * abs(predicted), (lowpass, w)


def test_a_law_takes_an_observer_instance_as_well_as_a_name() -> None:
    """``CTM(observer=make("eso", ...))`` gives the torques of ``observer="eso"``, to the bit."""
    runs = []
    for by_name in (True, False):
        env = gym.make("SCARA-v0", episode_seconds=0.3)
        try:
            base = env.unwrapped
            ob = "eso" if by_name else observers.make("eso", base.nominal_model, base.dt, 66.0)
            agent = CTM.from_env(env, lambda_d=66.0, observer=ob)
            runs.append(np.asarray(_episode(env, agent)[1]))
        finally:
            env.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    env = gym.make("SCARA-v0")
    try:
        with pytest.raises(TypeError, match="reset.*update"):
            CTM.from_env(env, observer=object())
        with pytest.raises(TypeError, match="observer_kwargs is for an observer given by name"):
            CTM.from_env(
                env,
                observer=observers.make("eso", env.unwrapped.nominal_model, 1e-3, 50.0),
                observer_kwargs={"tuning": "bandwidth"},
            )
    finally:
        env.close()


def test_agents_import_neither_smcspo_gym_nor_pybullet_nor_scipy() -> None:
    """agents/ (observers and analysis included) knows nothing of the simulator (a fresh
    interpreter, so the envs imported by this module do not count)."""
    import subprocess
    import sys

    code = (
        "import sys, agents, agents.observers.analysis; "
        "bad = [m for m in ('smcspo_gym', 'pybullet', 'scipy') if m in sys.modules]; "
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_small_solve_matches_numpy_and_refuses_a_singular_inertia() -> None:
    from agents.observers.base import solve_small

    rng = np.random.default_rng(0)
    for n in (1, 2, 3):
        for _ in range(50):
            a = rng.standard_normal((n, n)) + n * np.eye(n)
            b = rng.standard_normal(n)
            np.testing.assert_allclose(
                solve_small(a.tolist(), b.tolist()), np.linalg.solve(a, b), rtol=1e-12, atol=1e-12
            )
    with pytest.raises(ValueError, match="singular"):
        solve_small([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])


def test_analysis_rejects_what_it_cannot_answer() -> None:
    with pytest.raises(ValueError, match="no rational transfer function for 'levant'"):
        analysis.transfer_function("levant", 50.0)
    with pytest.raises(ValueError, match="output must be one of"):
        analysis.transfer_function("eso", 50.0, "q_tilde")
    with pytest.raises(ValueError, match="needs its sampling period dt"):
        analysis.frequency_response("tde", 50.0, [1.0])
    with pytest.raises(ValueError, match="omega"):
        analysis.bandwidth_3db("eso", -1.0)
    with pytest.raises(ValueError, match="not 'levant'"):
        analysis.bandwidth_omega("levant", 50.0)
    ob = observers.make("eso", _UnitInertia(), 1e-3, 50.0)
    with pytest.raises(ValueError, match=r"count \(one encoder count, rad\) must be positive"):
        analysis.noise_gain(ob, 0.0)
    with pytest.raises(ValueError, match=r"^count \(one encoder count, rad\) must be a number"):
        analysis.noise_gain(ob, "abc")  # numpy's "could not convert string to float" before
    with pytest.raises(ValueError, match=rf"^count .* must be a number or {ob.n} numbers"):
        analysis.noise_gain(ob, [1e-3] * (ob.n + 1))
