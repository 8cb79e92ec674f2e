"""The frontier's episodes: every agent on every condition, here or on a pool of workers.

The work is cut into tasks of at most :data:`AGENTS_PER_TASK` agents of one condition (they
share its envs and ``smcspo-ff``'s calibration); the progress bar counts agents. Each task's
rows are handed back as it finishes and, with a ``rows_file``, appended to it
(:mod:`~smcspo_gym.evaluation.frontier.store`), so that an interrupted run keeps them and
``resume=True`` runs only the agents that are missing. An episode is the same in any task, in a
fresh env or a reused one, so the rows are the same whatever ``workers`` or the resumption
(``tests/evaluation/test_frontier.py``), and they come back in the order of the conditions and
agents.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO
from agents.observers import TuningWarning
from smcspo_gym.episodes import Trace, run_episode, summarise
from smcspo_gym.evaluation.frontier.catalogue import (
    CONDITIONS,
    NORMS,
    ROW_METRICS,
    FrontierAgent,
    FrontierCondition,
    FrontierResult,
    classical_agents,
)
from smcspo_gym.evaluation.frontier.pareto import mark_front
from smcspo_gym.evaluation.frontier.store import ROWS_FILE, RowLog
from smcspo_gym.evaluation.observers import observer_kwargs
from smcspo_gym.evaluation.pool import Pool

__all__ = ["AGENTS_PER_TASK", "ROWS_FILE", "run_frontier"]

#: Agents of one condition per task: small enough that the bar moves and an interruption loses
#: little, large enough that a task's envs and calibration serve several agents.
AGENTS_PER_TASK = 4


def _predictor(agent: FrontierAgent, env: gym.Env, calibration: dict[str, Any]) -> Any:
    """The agent on ``env`` (whose sensing it must have).

    ``calibration``: ``{"condition": the condition}``; ``smcspo-ff``'s identified levels are
    kept in it under ``"levels"`` for the condition's other references. They are identified
    once, on the env's own reference at its default length and without payload (as the RL
    evaluation's ``smcspo_ff``), and kept on every reference.
    """
    if agent.law == "smcspo-ff":
        from smcspo_gym.evaluation.calibration import feedforward_agent, identify_coulomb

        if "levels" not in calibration:
            condition = calibration["condition"]
            drop = ("trajectory", "episode_seconds", "payload_kg")
            plain = {k: v for k, v in condition.options.items() if k not in drop}
            calibration_env = gym.make(condition.env_id, **plain)
            try:
                calibration["levels"] = identify_coulomb(calibration_env).levels
            finally:
                calibration_env.close()
        return feedforward_agent("smcspo-ff", env, levels=calibration["levels"])
    paper = np.asarray(SMCSPO.from_env(env).lambda_d, float)
    lam = paper * float(agent.lambda_scale or 1.0)
    if agent.law == "smcspo":
        return SMCSPO.from_env(env, lambda_d=lam, observer=agent.observer or "spo")
    cls = SMC if agent.law == "smc" else CTM
    if agent.observer is None:
        return cls.from_env(env, lambda_d=lam)
    kwargs = {**observer_kwargs(agent.observer, env), "tuning": agent.tuning or "poles"}
    with warnings.catch_warnings():
        # The suite lists every observer under both rules on purpose (as the observer suite
        # does): where "bandwidth" is the same observer as "poles" (SO, SPO, HGO) its point is
        # the same, and the warning that says so would be the suite warning about itself.
        warnings.simplefilter("ignore", TuningWarning)
        return cls.from_env(env, lambda_d=lam, observer=agent.observer, observer_kwargs=kwargs)


def _trained_env(text: str) -> str | None:
    """The env a trained ``--agents`` spec (``residual:PATH``, ``rl:PATH``) was trained on.

    ``None`` for any other spec (it runs on every condition) and for a ``config.json`` that names
    no ``env_id`` (not written by smcspo-train: the policy is tried on every condition).

    Raises:
        ValueError: For a bad spec or an unreadable ``config.json``.
        FileNotFoundError: If the model or its ``config.json`` is missing.
    """
    from smcspo_gym.evaluation.run import TRAINED_PREFIXES, loader, parse_agent

    spec = parse_agent(text)
    if spec.kind not in TRAINED_PREFIXES:
        return None
    return (spec.loader or loader(spec.kind, spec.label)).env_id(spec.path or "")


def _extra(agent: FrontierAgent, condition: FrontierCondition, kwargs: dict[str, Any]) -> Any:
    """An ``--agents`` spec on the condition: ``(env, predictor)``, as ``smcspo-eval`` builds it."""
    from smcspo_gym.evaluation.records import Condition, Run
    from smcspo_gym.evaluation.run import (
        TRAINED_PREFIXES,
        build_agent,
        load_trained_agent,
        parse_agent,
    )

    spec = parse_agent(agent.spec or "")
    if spec.kind in TRAINED_PREFIXES:  # by the RL layer's registered loader (a higher layer)
        return load_trained_agent(spec, condition.env_id, kwargs)
    env = gym.make(condition.env_id, **kwargs, velocity_sensor=spec.needs_velocity)
    plain = {k: v for k, v in condition.options.items()}
    run = Run(Condition.of(condition.env_id, plain), spec, "paper" if spec.classical else None)
    try:
        return build_agent(run, env)
    except BaseException:
        env.close()
        raise


def _row(condition: FrontierCondition, agent: FrontierAgent, traces: list[Trace]) -> dict[str, Any]:
    s = summarise(traces, condition.window_start, condition.samples)
    return {
        "condition": condition.label,
        "env": condition.env_id,
        "agent": agent.label,
        "spec": agent.name,
        "law": agent.law,
        "observer": agent.observer,
        "tuning": agent.tuning,
        "lambda_scale": agent.lambda_scale,
        "classical": agent.classical,
        **s.norms(NORMS),
        **s.per_joint(ROW_METRICS),
        "episodes": len(traces),
        "failures": list(s.failures),
    }


def _task(
    condition: FrontierCondition, chunk: Sequence[FrontierAgent], seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """One task: some agents on one condition (here, or in a spawned worker)."""
    import smcspo_gym  # noqa: F401 - registers the envs in the worker

    return _run_condition(condition, chunk, seeds)


def _unit_call(args: tuple[FrontierCondition, Sequence[FrontierAgent], Sequence[int]]) -> Any:
    return _task(*args)


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished child processes (the workers), s."""
    import resource

    own = time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + children.ru_utime + children.ru_stime


def _with_extras(
    agents: Sequence[FrontierAgent] | None,
    extra: Sequence[str],
    conditions: Sequence[FrontierCondition],
) -> list[FrontierAgent]:
    """The classical agents and the ``--agents`` extras, each extra checked before any episode."""
    chosen = list(classical_agents() if agents is None else agents)
    for spec in extra:  # a bad spec, or a policy for none of the envs, fails before any episode
        agent = FrontierAgent("extra", lambda_scale=None, spec=spec, env_id=_trained_env(spec))
        if not any(agent.runs_on(c) for c in conditions):
            envs = ", ".join(dict.fromkeys(c.env_id for c in conditions))
            raise ValueError(
                f"{spec} was trained on {agent.env_id}; the frontier's conditions run {envs}"
            )
        chosen.append(agent)
    return chosen


def _tasks(
    conditions: Sequence[FrontierCondition],
    chosen: Sequence[FrontierAgent],
    seeds: list[int],
    done: set[tuple[str, str]],
) -> list[tuple[FrontierCondition, list[FrontierAgent], list[int]]]:
    """The tasks still to run: per condition, its missing agents by :data:`AGENTS_PER_TASK`."""
    tasks = []
    for c in conditions:
        todo = [a for a in chosen if a.runs_on(c) and (c.label, a.label) not in done]
        for i in range(0, len(todo), AGENTS_PER_TASK):
            tasks.append((c, todo[i : i + AGENTS_PER_TASK], seeds))
    return tasks


def run_frontier(
    conditions: Sequence[FrontierCondition] = CONDITIONS,
    agents: Sequence[FrontierAgent] | None = None,
    extra: Sequence[str] = (),
    seeds: Sequence[int] = (0,),
    progress: bool = False,
    workers: int = 1,
    rows_file: str | Path | None = None,
    resume: bool = False,
) -> FrontierResult:
    """Run every agent on every condition and mark each condition's Pareto front.

    Args:
        conditions: The panels.
        agents: The classical agents (default :func:`classical_agents`).
        extra: ``smcspo-eval`` agent specs to draw beside them (not in the front).
        seeds: One episode per seed and reference.
        progress: A progress bar on stderr, in agents.
        workers: Processes to run the episodes in (``1``: this one), on
            :class:`~smcspo_gym.evaluation.pool.Pool`; each episode is the same either way, and
            so are the rows and their order. The CPU time counts the workers'.
        rows_file: Where each finished agent's row is kept as it arrives (``frontier-rows.jsonl``
            in ``smcspo-eval``'s ``--out``), or ``None``.
        resume: Keep the rows ``rows_file`` holds (of the same conditions, seeds and version)
            and run only the others; without it the file is started afresh.

    Returns:
        The rows: per condition and agent, its ``error_norm_rms`` (rad), ``torque_step_norm_rms``
        (N*m), their per-joint values (``rms_error``, ``rms_torque_step``), ``torque_norm_rms``,
        the failures, and ``on_front`` (classical agents that completed every episode only).
        The CPU and wall time are this run's (a resumed run's: its own part).

    Raises:
        ValueError: For a bad agent spec, or a ``rows_file`` of another run to resume (before
            any episode runs).
    """
    from tqdm import tqdm

    chosen = _with_extras(agents, extra, conditions)
    seeds = [int(s) for s in seeds]
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    log = RowLog(rows_file, conditions, seeds, resume) if rows_file is not None else None
    kept = log.rows if log is not None else []
    tasks = _tasks(conditions, chosen, seeds, {(r["condition"], r["agent"]) for r in kept})
    cpu, wall = _cpu_seconds(), time.perf_counter()
    rows = list(kept)
    with (
        tqdm(
            total=len(kept) + sum(len(t[1]) for t in tasks),
            initial=len(kept),
            disable=not progress,
            unit="agent",
            desc="frontier",
            dynamic_ncols=True,
        ) as bar,
        Pool(workers) as pool,
    ):
        for _, done in pool.each(_unit_call, tasks):
            if log is not None:
                log.extend(done)
            rows += done
            bar.update(len(done))
    order = {
        (c.label, a.label): (i, j) for i, c in enumerate(conditions) for j, a in enumerate(chosen)
    }
    rows = sorted(
        (r for r in rows if (r["condition"], r["agent"]) in order),
        key=lambda r: order[(r["condition"], r["agent"])],
    )
    mark_front(rows, [c.label for c in conditions])
    return FrontierResult(
        rows, list(conditions), seeds, _cpu_seconds() - cpu, time.perf_counter() - wall
    )


def _run_condition(
    condition: FrontierCondition, chosen: Sequence[FrontierAgent], seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """The rows of ``chosen`` on ``condition``: every reference, every seed."""
    chosen = [agent for agent in chosen if agent.runs_on(condition)]
    base = dict(condition.options)
    envs: dict[tuple[int, bool], gym.Env] = {}
    calibration: dict[str, Any] = {"condition": condition}
    traces: dict[int, list[Trace]] = {i: [] for i in range(len(chosen))}
    try:
        for r, ref in enumerate(condition.references):
            kwargs = base | dict(ref)
            for i, agent in enumerate(chosen):
                if agent.law == "extra":
                    env, predictor = _extra(agent, condition, kwargs)
                    try:
                        traces[i] += [run_episode(env, predictor, s) for s in seeds]
                    finally:
                        env.close()
                    continue
                key = (r, agent.needs_velocity)
                if key not in envs:
                    envs[key] = gym.make(
                        condition.env_id, **kwargs, velocity_sensor=agent.needs_velocity
                    )
                predictor = _predictor(agent, envs[key], calibration)
                traces[i] += [run_episode(envs[key], predictor, s) for s in seeds]
            for key in [k for k in envs if k[0] == r]:
                envs.pop(key).close()
    finally:
        for env in envs.values():
            env.close()
    return [_row(condition, agent, traces[i]) for i, agent in enumerate(chosen)]
