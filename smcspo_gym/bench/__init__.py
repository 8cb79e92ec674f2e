"""The speed benchmark: env steps and controller cost against a raw PyBullet loop.

One :func:`run` measures, on one machine and in one process (plus its vector-env workers):

1. a raw PyBullet loop with the env's URDF, the same physics substeps, a torque command and a
   joint read at every substep and no Gymnasium: control steps/s, the floor. It replays the
   torques of the env's closed loop with friction, armature and encoders off, so the arm makes
   exactly the env's motion (a moving arm costs PyBullet about 13 % more per step than one held
   still); and the same URDF, substeps and torques stepped by MuJoCo
   (:mod:`~smcspo_gym.bench.mujoco_floor`, the ``[bench]`` extra), the fastest CPU engine's floor;
2. ``gym.make(env_id).step`` with default options, and with friction (viscous and Coulomb),
   armature and encoders off: steps/s and the ratio to (1);
3. the mean and p99 time of ``SMCSPO.predict``, ``SMC.predict`` and ``CTM.predict``, in us,
   each called as ``run_episode`` calls it (:func:`smcspo_gym.episodes.predict_step`),
   and the mean time of each observer's ``update`` (:data:`agents.observers.NAMES`, issue 13)
   on the SMCSPO loop's ``(q_meas, u)`` stream, with its ratio to ``SMCSPO.predict``;
4. the closed loop, env + SMCSPO: steps/s, ratio to (1), and real-time factor (simulated
   seconds per wall second); and the evaluation loop itself, ``run_episode`` with SMCSPO (every
   step recorded, the reset included): the same three figures, the time of each
   ``SMCSPO.predict`` call inside it, and of each observer's ``update`` as its law calls it
   inside ``run_episode`` (:data:`LOOP_AGENTS`), with its ratio to that ``predict``;
5. ``gymnasium.vector.AsyncVectorEnv`` with 1 and 2 workers: env steps/s in total; and, for
   comparison, 1 and 2 processes that each step an env of their own with no inter-process
   traffic per step: how the env itself scales, apart from the vector env's pipes;
6. (``--sweep``) what a sweep costs; 7. (``--eval``) the default ``smcspo-eval`` run on 1 and
   on every available core, with its CPU time and the load average.

Each row carries its target of issue 24 (:data:`TARGETS`), printed beside it. Every timed loop
runs ``repeats`` times and the best (fastest) repeat is reported, which is the
usual way to read throughput on a shared machine. Env resets are excluded from the timings.
The env loops replay the torques of an SMCSPO closed loop recorded beforehand, so the arm
follows the paper's motion and never leaves its limits.

:func:`format_table` gives the printed table and :func:`to_json` the same figures as a dict;
:func:`smcspo_gym.io.write_json` writes that without ever leaving a half-written file. The
command line is :mod:`smcspo_gym.cli.bench` (``smcspo-bench``).

The package's modules, one job each: :mod:`~smcspo_gym.bench.config` (the settings and the
rows), :mod:`~smcspo_gym.bench.machine` (the machine lines), :mod:`~smcspo_gym.bench.raw_loop`
(1, the floor), :mod:`~smcspo_gym.bench.timing` (2-4, the env loops and the timers),
:mod:`~smcspo_gym.bench.scaling` (5), :mod:`~smcspo_gym.bench.sweeps` (6) and
:mod:`~smcspo_gym.bench.report` (the table and the JSON). This module puts one env's rows
together (:func:`_env_rows`) and runs them all (:func:`run`); every name is importable from
``smcspo_gym.bench`` as before the split, and the measurements are looked up here when the rows
are made (so a test can replace one by setting it on this package).
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO, observers
from smcspo_gym.bench.config import (
    ENV_ROBOTS,
    EXTRAS_OFF,
    SCHEMA,
    WORKERS,
    BenchConfig,
    BenchResult,
    Row,
)
from smcspo_gym.bench.evaluation import eval_rows
from smcspo_gym.bench.machine import cpu_model, machine_info
from smcspo_gym.bench.mujoco_floor import mujoco_available, mujoco_rate
from smcspo_gym.bench.raw_loop import raw_pybullet_rate, substeps_per_control_step
from smcspo_gym.bench.report import format_table, to_json
from smcspo_gym.bench.scaling import process_rate, vector_rate
from smcspo_gym.bench.sweeps import SWEEP_ENV, sweep_cells, sweep_rows
from smcspo_gym.bench.timing import (
    EvalLoop,
    Recording,
    closed_loop,
    eval_loop,
    observer_in_loop,
    predict_timing,
    replay_rate,
    time_calls,
    update_timing,
)
from smcspo_gym.envs.robots import ROBOTS
from smcspo_gym.envs.robots import RobotSpec as RobotSpec
from smcspo_gym.evaluation.observers.conditions import observer_kwargs
from smcspo_gym.sim.simulator import Simulator as Simulator
from smcspo_gym.sim.simulator import native_available as native_available
from smcspo_gym.sim.simulator import pybullet as pybullet  # quiet import
from smcspo_gym.sim.simulator import quiet_stdout as _quiet_stdout

__all__ = [
    "ENV_ROBOTS",
    "EXTRAS_OFF",
    "SCHEMA",
    "SWEEP_ENV",
    "TARGETS",
    "WORKERS",
    "BenchConfig",
    "BenchResult",
    "EvalLoop",
    "LOOP_AGENTS",
    "loop_agent",
    "NO_MUJOCO",
    "Recording",
    "Row",
    "closed_loop",
    "cpu_model",
    "eval_loop",
    "eval_rows",
    "format_table",
    "machine_info",
    "mujoco_available",
    "mujoco_rate",
    "observer_in_loop",
    "predict_timing",
    "process_rate",
    "raw_pybullet_rate",
    "replay_rate",
    "run",
    "sweep_cells",
    "sweep_rows",
    "time_calls",
    "to_json",
    "update_timing",
    "vector_rate",
]


#: The issue's targets (issue 24), printed beside their rows.
TARGETS: dict[str, str] = {
    "env_step_default": ">= 0.8 raw loop",
    "smcspo_predict_mean": "<= 8 us",
    "eval_loop_predict_mean": "<= 8 us",
    "eval_loop_smcspo": ">= 0.6 raw loop",
    "eval_loop_smcspo_rtf": ">= 10",
    **{f"observer_{name}_update": "<= 1.5 SMCSPO.predict" for name in observers.NAMES},
    **{f"eval_loop_update_{name}": "<= 1.5 SMCSPO.predict" for name in observers.NAMES},
}
#: The agent whose observer's ``update`` the evaluation loop rows time, per observer: the
#: eval's own SMCSPO for the SPO, SMCSPO on the SO (``smcspo-so``), else CTM on the observer.
LOOP_AGENTS: dict[str, tuple[type, dict[str, Any]]] = {
    "spo": (SMCSPO, {}),
    "so": (SMCSPO, {"observer": "so"}),
    **{n: (CTM, {"observer": n}) for n in observers.NAMES if n not in ("spo", "so")},
}
#: The note under the table when the MuJoCo row cannot be measured.
NO_MUJOCO = 'MuJoCo row left out: mujoco is not installed (pip install "smcspo-gym[bench]")'


class _Rows(list):
    """One env's rows, added in table order."""

    def __init__(self, env_id: str) -> None:
        super().__init__()
        self.env_id = env_id

    def add(
        self,
        section: int,
        key: str,
        label: str,
        value: float,
        unit: str,
        ref: float | None = None,
        ratio_to: str = "",
    ) -> None:
        ratio = None if ref is None else value / ref
        target = TARGETS.get(key, "")
        self.append(Row(section, key, label, self.env_id, value, unit, ratio, ratio_to, target))

    def value(self, key: str) -> float:
        return next(r.value for r in self if r.key == key)


def loop_agent(name: str, env: gym.Env) -> Any:
    """The agent of :data:`LOOP_AGENTS` that runs observer ``name`` on ``env``."""
    from smcspo_gym.evaluation.observers import observer_kwargs

    cls, kwargs = LOOP_AGENTS[name]
    extra = observer_kwargs(name, env)  # the Kalman filter's resolution
    return cls.from_env(env, **kwargs, **({"observer_kwargs": extra} if extra else {}))


def _predict_rows(
    rows: _Rows, env_id: str, config: BenchConfig, loop: Recording, log: Callable[[str], None]
) -> None:
    """Section 3: the agents' ``predict`` and each observer's ``update`` on recorded streams."""
    steps, repeats = config.steps, config.repeats
    log(f"{env_id}: predict timings")
    with _quiet_stdout():
        probe = gym.make(env_id)
        probe_vel = gym.make(env_id, velocity_sensor=True)
    try:
        mean, p99 = predict_timing(lambda: SMCSPO.from_env(probe), loop.observations, repeats)
        rows.add(3, "smcspo_predict_mean", "SMCSPO.predict, mean", mean, "us")
        rows.add(3, "smcspo_predict_p99", "SMCSPO.predict, p99", p99, "us")
        for cls in (SMC, CTM):
            obs = closed_loop(env_id, cls, steps, 1, velocity_sensor=True).observations
            mean, p99 = predict_timing(functools.partial(cls.from_env, probe_vel), obs, repeats)
            name = cls.__name__
            rows.add(3, f"{name.lower()}_predict_mean", f"{name}.predict, mean", mean, "us")
            rows.add(3, f"{name.lower()}_predict_p99", f"{name}.predict, p99", p99, "us")
        # Issue 13: each observer's update against a whole SMCSPO.predict, in the same run, on
        # the SMCSPO loop's (q_meas, u) stream.
        smcspo_mean = rows.value("smcspo_predict_mean")
        base = probe.unwrapped
        n_joints = base.nominal_model.n_joints
        positions = [np.array(o[:n_joints], dtype=float) for o in loop.observations]
        torques = [np.asarray(a, dtype=float) for a in loop.actions]
        for name in observers.NAMES:
            kwargs = observer_kwargs(name, probe)  # the class's resolution_option, if any
            make = functools.partial(
                observers.make,
                name,
                base.nominal_model,
                base.dt,
                SMCSPO.from_env(probe).lambda_d,
                **kwargs,
            )
            rows.add(
                3,
                f"observer_{name}_update",
                f"observers '{name}' update, mean",
                update_timing(make, positions, torques, repeats),
                "us",
                smcspo_mean,
                "SMCSPO.predict",
            )
    finally:
        probe.close()
        probe_vel.close()


def _eval_loop_rows(
    rows: _Rows, env_id: str, config: BenchConfig, raw: float, log: Callable[[str], None]
) -> None:
    """Section 4: ``run_episode`` with SMCSPO, and ``predict`` and ``update`` as it calls them."""
    log(f"{env_id}: run_episode + SMCSPO (the evaluation loop)")
    timed = eval_loop(env_id, functools.partial(loop_agent, "spo"), config.steps, config.repeats)
    rate = timed.steps / timed.seconds
    label = "run_episode + SMCSPO (the evaluation loop)"
    rows.add(4, "eval_loop_smcspo", label, rate, "steps/s", raw, "raw loop")
    rows.add(
        4, "eval_loop_smcspo_rtf", f"{label}, real-time factor", rate * timed.dt, "sim s/wall s"
    )
    mean, p99 = float(np.mean(timed.predict_us)), float(np.percentile(timed.predict_us, 99))
    rows.add(4, "eval_loop_predict_mean", "SMCSPO.predict in run_episode, mean", mean, "us")
    rows.add(4, "eval_loop_predict_p99", "SMCSPO.predict in run_episode, p99", p99, "us")
    for name in observers.NAMES:
        log(f"{env_id}: observer '{name}' in run_episode")
        agent = LOOP_AGENTS[name][0].__name__
        rows.add(
            4,
            f"eval_loop_update_{name}",
            f"observer '{name}' update in run_episode ({agent}), mean",
            observer_in_loop(
                env_id, functools.partial(loop_agent, name), config.steps, config.repeats
            ),
            "us",
            mean,
            "SMCSPO.predict",
        )


def _env_rows(env_id: str, config: BenchConfig, log: Callable[[str], None]) -> list[Row]:
    spec = ROBOTS[ENV_ROBOTS[env_id]]
    steps, repeats = config.steps, config.repeats
    rows = _Rows(env_id)
    add = rows.add

    log(f"{env_id}: closed loop env + SMCSPO, friction/armature/encoder off")
    loop_off = closed_loop(env_id, SMCSPO, steps, 1, **EXTRAS_OFF)
    log(f"{env_id}: raw PyBullet loop")
    raw, _ = raw_pybullet_rate(spec, loop_off.actions, steps, repeats)
    n = substeps_per_control_step(spec)
    add(1, "raw_pybullet", f"raw PyBullet loop, {n} substeps", raw, "steps/s", raw, "raw loop")
    log(f"{env_id}: MuJoCo on the same URDF")
    floor = mujoco_rate(spec, loop_off.actions, steps, repeats)
    if floor is not None:
        add(1, "mujoco", f"MuJoCo, the same URDF, {n} substeps", floor, "steps/s", raw, "raw loop")

    log(f"{env_id}: closed loop env + SMCSPO")
    loop = closed_loop(env_id, SMCSPO, steps, repeats)
    log(f"{env_id}: env.step, default options")
    default = replay_rate(env_id, loop.actions, steps, repeats)
    add(2, "env_step_default", "env.step, default options", default, "steps/s", raw, "raw loop")
    log(f"{env_id}: env.step, extras off")
    add(
        2,
        "env_step_extras_off",
        "env.step, friction/armature/encoder off",
        replay_rate(env_id, loop_off.actions, steps, repeats, **EXTRAS_OFF),
        "steps/s",
        raw,
        "raw loop",
    )
    _predict_rows(rows, env_id, config, loop, log)

    closed_rate = loop.steps / loop.seconds
    add(
        4, "closed_loop_smcspo", "env + SMCSPO closed loop", closed_rate, "steps/s", raw, "raw loop"
    )
    add(
        4,
        "closed_loop_smcspo_rtf",
        "env + SMCSPO real-time factor",
        closed_rate * loop.dt,
        "sim s/wall s",
    )
    _eval_loop_rows(rows, env_id, config, raw, log)

    scaling = (
        ("async_vector", vector_rate, ("worker", "workers"), "AsyncVectorEnv, {}"),
        ("processes", process_rate, ("process", "processes"), "{} with an env each, no IPC"),
    )
    for prefix, measure, (one, many), label in scaling:
        reference: tuple[float, str] | None = None
        for workers in config.workers:
            name = f"{workers} {one if workers == 1 else many}"
            log(f"{env_id}: {label.format(name)}")
            rate = measure(env_id, workers, loop.actions, steps, repeats)
            reference = reference or (rate, name)
            add(5, f"{prefix}_{workers}", label.format(name), rate, "steps/s", *reference)
    return list(rows)


def run(config: BenchConfig | None = None, log: Callable[[str], None] | None = None) -> BenchResult:
    """Run every measurement of the module docstring.

    Args:
        config: Sizes and env ids (default :class:`BenchConfig`).
        log: Progress messages (e.g. ``print`` to stderr); default silent.

    Returns:
        The machine, the settings and the rows, in table order.
    """
    config = config or BenchConfig()
    log = log or (lambda message: None)
    start = time.perf_counter()
    result = BenchResult(machine_info(), config)
    for env_id in config.env_ids:
        result.rows.extend(_env_rows(env_id, config, log))
    if config.sweep_episodes:
        result.rows.extend(sweep_rows(config.sweep_episodes, config.sweep_seconds, log))
    if config.eval_workers:
        result.rows.extend(eval_rows(config.eval_workers, config.quick, log))
    result.rows.sort(key=lambda row: row.section)  # stable: env order kept within a section
    if not mujoco_available():
        result.notes.append(NO_MUJOCO)
    result.seconds = time.perf_counter() - start
    try:
        result.load_at_end = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        result.load_at_end = []
    return result
