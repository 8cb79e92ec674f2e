"""The compiled substep loop (``smcspo_gym.sim._substeps``) against the Python reference loop.

``Simulator.step`` runs its physics substeps in C when the extension is built, and in Python
otherwise. The two must make the same PyBullet calls and the same floating-point operations in
the same order: every test here asserts exact equality of the joint states (``==`` on floats,
not a tolerance), over every combination of the torque terms and the branches of the Coulomb
solve (slip, the projected Gauss-Seidel stick/slip solve, the exact at-rest hold).
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym.sim.simulator as sim_module
from agents import SMCSPO
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.sim.simulator import Simulator

MakeSim = Callable[..., Simulator]

needs_extension = pytest.mark.skipif(
    sim_module._substeps is None,
    reason="the compiled extension smcspo_gym.sim._substeps is not built (no C compiler)",
)


def test_the_extension_is_built_and_used_by_default(make_sim: MakeSim) -> None:
    if sim_module._substeps is None:
        pytest.skip("smcspo_gym.sim._substeps is not built: the Python loop is in use")
    assert make_sim("PUMA560", 6000).native is True
    assert make_sim("SCARA", 10000).native is True
    assert make_sim("PUMA560", 6000, native=False).native is False


def test_native_true_without_the_extension_names_the_problem(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sim_module, "_substeps", None)
    make = functools.partial(
        Simulator,
        ROBOTS["PUMA560"],
        physics_hz=6000,
        gravity=True,
        viscous=None,
        coulomb=None,
        armature=None,
        payload_kg=0.0,
    )
    with pytest.raises(RuntimeError, match="smcspo_gym.sim._substeps is not built"):
        make(native=True)
    # native=None falls back to the Python loop, and says so.
    with pytest.warns(RuntimeWarning, match="_substeps .* is not built"):
        sim = make()
    try:
        assert sim.native is False
    finally:
        sim.close()


def test_a_torque_of_the_wrong_length_is_refused(make_sim: MakeSim) -> None:
    for native in (None, False):
        sim = make_sim("PUMA560", 6000, native=native)
        sim.reset(np.zeros(3), np.zeros(3))
        with pytest.raises(ValueError, match="3 joint torques"):
            sim.step([1.0, 2.0], 10)


def _torque_sequence(robot: str, rng: np.random.Generator, steps: int) -> list[list[float]]:
    """Torques that visit every friction branch: rest, holds, breakaway, slip, reversals."""
    spec = ROBOTS[robot]
    n = spec.n_joints
    level = np.abs(spec.coulomb).max(axis=1) if np.any(spec.coulomb) else np.full(n, 3.0)
    gravity_hold = np.array([0.0, 60.0, 10.0]) if robot == "PUMA560" else np.zeros(n)
    out = []
    for k in range(steps):
        phase = k // (steps // 5)
        if phase == 0:
            tau = np.zeros(n)  # at rest (gravity off) or falling (gravity on)
        elif phase == 1:
            tau = gravity_hold + 0.5 * level * rng.uniform(-1, 1, n)  # below breakaway
        elif phase == 2:
            tau = gravity_hold + 2.0 * level * np.sin(0.2 * k + np.arange(n))  # reversals
        elif phase == 3:
            tau = gravity_hold + level * rng.uniform(-1.5, 1.5, n)  # near breakaway
        else:
            tau = gravity_hold + 4.0 * level * rng.uniform(-1, 1, n)  # slip
        out.append([float(x) for x in tau])
    return out


def _run(sim: Simulator, q0: np.ndarray, qd0: np.ndarray, torques: list[list[float]], n: int):
    sim.reset(q0, qd0)
    states = []
    for tau in torques:
        states.append(sim.step(tau, n))
    return states, sim.friction_torque


@needs_extension
@pytest.mark.parametrize(
    ("gravity", "viscous", "coulomb", "armature"),
    list(itertools.product([False, True], repeat=4)),
)
def test_puma_native_loop_is_bit_identical_to_the_python_loop(
    make_sim: MakeSim, gravity: bool, viscous: bool, coulomb: bool, armature: bool
) -> None:
    options: dict[str, Any] = dict(
        gravity=gravity, viscous=viscous, coulomb=coulomb, armature=armature
    )
    native = make_sim("PUMA560", 6000, native=True, **options)
    python = make_sim("PUMA560", 6000, native=False, **options)
    torques = _torque_sequence("PUMA560", np.random.default_rng(7), 250)
    q0 = np.array([0.1, 0.3, -0.2])
    a, friction_a = _run(native, q0, np.zeros(3), torques, 10)
    b, friction_b = _run(python, q0, np.zeros(3), torques, 10)
    assert a == b
    assert friction_a == friction_b
    moved = max(abs(x - y) for x, y in zip(a[-1][0], q0))
    assert moved > 1e-3  # the arm did move: the comparison is not of a still arm


@needs_extension
@pytest.mark.parametrize("coulomb", [False, True])
@pytest.mark.parametrize("substeps", [0, 1, 7])
def test_scara_native_loop_is_bit_identical_with_payload_and_any_substep_count(
    make_sim: MakeSim, coulomb: bool, substeps: int
) -> None:
    levels = np.array([[2.0, -1.5], [1.0, -1.2]]) if coulomb else False
    native = make_sim("SCARA", 10000, viscous=True, coulomb=levels, payload_kg=1.5, native=True)
    python = make_sim("SCARA", 10000, viscous=True, coulomb=levels, payload_kg=1.5, native=False)
    torques = _torque_sequence("SCARA", np.random.default_rng(3), 200)
    q0, qd0 = np.array([0.2, -0.4]), np.array([0.5, 0.0])
    a, friction_a = _run(native, q0, qd0, torques, substeps)
    b, friction_b = _run(python, q0, qd0, torques, substeps)
    assert a == b
    assert friction_a == friction_b


def _closed_loop(env_id: str, steps: int, **options: Any) -> list[Any]:
    env = gym.make(env_id, **options)
    try:
        agent = SMCSPO.from_env(env)
        obs, _ = env.reset(seed=11)
        out = []
        for _ in range(steps):
            action, _ = agent.predict(obs)
            obs, reward, terminated, truncated, info = env.step(action)
            out.append((obs.tolist(), reward, info["q"].tolist(), info["perturbation"].tolist()))
            assert not (terminated or truncated)
        return out
    finally:
        env.close()


@needs_extension
@pytest.mark.filterwarnings("ignore:smcspo_gym.sim._substeps:RuntimeWarning")
@pytest.mark.parametrize(
    ("env_id", "options"),
    [
        ("PUMA560-v0", {}),
        ("PUMA560-v0", {"payload_kg": 2.0, "initial_offset": 0.02}),
        ("SCARA-v0", {"coulomb_friction": 2.0}),
    ],
)
def test_env_closed_loop_is_bit_identical_without_the_extension(
    monkeypatch: pytest.MonkeyPatch, env_id: str, options: dict[str, Any]
) -> None:
    native = _closed_loop(env_id, 600, **options)
    monkeypatch.setattr(sim_module, "_substeps", None)
    python = _closed_loop(env_id, 600, **options)
    assert native == python
