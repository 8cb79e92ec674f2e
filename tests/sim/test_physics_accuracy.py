"""How accurate the physics step is, as a function of the physics rate (run with -s for tables).

Each test runs a 1 s open-loop, constant-torque rollout from a non-trivial state at several
physics rates and compares the position with the DOP853 reference (toolbox PUMA, eq. (51)
SCARA). The error is the largest |q_sim - q_ref| over the 101 samples of the run, all joints.

Tolerance at the default rates: 0.1 % of the largest joint travel of the run. This is an
accuracy budget set a priori, not fitted: it keeps the integration error two orders of magnitude
below the model uncertainties the paper's controllers are designed for (the nominal PUMA model
is off by up to 3x on joint 3, as it leaves out the rotor inertia), so it cannot masquerade as
controller performance. The error must also fall at first order with the rate (PyBullet's
semi-implicit Euler): log-log slope within 0.1 of -1, and each ratio within 10 % of the rate ratio.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from smcspo_gym.envs.robots import PUMA560, SCARA
from smcspo_gym.sim.simulator import Simulator

T_EVAL = np.linspace(0.0, 1.0, 101)
BUDGET = 1e-3  # of the largest joint travel


def _table(
    name: str, rates: tuple[float, ...], errors: list[float], default: float, travel: float
) -> str:
    lines = [f"{name}: 1 s open-loop position error vs DOP853 (max over run and joints)"]
    lines.append(f"  {'physics Hz':>10}  {'max |dq| (rad)':>15}  {'error x rate':>12}")
    for hz, err in zip(rates, errors):
        mark = "  <- default" if hz == default else ""
        lines.append(f"  {hz:>10.0f}  {err:>15.3e}  {err * hz:>12.4f}{mark}")
    lines.append(f"  travel {travel:.4f} rad, budget {BUDGET * travel:.3e} rad")
    return "\n".join(lines)


def _check_first_order(rates: tuple[float, ...], errors: list[float]) -> None:
    slope = np.polyfit(np.log(rates), np.log(errors), 1)[0]
    assert -1.1 <= slope <= -0.9, slope
    for (r1, e1), (r2, e2) in zip(zip(rates, errors), zip(rates[1:], errors[1:])):
        assert 0.9 <= (e1 / e2) / (r2 / r1) <= 1.1, (r1, r2, e1, e2)


def test_puma_accuracy_vs_physics_rate(
    make_sim: Callable[..., Simulator],
    puma_toolbox: Callable[..., Any],
    puma_reference: Callable[..., tuple[np.ndarray, np.ndarray]],
    rollout: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """PUMA, gravity + armature + viscous friction, moderate torques near gravity compensation."""
    q0, qd0 = np.array([0.3, 0.5, -1.0]), np.array([0.4, -0.3, 0.5])
    rigid = puma_toolbox(gravity=True, viscous=False, coulomb=False, armature=False)
    tau = rigid.gravload(np.concatenate([q0, np.zeros(3)]))[:3] + np.array([3.0, -2.0, -0.5])
    effects = dict(gravity=True, viscous=True, coulomb=False, armature=True)
    q_ref, _ = puma_reference(q0, qd0, tau, T_EVAL, **effects)
    travel = float(np.max(np.abs(q_ref - q0)))
    rates = (1200.0, 3000.0, 6000.0, 12000.0)
    errors = []
    for hz in rates:
        q, _ = rollout(make_sim("PUMA560", hz, **effects), q0, qd0, tau, T_EVAL, hz)
        errors.append(float(np.max(np.abs(q - q_ref))))
    print("\n" + _table("PUMA560", rates, errors, PUMA560.physics_hz, travel))
    _check_first_order(rates, errors)
    assert PUMA560.physics_hz == 6000.0
    assert errors[rates.index(PUMA560.physics_hz)] <= BUDGET * travel


def test_scara_accuracy_vs_physics_rate(
    make_sim: Callable[..., Simulator],
    scara_reference: Callable[..., tuple[np.ndarray, np.ndarray]],
    rollout: Callable[..., tuple[np.ndarray, np.ndarray]],
) -> None:
    """SCARA, viscous friction 5.5 N*m*s, from a moving start."""
    q0, qd0, tau = np.array([0.3, 1.1]), np.array([0.5, -0.7]), np.array([2.0, -0.8])
    q_ref, _ = scara_reference(q0, qd0, tau, T_EVAL, viscous=5.5)
    travel = float(np.max(np.abs(q_ref - q0)))
    rates = (2000.0, 5000.0, 10000.0, 20000.0)
    errors = []
    for hz in rates:
        q, _ = rollout(make_sim("SCARA", hz, gravity=True, viscous=True), q0, qd0, tau, T_EVAL, hz)
        errors.append(float(np.max(np.abs(q - q_ref))))
    print("\n" + _table("SCARA", rates, errors, SCARA.physics_hz, travel))
    _check_first_order(rates, errors)
    assert SCARA.physics_hz == 10000.0
    assert errors[rates.index(SCARA.physics_hz)] <= BUDGET * travel


@pytest.mark.parametrize("env_id", ["SCARA-v0", "PUMA560-v0"])
def test_env_defaults_use_the_measured_rates(env_id: str) -> None:
    import gymnasium as gym

    env = gym.make(env_id)
    try:
        spec = PUMA560 if env_id == "PUMA560-v0" else SCARA
        assert env.unwrapped.physics_hz == spec.physics_hz
        assert env.unwrapped.n_substeps == round(spec.physics_hz / spec.control_hz)
    finally:
        env.close()
