"""Issue 27's training grid: approaches x training seeds of ``smcspo-train --protocol track-v1``.

Each job is one ``smcspo-train --protocol track-v1`` run into its own run folder
``ROOT/<approach>-<env>-s<seed>`` (:func:`jobs`), run by :func:`run_job` in a worker of the
sweep's backends (:mod:`smcspo_gym.sweep.backends`: local spawned processes, or Ray on a
cluster, one CPU per job), as the sweeps and ``smcspo-score run`` run their episodes. The grid
resumes: a job whose folder holds a finished model of the asked steps is skipped, and one with
checkpoints continues from the last (``--resume``). Every run folder then scores with
``smcspo-score run residual:FOLDER``, its budget (steps, wall, CPU, machine) in its
``budget.json``.

The approaches (:data:`APPROACHES`) are the options of ``smcspo-train`` that issue 27 names;
each is a set of :class:`~smcspo_gym.rl.config.TrainConfig` fields over the defaults, with the
command line that makes it (:func:`command`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "APPROACHES",
    "Approach",
    "TrainJob",
    "command",
    "front_approach",
    "jobs",
    "penalty_approach",
    "run_grid",
    "run_job",
    "small_residual_approach",
]


@dataclass(frozen=True)
class Approach:
    """One approach of the grid.

    Attributes:
        name: The approach's name (the run folders' prefix).
        fields: :class:`~smcspo_gym.rl.config.TrainConfig` fields over the defaults.
        flags: The ``smcspo-train`` options that give the same fields.
        doc: What it is.
    """

    name: str
    fields: dict[str, Any] = field(default_factory=dict)
    flags: tuple[str, ...] = ()
    doc: str = ""


#: The approaches that are options of smcspo-train today.
APPROACHES: dict[str, Approach] = {
    a.name: a
    for a in (
        Approach("residual-ff", doc="today's residual on smcspo-ff (the baseline)"),
        Approach(
            "base-2x",
            {"base_lambda_scale": 2.0},
            ("--base-lambda-scale", "2"),
            "the residual on smcspo-ff at twice the paper's lambda_d",
        ),
        Approach(
            "hold-20",
            {"hold_steps": 20},
            ("--hold-steps", "20"),
            "each residual action held 20 control steps (a slower, smoother feedforward)",
        ),
        Approach(
            "lowpass-50ms",
            {"action_tau": 0.05},
            ("--action-tau", "0.05"),
            "the residual action low-passed, time constant 50 ms (a smoothed feedforward)",
        ),
        Approach(
            "history-5",
            {"estimate_history": 5},
            ("--estimate-history", "5"),
            "the observer's perturbation estimate of the last 5 agent steps observed",
        ),
    )
}


def penalty_approach(weight: float, name: str | None = None, doc: str = "") -> Approach:
    """The residual trained with the torque-change penalty ``weight`` (the env option).

    Issue 27 sizes ``weight`` from the classical front's slope at SMCSPO's activity
    (:func:`front_approach`).

    Args:
        weight: The ``torque_change_penalty``.
        name: The approach's name (default ``penalty-<weight>``).
        doc: What it is (default: the penalty's weight).
    """
    from smcspo_gym.rl.config import TrainConfig

    train_env = dict(TrainConfig().train_env_kwargs) | {"torque_change_penalty": float(weight)}
    return Approach(
        name or f"penalty-{weight:g}",
        {"train_env_kwargs": train_env},
        ("--torque-change-penalty", f"{weight:g}"),
        doc or f"the reward's torque-change penalty at weight {weight:g}",
    )


def small_residual_approach(env_id: str, factor: float, lambda_scale: float = 2.0) -> Approach:
    """The residual of ``factor`` times the arm's default authority, on ``smcspo-ff`` at ``λd x``.

    The first results of the grid suggested it: every residual scored below its own base alone
    (``residual-ff`` below ``smcspo-ff``, ``base-2x`` below ``smcspo-ff-x2``), so this one keeps
    the better base and bounds how far the policy can move it: ``scale`` is ``factor`` times
    the arm's ``residual_scale`` (N*m per unit action), an absolute value per arm, which is why
    the approach is made for one ``env_id``. Named ``base-<x>x-scale-<factor>``.
    """
    from smcspo_gym.rl.config import robot_defaults

    scale = tuple(float(f"{factor * s:.6g}") for s in robot_defaults(env_id)["scale"])
    return Approach(
        f"base-{lambda_scale:g}x-scale-{factor:g}",
        {"base_lambda_scale": float(lambda_scale), "scale": scale},
        (
            "--base-lambda-scale",
            f"{lambda_scale:g}",
            "--scale",
            ",".join(f"{s:g}" for s in scale),
        ),
        f"the residual at {factor:g} of {env_id}'s default authority ({list(scale)} N*m), on "
        f"smcspo-ff at {lambda_scale:g}x the paper's lambda_d",
    )


def front_approach(folders: Sequence[Any], env_id: str, at: str) -> tuple[Approach, dict]:
    """The penalty approach ``penalty-front-<at>``, its weight sized from the classical front.

    The weight is :func:`~smcspo_gym.benchmark.front_penalty.front_penalty` at entry ``at``
    on ``env_id`` (the reward scale and shape of the training defaults), rounded to three
    significant figures so that the command line gives the same weight.

    Returns:
        The approach and the weight's derivation.
    """
    from smcspo_gym.benchmark.front_penalty import front_penalty
    from smcspo_gym.rl.config import TrainConfig

    train_env = TrainConfig().train_env_kwargs
    made = front_penalty(
        folders, env_id, at, train_env["reward_error_scale"], train_env["reward_shape"]
    )
    weight = float(f"{made['weight']:.3g}")
    doc = (
        f"the torque-change penalty {weight:g}, from the classical front's slope at {at}'s "
        f"activity on {env_id} (d ln E/dA = {made['dlog_error_dactivity']:.4g} to {made['next']})"
    )
    return penalty_approach(weight, f"penalty-front-{at}", doc), made | {"rounded": weight}


@dataclass(frozen=True)
class TrainJob:
    """One run of the grid, as plain data (sent to a worker).

    Attributes:
        key: ``<approach>-<env>-s<seed>``, the run folder's name.
        approach: The approach.
        env_id: The arm.
        seed: The training seed.
        out: The run folder.
        timesteps: Agent steps.
        protocol: The protocol trained on.
        env_kwargs: Env options (``--set``) for training and the run's final evaluation.
        episode_seconds: Unused by the job; the local backend's default timeout reads it
            (the grid runs without one).
    """

    key: str
    approach: Approach
    env_id: str
    seed: int
    out: str
    timesteps: int
    protocol: str = "track-v1"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    episode_seconds: float = 0.0

    def head(self) -> dict[str, Any]:
        """The row's identifying fields (a backend's failed row carries them)."""
        return {"key": self.key, "approach": self.approach.name, "env_id": self.env_id}


def jobs(
    approaches: Sequence[Approach],
    seeds: Sequence[int],
    env_id: str,
    root: str,
    timesteps: int,
    protocol: str = "track-v1",
    env_kwargs: dict[str, Any] | None = None,
) -> list[TrainJob]:
    """Every ``approach x seed`` job, each in ``root/<approach>-<env>-s<seed>``."""
    out = []
    for approach in approaches:
        for seed in seeds:
            key = f"{approach.name}-{env_id}-s{int(seed)}"
            out.append(
                TrainJob(
                    key,
                    approach,
                    env_id,
                    int(seed),
                    os.path.join(root, key),
                    timesteps,
                    protocol,
                    dict(env_kwargs or {}),
                )
            )
    return out


def command(job: TrainJob) -> str:
    """The ``smcspo-train`` command line of ``job``."""
    parts = [
        "smcspo-train",
        "--protocol",
        job.protocol,
        "--env",
        job.env_id,
        "--seed",
        str(job.seed),
        "--timesteps",
        str(job.timesteps),
        *job.approach.flags,
        *(f"--set {k}={v}" for k, v in job.env_kwargs.items()),
        "--out",
        job.out,
    ]
    return " ".join(parts)


def _done(job: TrainJob) -> bool:
    from smcspo_gym.rl.budget import read_budget
    from smcspo_gym.rl.run_dir import MODEL_NAME

    budget = read_budget(job.out) if os.path.isdir(job.out) else None
    finished = os.path.isfile(os.path.join(job.out, MODEL_NAME))
    return finished and budget is not None and budget["timesteps"] >= job.timesteps


def run_job(job: TrainJob) -> dict[str, Any]:
    """Train ``job`` (resume it, or skip it if done); its row (never raises for a run fault)."""
    import smcspo_gym.benchmark  # noqa: F401 - registers the protocols' training episodes
    from smcspo_gym.rl.checkpoints import latest_checkpoint
    from smcspo_gym.rl.config import TrainConfig, saved_config
    from smcspo_gym.rl.train import train

    wall, cpu = time.perf_counter(), time.process_time()
    head = job.head() | {"seed": job.seed, "out": job.out}
    try:
        if _done(job):
            return head | {"status": "done already", "timesteps": job.timesteps}
        quiet = {"progress_bar": False, "verbose": False}
        if latest_checkpoint(job.out) is not None:
            config = saved_config(job.out, resume=True, timesteps=job.timesteps, **quiet)
        else:
            config = TrainConfig(
                env_id=job.env_id,
                seed=job.seed,
                out=job.out,
                timesteps=job.timesteps,
                protocol=job.protocol,
                env_kwargs=dict(job.env_kwargs),
                **job.approach.fields,
                **quiet,
            )
        result = train(config)
    except Exception as exc:  # the grid goes on; the row says why
        return head | {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
    return head | {
        "status": result["status"],
        "timesteps": result["timesteps"],
        "wall_seconds": round(time.perf_counter() - wall, 3),
        "cpu_seconds": round(time.process_time() - cpu, 3),
    }


def run_grid(
    todo: Sequence[TrainJob],
    on_row: Callable[[dict[str, Any]], Any],
    workers: int = 1,
    address: str | None = None,
    backend: str | None = None,
) -> None:
    """Run ``todo`` on local workers (``0``: in this process) or on Ray.

    Args:
        todo: The jobs.
        on_row: Called with each job's row as it ends.
        workers: Local worker processes, or Ray's CPUs for a local Ray instance.
        address: A Ray cluster's address (implies ``backend="ray"``).
        backend: ``"local"`` or ``"ray"`` (default: ``"ray"`` with an ``address``, else local;
            ``"ray"`` without an address starts a local Ray instance).
    """
    name = backend or ("ray" if address else "local")
    if workers == 0 and name == "local":
        for job in todo:
            on_row(run_job(job))
        return
    from smcspo_gym.sweep.backends import make_backend

    timeout = 0 if name == "local" else None  # a training run is not timed
    runner = make_backend(name, workers or None, address, episode_timeout=timeout, task=run_job)
    runner.run(list(todo), on_row)
