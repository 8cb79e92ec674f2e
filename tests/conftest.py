"""Shared fixtures: env/simulator factories that always close, and the independent references.

The references are what the simulation is tested against:

- PUMA 560: roboticstoolbox-python's ``Puma560`` (Corke/Armstrong-Helouvry), wrist locked at 0,
  integrated by scipy's DOP853 (``puma_reference``).
- SCARA: the paper's eq. (51) written out here as docs/paper.md reads it, with the physically
  consistent Coriolis terms, integrated by DOP853 (``scara_reference``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import smcspo_gym  # noqa: F401  (registers the ids)
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.sim.simulator import Simulator

#: DOP853 settings of every reference integration (the brief's; ~1e-10 relative accuracy).
ODE_OPTIONS: dict[str, Any] = dict(method="DOP853", rtol=1e-10, atol=1e-12)


@pytest.fixture
def make_env() -> Iterator[Callable[..., gym.Env]]:
    """``make_env(env_id, **kwargs)``: ``gym.make`` whose envs are closed at teardown."""
    envs: list[gym.Env] = []

    def _make(env_id: str, **kwargs: Any) -> gym.Env:
        env = gym.make(env_id, **kwargs)
        envs.append(env)
        return env

    yield _make
    for env in envs:
        env.close()


@pytest.fixture
def make_sim() -> Iterator[Callable[..., Simulator]]:
    """``make_sim(robot, physics_hz, gravity=, viscous=, coulomb=, armature=, payload_kg=, ...)``.

    Booleans select the spec's own drive data (``True``) or none (``False``); the simulators are
    closed at teardown.
    """
    sims: list[Simulator] = []

    def _make(
        robot: str,
        physics_hz: float,
        *,
        gravity: bool = False,
        viscous: bool = False,
        coulomb: bool | np.ndarray = False,
        armature: bool = False,
        payload_kg: float = 0.0,
        native: bool | None = None,
    ) -> Simulator:
        spec = ROBOTS[robot]
        if isinstance(coulomb, np.ndarray):
            levels: np.ndarray | None = coulomb
        else:
            levels = spec.coulomb if coulomb else None
        sim = Simulator(
            spec,
            physics_hz=physics_hz,
            gravity=gravity,
            viscous=spec.viscous if viscous else None,
            coulomb=levels,
            armature=spec.reflected_inertia if armature else None,
            payload_kg=payload_kg,
            native=native,
        )
        sims.append(sim)
        return sim

    yield _make
    for sim in sims:
        sim.close()


def toolbox_puma(*, gravity: bool, viscous: bool, coulomb: bool, armature: bool) -> Any:
    """A fresh toolbox ``Puma560`` with exactly the selected effects switched on."""
    import roboticstoolbox as rtb

    robot = rtb.models.DH.Puma560().nofriction(coulomb=not coulomb, viscous=not viscous)
    if not armature:
        for link in robot.links:
            link.Jm = 0.0
    if not gravity:
        robot.gravity = [0.0, 0.0, 0.0]
    return robot


def _puma_reference(
    q0: np.ndarray,
    qd0: np.ndarray,
    tau: np.ndarray,
    t_eval: np.ndarray,
    *,
    gravity: bool,
    viscous: bool,
    coulomb: bool,
    armature: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Toolbox forward dynamics of joints 1-3, wrist locked at 0, under a constant torque.

    ``qdd = M33^-1 (tau - h3)``, ``M33 = inertia([q, 0, 0, 0])[:3, :3]`` (with ``Jm G^2`` when
    ``armature``), ``h3 = rne([q, 0, 0, 0], [qd, 0, 0, 0], 0)[:3]`` (gravity and friction as
    selected). Returns ``(q, qd)`` at ``t_eval``, each of shape ``(len(t_eval), 3)``.
    """
    robot = toolbox_puma(gravity=gravity, viscous=viscous, coulomb=coulomb, armature=armature)
    wrist = np.zeros(3)
    zero6 = np.zeros(6)

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        q6 = np.concatenate([y[:3], wrist])
        qd6 = np.concatenate([y[3:], wrist])
        m33 = robot.inertia(q6)[:3, :3]
        h3 = robot.rne(q6, qd6, zero6)[:3]
        return np.concatenate([y[3:], np.linalg.solve(m33, tau - h3)])

    sol = solve_ivp(
        rhs, (0.0, float(t_eval[-1])), np.concatenate([q0, qd0]), t_eval=t_eval, **ODE_OPTIONS
    )
    assert sol.success, sol.message
    return sol.y[:3].T, sol.y[3:].T


@pytest.fixture(scope="session")
def puma_toolbox() -> Callable[..., Any]:
    """``puma_toolbox(gravity=, viscous=, coulomb=, armature=)``: see ``toolbox_puma``."""
    pytest.importorskip("roboticstoolbox")
    return toolbox_puma


@pytest.fixture(scope="session")
def puma_reference() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The toolbox PUMA reference rollout (see ``_puma_reference``)."""
    return _puma_reference


def scara_eq51(q: np.ndarray) -> np.ndarray:
    """Eq. (51)'s inertia matrix, as docs/paper.md reads it (slender rods, l = 0.3, m = 5)."""
    l1, l2, lg1, lg2, m1, m2 = 0.3, 0.3, 0.15, 0.15, 5.0, 5.0
    i1, i2 = m1 * l1**2 / 12.0, m2 * l2**2 / 12.0
    c2 = math.cos(q[1])
    i11 = i1 + i2 + m1 * lg1**2 + m2 * (l1**2 + lg2**2 + 2.0 * l1 * lg2 * c2)
    i12 = i2 + m2 * lg2**2 + m2 * l1 * lg2 * c2
    i22 = i2 + m2 * lg2**2
    return np.array([[i11, i12], [i12, i22]])


def scara_bias(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """The physically consistent velocity terms of eq. (51) as a bias torque (docs/paper.md).

    ``h = m2 l1 lg2 sin q2``; joint 1 ``-h (2 qd1 qd2 + qd2^2)``, joint 2 ``+h qd1^2``.
    """
    h = 5.0 * 0.3 * 0.15 * math.sin(q[1])
    return np.array([-h * (2.0 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])


def _scara_reference(
    q0: np.ndarray, qd0: np.ndarray, tau: np.ndarray, t_eval: np.ndarray, *, viscous: float
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (51) with viscous friction ``viscous`` N*m*s on both joints, constant torque."""

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        q, qd = y[:2], y[2:]
        qdd = np.linalg.solve(scara_eq51(q), tau - viscous * qd - scara_bias(q, qd))
        return np.concatenate([qd, qdd])

    sol = solve_ivp(
        rhs, (0.0, float(t_eval[-1])), np.concatenate([q0, qd0]), t_eval=t_eval, **ODE_OPTIONS
    )
    assert sol.success, sol.message
    return sol.y[:2].T, sol.y[2:].T


@pytest.fixture(scope="session")
def scara_model() -> tuple[Callable[[np.ndarray], np.ndarray], Callable[..., np.ndarray]]:
    """``(scara_eq51, scara_bias)``: the analytic eq. (51) inertia and bias torque."""
    return scara_eq51, scara_bias


@pytest.fixture(scope="session")
def scara_reference() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The eq. (51) SCARA reference rollout (see ``_scara_reference``)."""
    return _scara_reference


def sim_rollout(
    sim: Simulator,
    q0: np.ndarray,
    qd0: np.ndarray,
    tau: np.ndarray,
    t_eval: np.ndarray,
    physics_hz: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Run ``sim`` from ``(q0, qd0)`` under constant ``tau``; states at ``t_eval`` (from 0)."""
    sim.reset(q0, qd0)
    qs, qds = [], []
    done = 0
    for t in t_eval:
        target = round(float(t) * physics_hz)
        assert abs(target - t * physics_hz) < 1e-6, "t_eval must fall on physics steps"
        if target > done:
            sim.step(tau, target - done)
            done = target
        q, qd = sim.state()
        qs.append(q)
        qds.append(qd)
    return np.array(qs), np.array(qds)


@pytest.fixture(scope="session")
def rollout() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """``sim_rollout`` as a fixture, for the test modules."""
    return sim_rollout


def ci_mode(environ: Mapping[str, str] = os.environ) -> bool:
    """Whether the tests run in CI mode: ``CI`` is ``true``, ``1`` or ``yes`` (any case).

    ``CI=false``, ``CI=0`` or an empty ``CI`` are not CI mode.
    """
    return environ.get("CI", "").strip().lower() in ("true", "1", "yes")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """In CI mode (:func:`ci_mode`) a skipped test fails: CI installs every extra needed."""
    outcome = yield
    report = outcome.get_result()
    if ci_mode() and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = f"skipped in CI, where nothing may be skipped: {report.longrepr}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector: pytest.Collector) -> Iterator[None]:
    """In CI, a module skipped at collection (a missing extra) fails too."""
    outcome = yield
    report = outcome.get_result()
    if ci_mode() and report.skipped:
        report.outcome = "failed"
