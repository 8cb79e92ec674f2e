"""Coulomb levels for the ``smcspo-ff`` baseline, identified from one calibration episode.

``smcspo-ff`` is SMCSPO plus the feedforward ``Tc(sign qd_ref)`` of
:class:`agents.feedforward.FeedforwardSMCSPO`. A classical engineer would identify its levels
from one calibration episode on the paper's reference, using only what the controller sees; so
does :func:`identify_coulomb`. The plant's true levels are not used (they make
``smcspo-ff-oracle``, an upper reference, :func:`feedforward_agent`).

The method: the inverse dynamic identification model, least squares (IDIM-LS, the classical
robot identification of Gautier and Khalil), on data a controller has.

1. One episode of SMCSPO alone (eqs. (21)-(37), encoders only) on the env as given (the
   paper's reference, eq. (57) on the PUMA 560), recording per control step the encoder
   positions it observed and the torques it commanded. :func:`feedforward_agent` calibrates
   on an episode of the default length (8 s) when the env's episodes are shorter: the paper's
   references reverse each joint first at 2 s (``smcspo-eval --set episode_seconds=2`` ran a
   calibration that never saw a reversal, and aborted).
2. Offline, non-causal derivatives of the encoder positions by central differences over
   ``+-span`` samples (default 6, 10 ms at 600 Hz): ``qd~_k = (q_(k+h) - q_(k-h)) / (2 h dt)``,
   ``qdd~_k = (q_(k+h) - 2 q_k + q_(k-h)) / (h dt)^2``.
3. For each joint ``j``, over the samples where it slides (``|qd~_j| > min_speed``, default
   0.05 rad/s: a stuck joint carries static friction, not ``Tc``), the least squares fit of the
   rigid-body equation ``u = M(q) qdd + h(q, qd) + F(qd)`` linearised over the calibration's
   small motion,

       ``u_j = sum_k m_jk qdd~_k + sum_k b_jk qd~_k + sum_k (g_jk q_k + g2_jk q_k^2)
       + c+_j [qd~_j > 0] + c-_j [qd~_j < 0]``.

   The torque identity holds at every instant, through the transients after each velocity
   reversal too (where the arm sticks and the loop rings), because the measured acceleration
   enters the regressors.
4. The jump ``Tc+ - Tc- = c+ - c-`` is identified; the mean ``(c+ + c-)/2`` is not: it is a
   constant torque, which no data of the arm tell apart from the constant part of gravity over
   the motion (joint 2 of the PUMA: ``c+ = 51.8``, ``c- = 30.2`` N*m for the true 13.6 and
   -7.7; a gravity basis of ``sin``/``cos`` terms without a constant makes the fit
   ill-conditioned, condition number ~4e3, and the means wrong by tens of N*m). Nor does it
   matter to the feedforward: a constant torque is a constant perturbation, which the SPO
   cancels exactly (the oracle's levels split symmetrically give 1.02 mrad on the paper
   reference, the asymmetric true ones 1.06). So the levels are ``(J/2, -J/2)``, ``J = max(c+ -
   c-, 0)``, per joint.

Why not the perturbation estimate. Across a reversal the SPO's torque-equivalent ``-I(q) Psi^``
does step by the friction jump (``Psi = x1'' - I^-1 u`` with ``x1''`` continuous once the loop
has recovered, so ``Psi`` steps by ``-I^-1 (Tc- - Tc+)``), but only through the observer's lag
(``Psi^/Psi = lambda^3/(s + lambda)^3`` inside the boundary layer, from eq. (44),
:mod:`agents.observers.analysis`) and the loop's ringing after the stick, and between the
reversals it follows gravity and model error, which a fit on ``sign(qd_ref)`` must then model.
Measured here (PUMA560-v0, Corke friction), a least squares fit over the whole episode of
``-I(q) Psi^`` on ``[sign(qd_ref), 1, cos q, sin q, cos(q2 + q3), sin(q2 + q3)]`` gives jumps of
0.91, 1.13 and 1.09 times the true ones: not the 3x underestimate the issue reports for its
version, but errors of 9-13 %, against 1.3 % for the torque fit above, which needs no model of
the observer.

Measured (PUMA560-v0 default, calibration seed 0; Corke link-side levels ``(Tc+, Tc-)`` =
(24.73, -27.24), (13.58, -7.65), (7.09, -5.64) N*m, jumps 51.97, 21.24, 12.73 N*m): identified
jumps 52.24, 21.52, 12.66 N*m (1.005, 1.013, 0.995 of the true), levels (26.12, -26.12),
(10.76, -10.76), (6.33, -6.33) N*m. Over ``span`` in {3, 6, 12, 24} and ``min_speed`` in {0.02,
0.05, 0.1} rad/s every joint's ratio stays within 0.966-1.059. With ``coulomb_friction=10``
(jumps 20 N*m): 1.023, 1.009, 1.007. On the paper reference (smcspo-eval's window from 1 s),
the RMS error norm is 7.27 mrad for SMCSPO, 1.03 mrad for ``smcspo-ff`` and 1.06 mrad for the
oracle (80 % of the true levels: 2.19 mrad).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from agents import SMCSPO
from agents.feedforward import FeedforwardSMCSPO, check_levels
from smcspo_gym.episodes import run_episode
from smcspo_gym.evaluation.records import FEEDFORWARD_AGENTS

__all__ = [
    "FEEDFORWARD_KINDS",
    "CoulombCalibration",
    "default_length_env",
    "feedforward_agent",
    "fit_coulomb",
    "identify_coulomb",
    "oracle_levels",
]

#: The feedforward agents' names in ``smcspo-eval``: identified levels, and the oracle's.
FEEDFORWARD_KINDS = FEEDFORWARD_AGENTS
#: The calibration episode's reset seed.
CALIBRATION_SEED = 0


@dataclass(frozen=True)
class CoulombCalibration:
    """What :func:`identify_coulomb` found (link side, N*m; arrays per joint).

    Attributes:
        levels: The feedforward's levels, shape (n, 2): ``(J/2, -J/2)`` per joint.
        jump: The identified ``J = Tc+ - Tc-`` per joint (clipped at 0).
        direction_terms: The fit's ``(c+, c-)`` per joint, shape (n, 2): the levels plus a
            constant torque the data cannot separate from gravity (see the module docstring).
        samples: The samples in each joint's fit (where it slides).
        seed: The calibration episode's reset seed.
    """

    levels: np.ndarray
    jump: np.ndarray
    direction_terms: np.ndarray
    samples: np.ndarray
    seed: int


class _Recorder:
    """An agent that passes every call to ``agent`` and keeps what it observed and commanded."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.observations: list[np.ndarray] = []
        self.torques: list[np.ndarray] = []

    @property
    def estimate(self) -> Any:
        return self.agent.estimate

    @property
    def lambda_d(self) -> Any:
        return self.agent.lambda_d

    def reset(self) -> None:
        self.agent.reset()
        self.observations.clear()
        self.torques.clear()

    def predict(self, observation: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, Any]:
        action, state = self.agent.predict(observation, **kwargs)
        self.observations.append(np.array(observation, dtype=float).ravel())
        self.torques.append(np.array(action, dtype=float).ravel())
        return action, state


def fit_coulomb(
    q_measured: np.ndarray,
    torque: np.ndarray,
    dt: float,
    span: int = 6,
    min_speed: float = 0.05,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps 2-3 of the module docstring: the per-joint least squares on encoder data.

    Args:
        q_measured: Encoder positions at the control instants, shape (T, n), rad.
        torque: The torques commanded at the same instants, shape (T, n), N*m.
        dt: Control period, s.
        span: Half-width of the central differences, samples (>= 1).
        min_speed: The speed above which a joint slides, rad/s (> 0).

    Returns:
        ``(jump, direction_terms, samples)``: ``c+ - c-`` per joint (not clipped), ``(c+, c-)``
        per joint, and the samples in each fit.

    Raises:
        ValueError: For mismatched or too short arrays, a bad ``span``, ``dt`` or ``min_speed``,
            non-finite data, or a joint that does not slide in both directions.
    """
    q = np.asarray(q_measured, dtype=float)
    u = np.asarray(torque, dtype=float)
    if q.ndim != 2 or u.shape != q.shape:
        raise ValueError(
            f"q_measured and torque must both have shape (T, n), got {q.shape} and {u.shape}"
        )
    if not (isinstance(span, (int, np.integer)) and span >= 1):
        raise ValueError(f"span must be an integer >= 1 (samples), got {span!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive control period, s, got {dt!r}")
    if not (np.isfinite(min_speed) and min_speed > 0):
        raise ValueError(f"min_speed must be a positive speed, rad/s, got {min_speed!r}")
    if len(q) < 2 * span + 1:
        raise ValueError(f"{len(q)} samples are too few for central differences over +-{span}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(u))):
        raise ValueError("the calibration data hold non-finite values")
    h = int(span)
    mid = slice(h, len(q) - h)
    qc = q[mid]
    qd = (q[2 * h :] - q[: -2 * h]) / (2 * h * dt)
    qdd = (q[2 * h :] - 2.0 * qc + q[: -2 * h]) / (h * dt) ** 2
    uc = u[mid]
    n = q.shape[1]
    jump = np.zeros(n)
    terms = np.zeros((n, 2))
    samples = np.zeros(n, dtype=int)
    for j in range(n):
        pos, neg = qd[:, j] > min_speed, qd[:, j] < -min_speed
        if not (pos.any() and neg.any()):
            raise ValueError(
                f"joint {j} does not slide in both directions (|qd| > {min_speed:g} rad/s) in the "
                "calibration episode: its Coulomb levels cannot be identified; calibrate on a "
                "reference that reverses every joint (the paper's does)"
            )
        ok = pos | neg
        regressors = np.column_stack([qdd[ok], qd[ok], qc[ok], qc[ok] ** 2, pos[ok], neg[ok]])
        coef, *_ = np.linalg.lstsq(regressors, uc[ok, j], rcond=None)
        terms[j] = coef[-2:]
        jump[j] = coef[-2] - coef[-1]
        samples[j] = int(ok.sum())
    return jump, terms, samples


def identify_coulomb(
    env: gym.Env,
    seed: int = CALIBRATION_SEED,
    nominal: str = "paper",
    span: int = 6,
    min_speed: float = 0.05,
) -> CoulombCalibration:
    """Identify the feedforward's Coulomb levels from one SMCSPO episode on ``env``.

    ``env`` should run the reference to calibrate on (the paper's: the env's default). Only the
    encoder positions SMCSPO observes and the torques it commands are used; see the module
    docstring for the method and its measured accuracy.

    Args:
        env: A position-only smcspo-gym env (one, not a vector env).
        seed: The calibration episode's reset seed.
        nominal: The nominal model of the calibration's SMCSPO.
        span: Half-width of the central differences, samples.
        min_speed: The speed above which a joint slides, rad/s.

    Raises:
        ValueError: If the episode ends early, or for the reasons of :func:`fit_coulomb`.
    """
    recorder = _Recorder(SMCSPO.from_env(env, nominal=nominal))
    trace = run_episode(env, recorder, seed)
    if trace.failure is not None:
        raise ValueError(f"the calibration episode ended early: {trace.failure}")
    n = trace.q.shape[1]
    q_measured = np.array(recorder.observations)[:, :n]
    dt = float(env.unwrapped.dt)
    try:
        jump, terms, samples = fit_coulomb(
            q_measured, np.array(recorder.torques), dt, span, min_speed
        )
    except ValueError as exc:
        raise ValueError(
            f"{exc} (in the {len(q_measured) * dt:g} s calibration episode of "
            f"{env.unwrapped.spec_robot.name})"
        ) from None
    j = np.maximum(jump, 0.0)
    return CoulombCalibration(
        levels=np.stack([j / 2.0, -j / 2.0], axis=1),
        jump=j,
        direction_terms=terms,
        samples=samples,
        seed=int(seed),
    )


def oracle_levels(env: gym.Env) -> np.ndarray:
    """The plant's true link-side levels, ``env.unwrapped.coulomb`` (the oracle's; not a rival)."""
    base = env.unwrapped
    return check_levels(base.coulomb, int(base.spec_robot.n_joints))


def default_length_env(env: gym.Env) -> gym.Env | None:
    """A fresh env like ``env`` with episodes of the default length, if ``env``'s are shorter.

    The calibration's episode must hold the reference's reversals (the paper's: at 2 s and
    6 s of 8 s); the evaluated episodes may be shorter. ``None`` when ``env``'s episodes are
    already :data:`~smcspo_gym.envs.options.DEFAULT_EPISODE_SECONDS` or longer (the
    calibration then runs on ``env`` itself, as it always did). The caller closes the env.
    """
    from smcspo_gym.envs.episode import EpisodeTimeLimit
    from smcspo_gym.envs.options import DEFAULT_EPISODE_SECONDS

    base = env.unwrapped
    if base.episode_seconds >= DEFAULT_EPISODE_SECONDS:
        return None
    options = base.options.as_kwargs() | {
        "episode_seconds": DEFAULT_EPISODE_SECONDS,
        "render_mode": None,
    }
    return EpisodeTimeLimit(type(base)(base.spec_robot, **options))


def feedforward_agent(
    kind: str,
    env: gym.Env,
    nominal: str = "paper",
    calibration_env: gym.Env | None = None,
    levels: np.ndarray | None = None,
) -> FeedforwardSMCSPO:
    """``smcspo-ff`` (identified levels) or ``smcspo-ff-oracle`` (the plant's true levels).

    Args:
        kind: One of :data:`FEEDFORWARD_KINDS`.
        env: The env the agent will run on.
        nominal: The nominal model (of the agent and of its calibration).
        calibration_env: Where ``smcspo-ff`` calibrates (default ``env``, or a fresh env like
            it of the default length if ``env``'s episodes are shorter,
            :func:`default_length_env`; the episode is reset with :data:`CALIBRATION_SEED`, so
            the env's later episodes are unchanged).
        levels: ``smcspo-ff``'s levels, already identified (no calibration episode then).

    Raises:
        ValueError: For an unknown kind, or a calibration that fails.
    """
    if kind == "smcspo-ff-oracle":
        chosen = oracle_levels(env)
    elif kind == "smcspo-ff":
        if levels is not None:
            chosen = levels
        else:
            own = None if calibration_env is not None else default_length_env(env)
            try:
                chosen = identify_coulomb(calibration_env or own or env, nominal=nominal).levels
            finally:
                if own is not None:
                    own.close()
    else:
        raise ValueError(f"kind must be one of {FEEDFORWARD_KINDS}, got {kind!r}")
    return FeedforwardSMCSPO.from_env(env, nominal=nominal, levels=chosen)
