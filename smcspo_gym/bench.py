"""The speed benchmark: env steps and controller cost against a raw PyBullet loop.

One :func:`run` measures, on one machine and in one process (plus its vector-env workers):

1. a raw PyBullet loop with the env's URDF, the same physics substeps, a torque command and a
   joint read at every substep and no Gymnasium: control steps/s, the floor. It replays the
   torques of the env's closed loop with friction, armature and encoders off, so the arm makes
   exactly the env's motion (a moving arm costs PyBullet about 13 % more per step than one held
   still);
2. ``gym.make(env_id).step`` with default options, and with friction (viscous and Coulomb),
   armature and encoders off: steps/s and the ratio to (1);
3. the mean and p99 time of ``SMCSPO.predict``, ``SMC.predict`` and ``CTM.predict``, in us,
   and the mean time of each observer's ``update`` (:data:`agents.observers.NAMES`, issue 13)
   on the SMCSPO loop's ``(q_meas, u)`` stream, with its ratio to ``SMCSPO.predict``;
4. the closed loop, env + SMCSPO: steps/s, ratio to (1), and real-time factor (simulated
   seconds per wall second);
5. ``gymnasium.vector.AsyncVectorEnv`` with 1 and 2 workers: env steps/s in total; and, for
   comparison, 1 and 2 processes that each step an env of their own with no inter-process
   traffic per step: how the env itself scales, apart from the vector env's pipes.

Every timed loop runs ``repeats`` times and the best (fastest) repeat is reported, which is the
usual way to read throughput on a shared machine. Env resets are excluded from the timings.
The env loops replay the torques of an SMCSPO closed loop recorded beforehand, so the arm
follows the paper's motion and never leaves its limits.

:func:`format_table` gives the printed table and :func:`to_json` the same figures as a dict;
:func:`smcspo_gym.io.write_json` writes that without ever leaving a half-written file. The
command line is :mod:`smcspo_gym.cli.bench` (``smcspo-bench``).
"""

from __future__ import annotations

import contextlib
import functools
import math
import multiprocessing
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import smcspo_gym
from agents import CTM, SMC, SMCSPO, observers
from smcspo_gym.envs.robots import ROBOTS, RobotSpec
from smcspo_gym.sim.simulator import Simulator, native_available, pybullet  # quiet import
from smcspo_gym.sim.simulator import quiet_stdout as _quiet_stdout

#: Env ids benchmarked by default, and the RobotSpec name behind each.
ENV_ROBOTS: dict[str, str] = {
    env_id: gym.spec(env_id).kwargs["robot"] for env_id in reversed(smcspo_gym.ENV_IDS)
}

#: The options of row 2b: friction (viscous and Coulomb), armature and encoders off. What is
#: left is PyBullet's own physics, the raw loop's.
EXTRAS_OFF: dict[str, Any] = {
    "viscous_friction": False,
    "coulomb_friction": False,
    "armature": False,
    "encoder_counts": None,
}

#: Vector-env worker counts of section 5.
WORKERS: tuple[int, ...] = (1, 2)

#: Schema version of the JSON output.
SCHEMA = 1


@dataclass(frozen=True)
class BenchConfig:
    """What to measure and how long.

    Attributes:
        steps: Control steps per timed loop (env loops, raw loop, vector loops) and recorded
            observations per ``predict`` timing.
        repeats: Repeats of every timed loop; the best is reported.
        env_ids: Env ids to benchmark (keys of :data:`ENV_ROBOTS`).
        workers: Worker counts of the vector-env rows.
        sweep_episodes: Episodes of the sweep rows (section 6, issue 14); 0 leaves them out.
        sweep_seconds: Episode length of the sweep rows, s (the paper's 8 s).
    """

    steps: int = 2000
    repeats: int = 3
    env_ids: tuple[str, ...] = tuple(ENV_ROBOTS)
    workers: tuple[int, ...] = WORKERS
    sweep_episodes: int = 0
    sweep_seconds: float = 8.0

    def __post_init__(self) -> None:
        if int(self.steps) != self.steps or self.steps < 1:
            raise ValueError(f"steps must be a positive integer, got {self.steps!r}")
        if int(self.repeats) != self.repeats or self.repeats < 1:
            raise ValueError(f"repeats must be a positive integer, got {self.repeats!r}")
        unknown = [e for e in self.env_ids if e not in ENV_ROBOTS]
        if unknown or not self.env_ids:
            raise ValueError(f"env_ids must be some of {sorted(ENV_ROBOTS)}, got {self.env_ids!r}")
        if not self.workers or any(int(w) != w or w < 1 for w in self.workers):
            raise ValueError(f"workers must be positive integers, got {self.workers!r}")
        if int(self.sweep_episodes) != self.sweep_episodes or self.sweep_episodes < 0:
            raise ValueError(f"sweep_episodes must be an integer >= 0, got {self.sweep_episodes!r}")
        if not math.isfinite(self.sweep_seconds) or self.sweep_seconds <= 0:
            raise ValueError(f"sweep_seconds must be a positive time, got {self.sweep_seconds!r}")


@dataclass(frozen=True)
class Row:
    """One figure of the table.

    Attributes:
        section: The issue's item number, 1 to 5.
        key: A stable machine-readable name, e.g. ``"env_step_default"``.
        label: The human-readable measurement.
        env: The env id.
        value: The figure.
        unit: Its unit.
        ratio: ``value`` over the reference named by ``ratio_to``, or ``None``.
        ratio_to: ``"raw loop"``, ``"1 worker"``, ``"SMCSPO.predict"`` or ``""``.
    """

    section: int
    key: str
    label: str
    env: str
    value: float
    unit: str
    ratio: float | None = None
    ratio_to: str = ""


@dataclass
class BenchResult:
    """A whole benchmark run: the machine, the settings and the rows."""

    machine: dict[str, Any]
    config: BenchConfig
    rows: list[Row] = field(default_factory=list)
    seconds: float = 0.0


# ---------------------------------------------------------------------------- machine
def _package_version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "unknown"


def cpu_model() -> str:
    """The CPU model name from ``/proc/cpuinfo``, else what :mod:`platform` knows."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine() or "unknown"


def machine_info() -> dict[str, Any]:
    """The machine and the software the figures were measured with.

    CPU, core count, load, OS, the versions of Python, pybullet, numpy and gymnasium, and whether
    the physics substeps run in the compiled extension.
    """
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "load_average": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "pybullet": _package_version("pybullet"),
        "numpy": np.__version__,
        "gymnasium": gym.__version__,
        "smcspo_gym": smcspo_gym.__version__,
        "physics_loop": "C extension" if native_available() else "Python (extension not built)",
    }


# ---------------------------------------------------------------------------- helpers
def _substeps(spec: RobotSpec) -> int:
    return round(spec.physics_hz / spec.control_hz)


def _reference_start(spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """The paper reference's start state, the env's initial state with default options."""
    q, qd, _ = spec.reference()(0.0)
    return q, qd


def _qualified(env_id: str) -> str:
    """``smcspo_gym:<id>``: makes the id resolvable in a worker under any start method."""
    return f"smcspo_gym:{env_id}"


# ---------------------------------------------------------------------------- 1. raw loop
def raw_pybullet_rate(
    spec: RobotSpec, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> tuple[float, tuple[list[float], list[float]]]:
    """Control steps/s of a bare PyBullet loop on the env's URDF and substeps.

    The world is set up as the simulator sets it up (inertia from the file, the restored
    inertias, no damping, the velocity motors off) and starts at the reference's start state.
    Each control step holds one of ``actions`` for ``physics_hz / control_hz`` physics steps,
    each with a ``getJointStates`` read, a ``TORQUE_CONTROL`` command and a ``stepSimulation``,
    all called with ``physicsClientId=`` (no ``BulletClient`` wrapper). With the torques of an
    env run with :data:`EXTRAS_OFF`, the arm makes exactly that run's motion. When ``actions``
    run out the world is rebuilt (outside the timing) and the replay starts over.

    Args:
        spec: The arm.
        actions: Motor torques, one per control step.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.

    Returns:
        Control steps per second, and the joint state (q, qd) after ``min(steps, len(actions))``
        steps of the first repeat.
    """
    pb = pybullet
    # The same world as the env's, built by the Simulator; the timed loop is raw PyBullet.
    sim = Simulator(
        spec,
        physics_hz=spec.physics_hz,
        gravity=spec.gravity_default,
        viscous=None,
        coulomb=None,
        armature=None,
        payload_kg=0.0,
    )
    try:
        q0, qd0 = _reference_start(spec)
        forces = [[float(x) for x in a] for a in actions]
        substeps = range(_substeps(spec))
        torque = pb.TORQUE_CONTROL
        read, command, step = pb.getJointStates, pb.setJointMotorControlArray, pb.stepSimulation
        best = math.inf
        first_state: tuple[list[float], list[float]] = ([], [])
        for repeat in range(repeats):
            elapsed = 0.0
            done = 0
            while done < steps:
                sim.reset(q0, qd0)
                cid, body, joints = sim.client_id, sim.body_id, sim.joint_ids
                chunk = forces[: steps - done]
                start = time.perf_counter()
                for f in chunk:
                    for _ in substeps:
                        read(body, joints, physicsClientId=cid)
                        command(body, joints, torque, forces=f, physicsClientId=cid)
                        step(physicsClientId=cid)
                elapsed += time.perf_counter() - start
                if repeat == 0 and done == 0:
                    first_state = sim.joint_state()
                done += len(chunk)
            best = min(best, elapsed)
        return steps / best, first_state
    finally:
        sim.close()


# ---------------------------------------------------------------------------- 2-4. env loops
@dataclass
class Recording:
    """What an agent's closed loop saw and did in its first episode.

    Attributes:
        actions: The torques of the first episode (at most ``steps`` of them).
        observations: Every observation handed to the agent, in order (all episodes).
        seconds: Wall time of the fastest repeat, resets excluded.
        steps: Control steps per repeat.
        dt: Control period, s.
    """

    actions: list[np.ndarray]
    observations: list[np.ndarray]
    seconds: float
    steps: int
    dt: float


def closed_loop(
    env_id: str,
    agent_cls: type[SMCSPO] | type[SMC] | type[CTM],
    steps: int,
    repeats: int,
    **env_kwargs: Any,
) -> Recording:
    """Time ``steps`` control steps of env + agent, and record the first repeat.

    The env is ``gym.make(env_id, **env_kwargs)`` reset with seed 0; at every episode end it and
    the agent are reset (outside the timing).

    Args:
        env_id: The env id.
        agent_cls: ``SMCSPO``, ``SMC`` or ``CTM``.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.
        **env_kwargs: Env options.

    Returns:
        The recording.
    """
    with _quiet_stdout():
        env = gym.make(env_id, **env_kwargs)
    try:
        agent = agent_cls.from_env(env)
        actions: list[np.ndarray] = []
        observations: list[np.ndarray] = []
        best = math.inf
        for repeat in range(repeats):
            first = repeat == 0
            first_episode = first
            obs, _ = env.reset(seed=0)
            agent.reset()
            elapsed = 0.0
            start = time.perf_counter()
            for _ in range(steps):
                action, _ = agent.predict(obs)
                if first:
                    observations.append(obs)
                    if first_episode:
                        actions.append(action)
                obs, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    elapsed += time.perf_counter() - start
                    obs, _ = env.reset()
                    agent.reset()
                    first_episode = False
                    start = time.perf_counter()
            elapsed += time.perf_counter() - start
            best = min(best, elapsed)
        return Recording(actions, observations, best, steps, float(env.unwrapped.dt))
    finally:
        env.close()


def replay_rate(
    env_id: str, actions: Sequence[np.ndarray], steps: int, repeats: int, **env_kwargs: Any
) -> float:
    """Steps/s of ``gym.make(env_id, **env_kwargs).step`` replaying recorded torques.

    The env is reset (outside the timing) at every episode end and whenever the recorded
    episode runs out, so each replayed episode starts where the recorded one did.

    Args:
        env_id: The env id.
        actions: One recorded episode of torques.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.
        **env_kwargs: Env options.

    Returns:
        Env steps per second.
    """
    with _quiet_stdout():
        env = gym.make(env_id, **env_kwargs)
    try:
        step = env.step
        best = math.inf
        for _ in range(repeats):
            env.reset(seed=0)
            index = 0
            elapsed = 0.0
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = step(actions[index])
                index += 1
                if terminated or truncated or index == len(actions):
                    elapsed += time.perf_counter() - start
                    env.reset(seed=0)
                    index = 0
                    start = time.perf_counter()
            elapsed += time.perf_counter() - start
            best = min(best, elapsed)
        return steps / best
    finally:
        env.close()


def predict_timing(
    make_agent: Callable[[], Any], observations: Sequence[np.ndarray], repeats: int
) -> tuple[float, float]:
    """Mean and p99 time of ``predict`` over recorded observations, us.

    Each repeat builds a fresh agent and replays every observation; the repeat with the lowest
    mean is reported.

    Args:
        make_agent: Builds the agent.
        observations: The observations, in the order the agent saw them.
        repeats: Repeats.

    Returns:
        ``(mean_us, p99_us)``.
    """
    best: tuple[float, float] = (math.inf, math.inf)
    clock = time.perf_counter_ns
    for _ in range(repeats):
        agent = make_agent()
        predict = agent.predict
        samples = np.empty(len(observations))
        for i, obs in enumerate(observations):
            start = clock()
            predict(obs)
            samples[i] = clock() - start
        mean = float(np.mean(samples)) / 1e3
        if mean < best[0]:
            best = (mean, float(np.percentile(samples, 99)) / 1e3)
    return best


# ---------------------------------------------------------------------------- 5. vector env
def update_timing(
    make_observer: Callable[[], Any],
    positions: Sequence[np.ndarray],
    torques: Sequence[np.ndarray],
    repeats: int,
) -> float:
    """Mean time of an observer's ``update(q_meas, u)`` over a recorded stream, us.

    Each repeat builds a fresh observer, resets it at ``positions[0]`` and times
    ``update(positions[k], torques[k - 1])`` for every later sample (the protocol of
    :mod:`agents.observers`); the repeat with the lowest mean is reported.
    """
    best = math.inf
    clock = time.perf_counter_ns
    count = min(len(positions), len(torques) + 1)
    for _ in range(repeats):
        ob = make_observer()
        ob.reset(positions[0])
        update = ob.update
        samples = np.empty(count - 1)
        for k in range(1, count):
            q, u = positions[k], torques[k - 1]
            start = clock()
            update(q, u)
            samples[k - 1] = clock() - start
        best = min(best, float(np.mean(samples)) / 1e3)
    return best


def vector_rate(
    env_id: str, workers: int, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> float:
    """Env steps/s, all workers together, of a ``gymnasium.vector.AsyncVectorEnv``.

    Every worker replays the recorded episode. With the vector env's next-step autoreset, the
    step after an episode end resets that worker, and its replay starts over.

    Args:
        env_id: The env id.
        workers: Number of worker processes.
        actions: One recorded episode of torques.
        steps: Vector steps per repeat (each is ``workers`` env steps).
        repeats: Repeats; the fastest is reported.

    Returns:
        Env steps per second (``workers * steps / seconds``).
    """
    make = functools.partial(gym.make, _qualified(env_id))
    with _quiet_stdout():
        venv = gym.vector.AsyncVectorEnv([make] * workers)
    try:
        table = np.stack(list(actions))
        best = math.inf
        for _ in range(repeats):
            venv.reset(seed=0)
            index = np.zeros(workers, dtype=int)
            restart = np.zeros(workers, dtype=bool)
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = venv.step(table[index])
                # A worker whose last step ended its episode has just been reset.
                index = np.where(restart, 0, (index + 1) % len(table))
                restart = terminated | truncated
            best = min(best, time.perf_counter() - start)
        return workers * steps / best
    finally:
        venv.close()


def _replay_in_process(
    env_id: str,
    actions: list[np.ndarray],
    steps: int,
    repeats: int,
    barrier: Any,
    results: Any,
) -> None:
    """A worker of :func:`process_rate`: wait for the others, then time a replay."""
    barrier.wait()
    results.put(replay_rate(env_id, actions, steps, repeats))


def process_rate(
    env_id: str, workers: int, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> float:
    """Env steps/s, all processes together, of ``workers`` processes stepping envs of their own.

    Each process runs :func:`replay_rate` on its own env (no pipe traffic per step); a barrier
    starts their timed loops together. The sum of their rates is what the machine gives when
    the envs run side by side: the env's own scaling, without a vector env's inter-process
    round trip at every step.

    Args:
        env_id: The env id.
        workers: Number of processes.
        actions: One recorded episode of torques.
        steps: Control steps per repeat and process.
        repeats: Repeats; each process reports its fastest.

    Returns:
        Env steps per second, summed over the processes.
    """
    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(workers)
    results = context.Queue()
    processes = [
        context.Process(
            target=_replay_in_process,
            args=(env_id, list(actions), steps, repeats, barrier, results),
            daemon=True,
        )
        for _ in range(workers)
    ]
    for process in processes:
        process.start()
    try:
        rates = [results.get(timeout=600) for _ in processes]
    finally:
        for process in processes:
            process.join(timeout=60)
            if process.is_alive():
                process.kill()
    return float(sum(rates))


# ---------------------------------------------------------------------------- the run
def _env_rows(env_id: str, config: BenchConfig, log: Callable[[str], None]) -> list[Row]:
    spec = ROBOTS[ENV_ROBOTS[env_id]]
    steps, repeats = config.steps, config.repeats
    rows: list[Row] = []

    def add(
        section: int,
        key: str,
        label: str,
        value: float,
        unit: str,
        ref: float | None = None,
        ratio_to: str = "",
    ) -> None:
        ratio = None if ref is None else value / ref
        rows.append(Row(section, key, label, env_id, value, unit, ratio, ratio_to))

    log(f"{env_id}: closed loop env + SMCSPO, friction/armature/encoder off")
    loop_off = closed_loop(env_id, SMCSPO, steps, 1, **EXTRAS_OFF)
    log(f"{env_id}: raw PyBullet loop")
    raw, _ = raw_pybullet_rate(spec, loop_off.actions, steps, repeats)
    add(
        1,
        "raw_pybullet",
        f"raw PyBullet loop, {_substeps(spec)} substeps",
        raw,
        "steps/s",
        raw,
        "raw loop",
    )

    log(f"{env_id}: closed loop env + SMCSPO")
    loop = closed_loop(env_id, SMCSPO, steps, repeats)
    log(f"{env_id}: env.step, default options")
    add(
        2,
        "env_step_default",
        "env.step, default options",
        replay_rate(env_id, loop.actions, steps, repeats),
        "steps/s",
        raw,
        "raw loop",
    )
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

    log(f"{env_id}: predict timings")
    with _quiet_stdout():
        probe = gym.make(env_id)
        probe_vel = gym.make(env_id, velocity_sensor=True)
    try:
        mean, p99 = predict_timing(lambda: SMCSPO.from_env(probe), loop.observations, repeats)
        add(3, "smcspo_predict_mean", "SMCSPO.predict, mean", mean, "us")
        add(3, "smcspo_predict_p99", "SMCSPO.predict, p99", p99, "us")
        for cls in (SMC, CTM):
            obs = closed_loop(env_id, cls, steps, 1, velocity_sensor=True).observations
            mean, p99 = predict_timing(functools.partial(cls.from_env, probe_vel), obs, repeats)
            name = cls.__name__
            add(3, f"{name.lower()}_predict_mean", f"{name}.predict, mean", mean, "us")
            add(3, f"{name.lower()}_predict_p99", f"{name}.predict, p99", p99, "us")
        # Issue 13: each observer's update against a whole SMCSPO.predict, in the same run, on
        # the SMCSPO loop's (q_meas, u) stream.
        smcspo_mean = next(r.value for r in rows if r.key == "smcspo_predict_mean")
        base = probe.unwrapped
        n_joints = base.nominal_model.n_joints
        positions = [np.array(o[:n_joints], dtype=float) for o in loop.observations]
        torques = [np.asarray(a, dtype=float) for a in loop.actions]
        for name in observers.NAMES:
            kwargs = {}
            if name == "kalman" and base.encoder.resolution is not None:
                kwargs["resolution"] = base.encoder.resolution
            make = functools.partial(
                observers.make,
                name,
                base.nominal_model,
                base.dt,
                SMCSPO.from_env(probe).lambda_d,
                **kwargs,
            )
            add(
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
    return rows


# ---------------------------------------------------------------------------- 6. sweeps
#: The env of the sweep rows: the paper's Section 9 arm.
SWEEP_ENV = "PUMA560-v0"


def sweep_cells(episodes: int, episode_seconds: float) -> list[Any]:
    """``episodes`` SMCSPO cells on PUMA560-v0: payloads 0, 1, ... kg x seeds 0, 1, ...

    Four payloads (fewer for fewer episodes) and as many seeds as it takes, cut to ``episodes``.
    """
    from smcspo_gym.sweep import SweepSpec

    payloads = list(range(min(4, episodes)))
    seeds = list(range(math.ceil(episodes / len(payloads))))
    spec = SweepSpec.build(
        envs=[SWEEP_ENV],
        agents=["smcspo"],
        grid={"payload_kg": payloads},
        fixed={"episode_seconds": float(episode_seconds)},
        seeds=seeds,
        window_start=min(1.0, episode_seconds / 2),
    )
    return spec.cells()[:episodes]


def _time_backend(backend: Any, cells: Sequence[Any]) -> tuple[float, float]:
    """``(wall seconds for backend to run every cell, the sum of its rows' wall_seconds)``.

    Each row's ``wall_seconds`` is measured in its worker around the env's and agent's making
    and the episode; the difference is the backend's own cost (worker start-up, dispatch, the
    row's way back), measured in the same run and so under the same load.
    """
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()
    backend.run(cells, rows.append)
    elapsed = time.perf_counter() - start
    failed = [r for r in rows if r["status"] != "ok"]
    if len(rows) != len(cells) or failed:
        raise RuntimeError(f"the sweep benchmark had failed episodes: {failed[:1]}")
    return elapsed, float(sum(float(r["wall_seconds"]) for r in rows))


def sweep_rows(
    episodes: int = 16, episode_seconds: float = 8.0, log: Callable[[str], None] | None = None
) -> list[Row]:
    """Section 6 (issue 14): what a sweep costs, on ``episodes`` PUMA560-v0 SMCSPO episodes.

    - one episode in this process (env and agent made, run, measured: what a worker does per
      cell), the mean over the episodes, and what 1000 such episodes cost on one core;
    - ``smcspo-sweep``'s local backend with 1 and 2 workers: episodes/s, worker start-up
      included, the CPU time the workers got per wall second (on a shared machine, 2 workers
      can only scale as far as a second core is free), and the 1-worker backend's own overhead
      per episode;
    - Ray on a local instance of 1 CPU: its start (``ray.init``), and its overhead per episode,
      ``(Ray's wall time - the sum of the episodes' own wall times) / episodes`` (its worker's
      start-up amortised over the episodes), as a fraction of the mean episode.
    """
    from smcspo_gym.sweep.backends import LocalBackend, RayBackend
    from smcspo_gym.sweep.cells import run_cell

    log = log or (lambda message: None)
    cells = sweep_cells(episodes, episode_seconds)
    n = len(cells)
    rows: list[Row] = []
    log(f"sweep: {n} episodes of {episode_seconds:g} s in this process")
    start = time.perf_counter()
    for cell in cells:
        if run_cell(cell)["status"] != "ok":
            raise RuntimeError("the sweep benchmark had a failed episode")
    per_episode = (time.perf_counter() - start) / n
    label = f"one {episode_seconds:g} s episode (SMCSPO), in process"
    rows.append(Row(6, "sweep_episode", label, SWEEP_ENV, per_episode, "s"))
    rows.append(
        Row(6, "sweep_1000_episodes", "1000 such episodes on one core", SWEEP_ENV,
            per_episode * 1000 / 60, "min")
    )  # fmt: skip
    reference: float | None = None
    for workers in (1, 2):
        name = f"{workers} worker{'s' if workers > 1 else ''}"
        log(f"sweep: local backend, {name}")
        before = os.times()
        elapsed, inside = _time_backend(LocalBackend(workers), cells)
        after = os.times()
        cpu = (after.children_user + after.children_system) - (
            before.children_user + before.children_system
        )  # the workers' CPU time: they are reaped when the pool stops
        rate = n / elapsed
        reference = reference or rate
        rows.append(
            Row(6, f"sweep_local_{workers}", f"smcspo-sweep local, {name}, {n} episodes",
                SWEEP_ENV, rate, "episodes/s", rate / reference, "1 worker")
        )  # fmt: skip
        rows.append(
            Row(6, f"sweep_local_{workers}_cores", f"  cores the {name} got (CPU s / wall s)",
                SWEEP_ENV, cpu / elapsed, "cores")
        )  # fmt: skip
        if workers == 1:
            own = (elapsed - inside) / n
            rows.append(
                Row(6, "sweep_local_overhead", "local backend: overhead per episode, 1 worker",
                    SWEEP_ENV, own * 1000, "ms", own / (inside / n), "episode")
            )  # fmt: skip
    ray = RayBackend.import_ray()
    log("sweep: Ray, a local instance of 1 CPU")
    start = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, logging_level="ERROR", log_to_driver=False,
             object_store_memory=128 * 1024 * 1024)  # fmt: skip
    init = time.perf_counter() - start
    try:
        elapsed, inside = _time_backend(RayBackend(1), cells)
    finally:
        ray.shutdown()
    overhead = (elapsed - inside) / n
    rows.append(Row(6, "sweep_ray_init", "Ray: ray.init of a local instance", SWEEP_ENV, init, "s"))
    rows.append(
        Row(6, "sweep_ray_overhead", "Ray: overhead per episode, 1 CPU", SWEEP_ENV,
            overhead * 1000, "ms", overhead / (inside / n), "episode")
    )  # fmt: skip
    return rows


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
    result.rows.sort(key=lambda row: row.section)  # stable: env order kept within a section
    result.seconds = time.perf_counter() - start
    return result


# ---------------------------------------------------------------------------- output
def _format_value(value: float) -> str:
    if value >= 1000:
        return f"{value:,.0f}"
    if value >= 10:
        return f"{value:.1f}"
    return f"{value:.2f}"


def format_table(result: BenchResult) -> str:
    """The machine lines, then one table of every row, then the settings line."""
    m = result.machine
    lines = [
        f"CPU: {m['cpu']} ({m['cores']} cores, load average "
        f"{' '.join(map(str, m['load_average'])) or 'n/a'})",
        f"Python {m['python']} | pybullet {m['pybullet']} | numpy {m['numpy']} | "
        f"gymnasium {m['gymnasium']} | {m['platform']}",
        f"smcspo-gym {m['smcspo_gym']}, physics substeps in {m['physics_loop']}",
        "",
    ]
    header = ("#", "measurement", "env", "value", "unit", "ratio", "ratio to")
    body = [
        (
            str(r.section),
            r.label,
            r.env,
            _format_value(r.value),
            r.unit,
            "" if r.ratio is None else f"{r.ratio:.2f}",
            r.ratio_to,
        )
        for r in result.rows
    ]
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    right = {0, 3, 5}

    def fmt(cells: Sequence[str]) -> str:
        return " | ".join(
            c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths))
        ).rstrip()

    lines.append(fmt(header))
    lines.append("-+-".join("-" * w for w in widths))
    previous = None
    for row, cells in zip(result.rows, body, strict=True):
        if previous is not None and row.section != previous:
            lines.append("-+-".join("-" * w for w in widths))
        lines.append(fmt(cells))
        previous = row.section
    c = result.config
    lines.append("")
    lines.append(
        f"{c.steps} control steps per loop, best of {c.repeats} repeat(s), resets excluded; "
        f"total {result.seconds:.1f} s"
    )
    return "\n".join(lines)


def to_json(result: BenchResult) -> dict[str, Any]:
    """The same figures as :func:`format_table`, as a JSON-ready dict."""
    return {
        "schema": SCHEMA,
        "machine": result.machine,
        "settings": {
            "steps": result.config.steps,
            "repeats": result.config.repeats,
            "env_ids": list(result.config.env_ids),
            "workers": list(result.config.workers),
            "statistic": "best of repeats; resets excluded",
        },
        "seconds": result.seconds,
        "rows": [asdict(row) for row in result.rows],
    }
