"""The compiled substep loop (``smcspo_gym.sim._substeps``) against the Python reference loop.

``Simulator.step`` runs its physics substeps in C when the extension is built, and in Python
otherwise. The two must make the same PyBullet calls and the same floating-point operations in
the same order: every test here asserts exact equality of the joint states (``==`` on floats,
not a tolerance), over every combination of the drive terms and the branches of the Coulomb
solve (slip, the projected Gauss-Seidel stick/slip solve, the exact at-rest hold).

The grid of drive terms is read from ``Simulator``'s signature (gravity, viscous, Coulomb and
sigmoid friction, armature, payload, actuator lag, mass scale), so a new term joins it or fails the
coverage test; each term is checked to change the motion, and each case to move the arm, so no
case compares two still arms.
The fallback test spies on both loops to show which one ran.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import inspect
import itertools
import os
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import smcspo_gym.sim.native as native_module
import smcspo_gym.sim.simulator as sim_module
from agents import SMCSPO, kernel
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
    with pytest.warns(RuntimeWarning, match="_substeps is not built: the physics substeps run"):
        sim = make()
    try:
        assert sim.native is False
    finally:
        sim.close()


_SHADOW_PROBE = """
import sys
import warnings
# A regular (not editable) install: no editable-install finder to map agents._kernel elsewhere.
sys.meta_path = [f for f in sys.meta_path if "editable" not in str(getattr(f, "__module__", ""))]
import smcspo_gym.sim.simulator as s
from smcspo_gym.envs.robots import ROBOTS
print("FROM", s.__file__)
print("NATIVE", s.native_available())
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    for _ in range(2):
        sim = s.Simulator(
            ROBOTS["SCARA"], physics_hz=1000, gravity=False, viscous=None, coulomb=None,
            armature=None, payload_kg=0.0,
        )
        sim.close()
found = [str(w.message) for w in caught if w.category is RuntimeWarning]
print("COUNT", len(found))
print("WARN", " || ".join(found))
"""


@needs_extension
def test_a_source_tree_that_shadows_a_built_copy_says_so_and_how_to_avoid_it(tmp_path) -> None:
    """A script run from a checkout's root after ``pip install .``: the checkout has no ``.so``.

    The copy of the source tree comes first on ``sys.path`` (as a script's folder does); the
    "installed" copy after it has the built extension (the real one, copied).
    """
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    import agents

    src, site = tmp_path / "checkout", tmp_path / "site-packages"
    package = Path(sim_module.__file__).parents[1]
    skip = shutil.ignore_patterns("*.so", "*.pyd", "__pycache__")
    shutil.copytree(package, src / "smcspo_gym", ignore=skip)
    shutil.copytree(Path(agents.__file__).parent, src / "agents", ignore=skip)
    # The assets as a checkout has them: <repo>/assets, wherever the install put them
    # (an editable install: the checkout's; a wheel: the smcspo_gym.assets package).
    assets = Path(sim_module.asset_path("scara.urdf")).parent
    shutil.copytree(assets, src / "assets", ignore=skip)
    (site / "smcspo_gym" / "sim").mkdir(parents=True)
    (site / "agents" / "observers").mkdir(parents=True)
    compiled = [sim_module._substeps, native_module._rigid, kernel.IMPLEMENTATIONS.get("c")]
    compiled += [importlib.import_module(m) for m in ("agents._laws", "agents.observers._steps")]
    for module in compiled:
        if module is not None:  # the real built extensions, copied as an install puts them
            built = Path(module.__file__)
            folder = site / Path(*module.__name__.split(".")[:-1])
            shutil.copy2(built, folder / built.name)

    def probe(*path: Path) -> str:
        env = {"PYTHONPATH": os.pathsep.join(map(str, path)), "PATH": os.environ["PATH"]}
        run = subprocess.run(
            [sys.executable, "-c", _SHADOW_PROBE],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr
        return run.stdout

    out = probe(src, site)
    assert f"FROM {src / 'smcspo_gym'}" in out and "NATIVE False" in out
    assert "COUNT 1" in out  # two simulators, one warning
    warning = out.split("WARN ", 1)[1]
    assert f"imported from {src / 'smcspo_gym'}" in warning
    assert f"shadows the one at {site / 'smcspo_gym'}" in warning
    assert "pip install -e ." in warning and "another folder" in warning
    assert "reinstall" not in warning  # it is built: reinstalling would change nothing
    # Every extension the source tree lacks is named, with the slowdown measured on this arm.
    for name, _, _ in native_module.EXTENSIONS:
        assert name in warning
    assert f"about {native_module.SLOWDOWN['SCARA']:g} times as slowly on SCARA" in warning
    # Counted by extension, not by file: the test's install and the real one both hold copies.
    assert f"which has {len(native_module.EXTENSIONS)} of them built" in warning


def test_without_a_built_copy_anywhere_the_message_says_reinstall(monkeypatch) -> None:
    monkeypatch.setattr(native_module, "shadowed_builds", lambda: [])
    message = sim_module.not_built_message(substeps_built=False)
    assert "not built" in message and "reinstall" in message and "shadows" not in message


def test_the_warning_names_every_missing_extension_and_the_arms_slowdown_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(native_module, "shadowed_builds", lambda: [])
    monkeypatch.setattr(native_module, "_rigid", None)
    monkeypatch.setattr(native_module.kernel, "native_available", lambda: False)
    monkeypatch.setattr(native_module, "_warned", set())
    monkeypatch.setattr(sim_module, "_substeps", None)
    kwargs = dict(physics_hz=4000, gravity=False, viscous=None, coulomb=None, armature=None)
    with pytest.warns(RuntimeWarning) as caught:
        for _ in range(3):
            Simulator(ROBOTS["Panda"], payload_kg=0.0, **kwargs).close()
    messages = [str(w.message) for w in caught if w.category is RuntimeWarning]
    assert len(messages) == 1, messages
    message = messages[0]
    assert "smcspo_gym.sim._substeps, smcspo_gym.sim._rigid, agents._kernel are not built" in (
        message
    )
    assert f"about {native_module.SLOWDOWN['Panda']:g} times as slowly on Panda" in message
    # an arm without a measurement gets the measured range
    other = native_module.not_built_message("my-arm", substeps_built=False)
    assert "times as slowly, depending on the arm" in other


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


def _moved(states: list[Any], q0: np.ndarray) -> float:
    """How far the arm got from ``q0`` over the run, rad (largest joint, largest step)."""
    return max(abs(x - y) for q, _ in states for x, y in zip(q, q0))


# ------------------------------------------------------------------ the drive-term grid
#: ``Simulator``'s constructor parameters that are not terms of the drive model.
NOT_DRIVE_TERMS = frozenset({"self", "spec", "physics_hz", "gui", "native"})
#: The drive terms, read from ``Simulator``'s signature: a term added there joins the grid.
DRIVE_TERMS = tuple(
    name for name in inspect.signature(Simulator.__init__).parameters if name not in NOT_DRIVE_TERMS
)
#: Each term switched off, as ``Simulator`` takes it.
DRIVE_OFF: dict[str, Any] = {
    "gravity": False,
    "viscous": None,
    "coulomb": None,
    "armature": None,
    "payload_kg": 0.0,
    "actuator_time_constant": 0.0,
    "sigmoid_friction": None,
    "mass_scale": 1.0,
}
#: Each term switched on, per robot: the spec's own data, or a value of ours where the spec has
#: none (the SCARA of the paper has no Coulomb friction and no rotor inertia).
DRIVE_ON: dict[str, dict[str, Any]] = {
    "PUMA560": {
        "gravity": True,
        "viscous": ROBOTS["PUMA560"].viscous,
        "coulomb": ROBOTS["PUMA560"].coulomb,
        "armature": ROBOTS["PUMA560"].reflected_inertia,
        "payload_kg": 1.5,
        "actuator_time_constant": 1e-3,  # the paper's PUMA, about 1 ms
        # Gaz et al.'s friction model with levels of the PUMA's Coulomb friction's order.
        "sigmoid_friction": np.array([[20.0, 5.0, 0.04], [12.0, 9.0, -0.03], [6.0, 10.0, 0.01]]),
        "mass_scale": 1.3,
    },
    "SCARA": {
        "gravity": True,  # a horizontal arm: gravity does no work, but the loops must agree
        "viscous": ROBOTS["SCARA"].viscous,
        "coulomb": np.array([[2.0, -1.5], [1.0, -1.2]]),
        "armature": np.array([0.05, 0.02]),
        "payload_kg": 1.5,
        "actuator_time_constant": 2e-3,
        "sigmoid_friction": np.array([[2.0, 6.0, 0.02], [1.5, 17.0, -0.02]]),
        "mass_scale": 0.7,
    },
}
PHYSICS_HZ = {"PUMA560": 6000, "SCARA": 10000}
START = {
    "PUMA560": (np.array([0.1, 0.3, -0.2]), np.zeros(3)),
    "SCARA": (np.array([0.2, -0.4]), np.array([0.5, 0.0])),
}
GRID = [
    (robot, dict(zip(DRIVE_TERMS, on, strict=True)))
    for robot in DRIVE_ON
    for on in itertools.product([False, True], repeat=len(DRIVE_TERMS))
]


def _grid_id(case: tuple[str, dict[str, bool]]) -> str:
    robot, on = case
    return f"{robot}-" + ("+".join(t for t, v in on.items() if v) or "none")


@pytest.fixture
def drive_sim() -> Any:
    """``drive_sim(robot, terms_on, native)``: a Simulator with the chosen drive terms on."""
    sims: list[Simulator] = []

    def _make(robot: str, on: dict[str, bool], native: bool) -> Simulator:
        terms = {t: DRIVE_ON[robot][t] if on.get(t) else DRIVE_OFF[t] for t in DRIVE_TERMS}
        sim = Simulator(ROBOTS[robot], physics_hz=PHYSICS_HZ[robot], native=native, **terms)
        sims.append(sim)
        return sim

    yield _make
    for sim in sims:
        sim.close()


def test_the_grid_covers_every_drive_term_of_the_simulator() -> None:
    assert DRIVE_TERMS, "no drive term found in Simulator's signature"
    assert set(DRIVE_OFF) == set(DRIVE_TERMS)
    for robot in DRIVE_ON:
        assert set(DRIVE_ON[robot]) == set(DRIVE_TERMS)
    assert len(GRID) == len(DRIVE_ON) * 2 ** len(DRIVE_TERMS)


@pytest.mark.parametrize(
    ("robot", "term"),
    [(r, t) for r in DRIVE_ON for t in DRIVE_TERMS if (r, t) != ("SCARA", "gravity")],
)
def test_each_drive_term_of_the_grid_changes_the_motion(
    drive_sim: Any, robot: str, term: str
) -> None:
    """A term whose "on" value changed nothing would make its half of the grid a duplicate.

    (SCARA's gravity is left out: its joints turn about the vertical, so gravity does no work.)
    """
    torques = _torque_sequence(robot, np.random.default_rng(5), 100)
    q0, qd0 = START[robot]
    off, _ = _run(drive_sim(robot, {}, False), q0, qd0, torques, 10)
    on, _ = _run(drive_sim(robot, {term: True}, False), q0, qd0, torques, 10)
    assert _moved(off, q0) > 1e-3
    assert max(abs(a - b) for (qa, _), (qb, _) in zip(off, on) for a, b in zip(qa, qb)) > 1e-6


@needs_extension
@pytest.mark.parametrize(("robot", "on"), GRID, ids=[_grid_id(c) for c in GRID])
def test_native_loop_is_bit_identical_to_the_python_loop_for_every_drive_term_combination(
    drive_sim: Any, robot: str, on: dict[str, bool]
) -> None:
    native = drive_sim(robot, on, True)
    python = drive_sim(robot, on, False)
    assert native.native is True and python.native is False
    torques = _torque_sequence(robot, np.random.default_rng(7), 250)
    q0, qd0 = START[robot]
    a, friction_a = _run(native, q0, qd0, torques, 10)
    b, friction_b = _run(python, q0, qd0, torques, 10)
    assert a == b
    assert friction_a == friction_b
    assert _moved(a, q0) > 1e-3  # the arm did move: the comparison is not of a still arm


@needs_extension
@pytest.mark.parametrize("coulomb", [False, True])
@pytest.mark.parametrize("substeps", [1, 7])
def test_scara_native_loop_is_bit_identical_with_payload_and_any_substep_count(
    make_sim: MakeSim, coulomb: bool, substeps: int
) -> None:
    levels = np.array([[2.0, -1.5], [1.0, -1.2]]) if coulomb else False
    native = make_sim("SCARA", 10000, viscous=True, coulomb=levels, payload_kg=1.5, native=True)
    python = make_sim("SCARA", 10000, viscous=True, coulomb=levels, payload_kg=1.5, native=False)
    torques = _torque_sequence("SCARA", np.random.default_rng(3), 200)
    q0, qd0 = START["SCARA"]
    a, friction_a = _run(native, q0, qd0, torques, substeps)
    b, friction_b = _run(python, q0, qd0, torques, substeps)
    assert a == b
    assert friction_a == friction_b
    assert _moved(a, q0) > 1e-3  # the arm did move: the comparison is not of a still arm


@pytest.mark.parametrize("native", [pytest.param(True, marks=needs_extension), False])
@pytest.mark.parametrize("coulomb", [False, True])
def test_zero_substeps_leave_the_arm_exactly_where_it_was(
    make_sim: MakeSim, native: bool, coulomb: bool
) -> None:
    """``step(tau, 0)`` runs no physics: the state after reset, to the bit, and no friction."""
    levels = np.array([[2.0, -1.5], [1.0, -1.2]]) if coulomb else False
    sim = make_sim("SCARA", 10000, viscous=True, coulomb=levels, payload_kg=1.5, native=native)
    q0, qd0 = START["SCARA"]
    sim.reset(q0, qd0)
    before = sim.joint_state()
    assert before == (q0.tolist(), qd0.tolist())
    for tau in _torque_sequence("SCARA", np.random.default_rng(3), 50):
        assert sim.step(tau, 0) == before
    assert sim.joint_state() == before  # PyBullet did not step either
    assert sim.friction_torque == [0.0, 0.0]
    assert sim.step([5.0, -5.0], 1) != before  # while one substep does move it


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
    """The same closed loop on the C loop, then on the Python loop; spies say which one ran."""
    calls = {"C": 0, "Python": 0}
    real_run = sim_module._substeps.run
    real_step_python = Simulator._step_python

    def spy_run(*args: Any) -> Any:
        calls["C"] += 1
        return real_run(*args)

    def spy_step_python(self: Simulator, tau: list[float], n_substeps: int) -> Any:
        calls["Python"] += 1
        return real_step_python(self, tau, n_substeps)

    monkeypatch.setattr(sim_module, "_substeps", types.SimpleNamespace(run=spy_run))
    monkeypatch.setattr(Simulator, "_step_python", spy_step_python)
    native = _closed_loop(env_id, 600, **options)
    assert calls == {"C": 600, "Python": 0}
    monkeypatch.setattr(sim_module, "_substeps", None)
    python = _closed_loop(env_id, 600, **options)
    assert calls == {"C": 600, "Python": 600}  # the fallback really ran the Python loop
    assert native == python


# ------------------------------------------------------------------ serial chains of 1 to 12 joints
@dataclasses.dataclass(frozen=True)
class ChainArm:
    """What :class:`Simulator` reads of an arm (its ``Arm`` protocol), for a generated URDF."""

    urdf: str
    joint_names: tuple[str, ...]
    payload_link: str
    restore_inertia: dict[int, tuple[float, float, float]] = dataclasses.field(default_factory=dict)


def chain_urdf(n: int, massless_last: bool = False) -> str:
    """A serial chain of ``n`` revolute joints about z, y, x in turn, links with offset masses.

    The turning axes and the off-axis centres of mass couple every joint to every other one, so
    that ``M(q)`` is a full matrix (its Cholesky factor is dense). ``massless_last``: the last
    link has no mass and no inertia, so its joint moves nothing and ``M(q)`` is singular.
    """
    axes = ("0 0 1", "0 1 0", "1 0 0")
    links = ['<link name="base"/>']
    joints = []
    for i in range(1, n + 1):
        mass = 1.2 - 0.06 * i
        ixx, iyy, izz = 0.004 + 0.0005 * i, 0.005 + 0.0003 * i, 0.003 + 0.0004 * i
        if massless_last and i == n:
            mass = ixx = iyy = izz = 0.0
        links.append(
            f'<link name="link{i}"><inertial><origin xyz="0.03 0.01 0.05" rpy="0 0 0"/>'
            f'<mass value="{mass:.4f}"/><inertia ixx="{ixx:.6f}" ixy="0" ixz="0" '
            f'iyy="{iyy:.6f}" iyz="0" izz="{izz:.6f}"/></inertial></link>'
        )
        parent = "base" if i == 1 else f"link{i - 1}"
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="0.02 0 {0.1 if i > 1 else 0.0}" rpy="0 0 0"/>'
            f'<axis xyz="{axes[(i - 1) % 3]}"/>'
            '<limit lower="-6.28" upper="6.28" effort="200" velocity="50"/></joint>'
        )
    return f'<?xml version="1.0"?><robot name="chain{n}">{"".join(links + joints)}</robot>'


@pytest.fixture(scope="module")
def chain_arm(tmp_path_factory: pytest.TempPathFactory) -> Callable[[int], ChainArm]:
    folder = tmp_path_factory.mktemp("chains")

    def _arm(n: int) -> ChainArm:
        path = folder / f"chain{n}.urdf"
        if not path.exists():
            path.write_text(chain_urdf(n), encoding="utf-8")
        return ChainArm(str(path), tuple(f"j{i}" for i in range(1, n + 1)), f"link{n}")

    return _arm


def chain_terms(n: int) -> dict[str, Any]:
    """Every drive term of the grid on, at levels of the chain's torques (a few N*m)."""
    j = np.arange(n)
    return {
        "gravity": True,
        "viscous": 0.05 + 0.01 * j,
        "coulomb": np.stack([0.4 + 0.05 * j, -(0.3 + 0.04 * j)], axis=1),
        "armature": 0.002 + 0.001 * j,
        "payload_kg": 0.3,
        "actuator_time_constant": 1e-3,
        "sigmoid_friction": np.stack([0.3 + 0.0 * j, 8.0 + j, 0.01 * (-1.0) ** j], axis=1),
        "mass_scale": 1.1,
    }


#: The chain cases: every term on, then the two that need the kernel's inverse alone (armature;
#: Coulomb at rest without gravity, the hold and the stick/slip solve), then without both.
CHAIN_CASES = {
    "every-term": set(DRIVE_TERMS),
    "armature-only": {"armature"},
    "coulomb-only": {"coulomb"},
    "all-but-inverse-terms": set(DRIVE_TERMS) - {"armature", "coulomb"},
}


def _chain_torques(n: int, rng: np.random.Generator, steps: int) -> list[list[float]]:
    """Rest, below breakaway, reversals and slip, as :func:`_torque_sequence`, for the chain."""
    level = 0.4 + 0.05 * np.arange(n)
    out = []
    for k in range(steps):
        phase = k // (steps // 4)
        if phase == 0:
            tau = 0.5 * level * rng.uniform(-1, 1, n)
        elif phase == 1:
            tau = 2.0 * level * np.sin(0.3 * k + np.arange(n))
        elif phase == 2:
            tau = level * rng.uniform(-1.5, 1.5, n)
        else:
            tau = 4.0 * level * rng.uniform(-1, 1, n)
        out.append([float(x) for x in tau])
    return out


@needs_extension
@pytest.mark.parametrize("case", list(CHAIN_CASES))
@pytest.mark.parametrize("n", range(1, 13))
def test_native_loop_is_bit_identical_on_chains_of_1_to_12_joints(
    chain_arm: Callable[[int], ChainArm], n: int, case: str
) -> None:
    """The C loop serves every arm up to the kernel's size, armature and Coulomb included."""
    on = CHAIN_CASES[case]
    terms = {t: v if t in on else DRIVE_OFF[t] for t, v in chain_terms(n).items()}
    arm = chain_arm(n)
    native = Simulator(arm, physics_hz=4000, native=None, **terms)
    python = Simulator(arm, physics_hz=4000, native=False, **terms)
    try:
        assert native.native is True and python.native is False
        torques = _chain_torques(n, np.random.default_rng(n), 60)
        q0 = np.linspace(0.1, -0.3, n)
        a, friction_a = _run(native, q0, np.zeros(n), torques, 5)
        b, friction_b = _run(python, q0, np.zeros(n), torques, 5)
        assert a == b
        assert friction_a == friction_b
        assert _moved(a, q0) > 1e-3  # the arm did move: the comparison is not of a still arm
        if "coulomb" in on:
            assert any(friction_a), "the Coulomb term did not act"
    finally:
        native.close()
        python.close()


def test_a_mass_matrix_the_kernel_refuses_is_the_same_value_error_in_both_loops(
    tmp_path: Path,
) -> None:
    """A last joint that moves no mass (a massless link): ``M(q)`` is singular, and refused.

    Before the kernel, the C loop refused any arm over 3 joints with Coulomb friction, and the
    Python loop's numpy inverse raised a bare ``LinAlgError``.
    """
    n = 5
    text = chain_urdf(n, massless_last=True)
    assert text.count('<mass value="0.0000"/>') == 1
    path = tmp_path / "massless.urdf"
    path.write_text(text, encoding="utf-8")
    arm = ChainArm(str(path), tuple(f"j{i}" for i in range(1, n + 1)), f"link{n}")
    messages = []
    for native in (True, False) if sim_module._substeps is not None else (False,):
        sim = Simulator(
            arm,
            physics_hz=4000,
            gravity=True,
            viscous=None,
            coulomb=np.array([[0.5, -0.5]] * n),
            armature=None,
            payload_kg=0.0,
            native=native,
        )
        try:
            sim.reset(np.zeros(n), np.full(n, 0.1))
            refused = "the mass matrix M\\(q\\) is not symmetric positive definite"
            with pytest.raises(ValueError, match=refused) as err:
                sim.step([0.0] * n, 1)
            messages.append(str(err.value))
        finally:
            sim.close()
    assert "pivot 4" in messages[0]
    assert len(set(messages)) == 1, messages


def test_beyond_the_kernel_size_the_python_loop_serves_and_native_true_says_why(
    chain_arm: Callable[[int], ChainArm],
) -> None:
    n = sim_module.NATIVE_MAX_JOINTS + 1
    terms = {
        t: v if t in {"armature", "gravity"} else DRIVE_OFF[t] for t, v in chain_terms(n).items()
    }
    sim = Simulator(chain_arm(n), physics_hz=4000, **terms)
    try:
        assert sim.native is False
        sim.reset(np.zeros(n), np.zeros(n))
        q, _ = sim.step([0.1] * n, 3)
        assert max(map(abs, q)) > 0.0
    finally:
        sim.close()
    if sim_module._substeps is not None:
        with pytest.raises(RuntimeError, match=f"at most 16 joints and this arm has {n}"):
            Simulator(chain_arm(n), physics_hz=4000, native=True, **terms)
