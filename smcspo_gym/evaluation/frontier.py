"""The classical frontier (issue 21): ``smcspo-eval --suite frontier``.

Tracking error alone is half the story: a controller that tracks better by chattering is no
better on a real motor. This suite puts every classical controller on the plane of the two
numbers a control engineer weighs, per condition:

- the tracking error, ``Summary.error_norm_rms`` (rad): ``sqrt(mean_k sum_j e_kj^2)``;
- the control activity, ``Summary.torque_step_norm_rms`` (N*m): the RMS of the norm of the torque
  change per control step, ``sqrt(mean_k sum_j (u_kj - u_(k-1)j)^2)``, the first step's change
  counted as 0 (the one definition, :mod:`smcspo_gym.episodes`).

The agents (:func:`classical_agents`): every law of :mod:`agents.controllers` on every observer it
accepts, under both tuning rules where the observer has them, at ``lambda_d`` times each factor of
:data:`LAMBDA_SCALES` (the law's and its observer's poles move together; the robust gain stays
the paper's):

- SMCSPO (eqs. (21)-(37)) on its own observers, the SPO (``smcspo``) and the SO
  (``smcspo-so``); they are designed from ``lambda_d`` by eqs. (39)-(47), no tuning rule;
- SMC (eq. (53)) and CTM (eq. (54)) on the tachometer (``smc``, ``ctm``) and on every observer of
  :data:`agents.observers.NAMES` (``smc:eso``, ``ctm:tde``, ``adrc``, ...: the agent specs of
  ``smcspo-eval``, position-only), under ``"poles"`` and ``"bandwidth"`` (Levant's has no
  bandwidth rule: skipped);
- ``smcspo-ff`` (SMCSPO plus the identified Coulomb feedforward, at the paper's ``lambda_d``),
  the base the residual policies learn on.

Any other agent spec of ``smcspo-eval`` (``--agents``, e.g. ``residual:PATH``) is run on the same
conditions and drawn on the same figure, but not counted in the front.

The Pareto front (:func:`pareto_front`) of a condition is the set of classical points no other
classical point beats on both axes (lower or equal error and activity, one strictly). Below it,
:func:`frontier_error` is the staircase ``min {error_i : activity_i <= a}``: the best error the
classical controllers reach at an activity of at most ``a``. A point lies beyond the frontier when
its error is below ``frontier_error`` at its own activity.

The conditions (:data:`CONDITIONS`): PUMA560-v0 with the Corke Coulomb friction and SCARA-v0,
each on its own (the paper's) reference, one episode per seed, the metrics window from 1 s with
the error sampled before each torque, as ``smcspo-eval``. A condition may also hold several
references (:class:`FrontierCondition` ``references``: env options per reference, e.g. the RL
evaluation's held-out references); their episodes are pooled, as the RL evaluation pools its
held-out set.

Output (:func:`write_frontier`): ``frontier.json``, ``frontier.csv``, ``frontier.md`` and
``frontier.png`` (:func:`plot_frontier`), through :mod:`smcspo_gym.io`.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO
from agents.observers import NAMES as OBSERVER_NAMES
from smcspo_gym.episodes import Samples, Trace, run_episode, summarise
from smcspo_gym.evaluation.observers import TUNING_RULES, law_label, observer_kwargs
from smcspo_gym.io import json_text, write_bytes, write_text

__all__ = [
    "CONDITIONS",
    "LAMBDA_SCALES",
    "FrontierAgent",
    "FrontierCondition",
    "FrontierResult",
    "classical_agents",
    "frontier_error",
    "markdown_frontier",
    "pareto_front",
    "plot_frontier",
    "run_frontier",
    "write_frontier",
]

#: Factors on the paper's ``lambda_d``.
LAMBDA_SCALES = (0.5, 1.0, 2.0)
#: The laws with an observer argument; SMCSPO runs on its own SPO / SO.
OBSERVER_LAWS = ("smc", "ctm")


@dataclass(frozen=True)
class FrontierCondition:
    """One panel of the frontier: an env, its options, and the references its episodes run on.

    Attributes:
        label: Shown in the table and the figure.
        env_id: The env id.
        options: Env options of every episode.
        references: Per reference, env options on top of ``options`` (e.g. ``trajectory``,
            ``payload_kg``); ``({},)``: the env's own reference only.
        window_start: Start of the metrics window, s.
        samples: The error's sampling instants (:func:`smcspo_gym.episodes.summarise`).
    """

    label: str
    env_id: str
    options: Mapping[str, Any] = field(default_factory=dict)
    references: tuple[Mapping[str, Any], ...] = ({},)
    window_start: float = 1.0
    samples: Samples = "before"


#: The suite's default conditions.
CONDITIONS: tuple[FrontierCondition, ...] = (
    FrontierCondition("PUMA560-v0, Corke Coulomb", "PUMA560-v0", {"coulomb_friction": True}),
    FrontierCondition("SCARA-v0", "SCARA-v0", {}),
)


@dataclass(frozen=True)
class FrontierAgent:
    """One point of the plane: a law, its observer, tuning rule and ``lambda_d`` factor.

    Attributes:
        law: ``smcspo``, ``smc``, ``ctm``, ``smcspo-ff``, or ``extra`` (an ``--agents`` spec).
        observer: The observer's name, or ``None`` (the tachometer; SMCSPO: the SPO is ``spo``).
        tuning: ``"poles"``, ``"bandwidth"`` or ``None`` (no rule: SMCSPO, the tachometer).
        lambda_scale: The factor on the paper's ``lambda_d`` (``None`` for an extra agent).
        spec: The ``smcspo-eval`` agent spec of an extra agent.
        env_id: The only env an extra agent runs on (a trained policy: the env its
            ``config.json`` names), or ``None`` for every condition's.
    """

    law: str
    observer: str | None = None
    tuning: str | None = None
    lambda_scale: float | None = 1.0
    spec: str | None = None
    env_id: str | None = None

    def runs_on(self, condition: FrontierCondition) -> bool:
        """Whether the agent has a point on ``condition`` (a trained one: on its own env only)."""
        return self.env_id is None or self.env_id == condition.env_id

    @property
    def classical(self) -> bool:
        """Whether the point counts in the front (every agent but the ``--agents`` extras)."""
        return self.law != "extra"

    @property
    def name(self) -> str:
        """The ``smcspo-eval`` agent spec: ``smcspo``, ``smcspo-so``, ``ctm:tde``, ``adrc``."""
        if self.law == "extra":
            assert self.spec is not None
            return self.spec
        if self.law == "smcspo-ff":
            return "smcspo-ff"
        if self.law == "smcspo":
            return "smcspo" if self.observer == "spo" else "smcspo-so"
        if self.observer is None:
            return self.law
        return law_label(self.law, self.observer)

    @property
    def label(self) -> str:
        """``name``, its tuning rule and ``lambda_d`` factor: ``ctm:tde bandwidth x0.5``."""
        parts = [self.name]
        if self.tuning is not None:
            parts.append(self.tuning)
        if self.lambda_scale is not None and self.law != "smcspo-ff":
            parts.append(f"x{self.lambda_scale:g}")
        return " ".join(parts)

    @property
    def needs_velocity(self) -> bool:
        """SMC and CTM without an observer read the tachometer (eqs. (53)-(54))."""
        if self.law == "extra":
            from smcspo_gym.evaluation.run import parse_agent

            return parse_agent(self.spec or "").needs_velocity
        return self.law in OBSERVER_LAWS and self.observer is None


def classical_agents(
    observers: Sequence[str] = OBSERVER_NAMES,
    tunings: Sequence[str] = TUNING_RULES,
    lambda_scales: Sequence[float] = LAMBDA_SCALES,
    feedforward: bool = True,
) -> list[FrontierAgent]:
    """Every law on every observer it accepts, per tuning rule and ``lambda_d`` factor.

    Combinations an observer does not define (Levant's under ``"bandwidth"``) are left out: see
    :func:`_supports`.
    """
    out: list[FrontierAgent] = []
    for scale in lambda_scales:
        out += [FrontierAgent("smcspo", ob, None, scale) for ob in ("spo", "so") if ob in observers]
        for law in OBSERVER_LAWS:
            out.append(FrontierAgent(law, None, None, scale))
            for ob in observers:
                out += [FrontierAgent(law, ob, t, scale) for t in tunings if _supports(ob, t)]
    if feedforward:
        out.append(FrontierAgent("smcspo-ff", "spo", None, 1.0))
    return out


def _supports(observer: str, tuning: str) -> bool:
    """Whether ``observer`` has the tuning rule ``tuning`` (Levant's has no bandwidth rule)."""
    return not (observer == "levant" and tuning == "bandwidth")


# ---------------------------------------------------------------------------------- the front
def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both axes, by increasing first coordinate.

    A point ``(x, y)`` (activity, error; lower is better on both) is on the front when no other
    point has ``x' <= x`` and ``y' <= y`` with one of them strict. Of identical points the first
    is kept. Points with a coordinate that is not finite are never on the front.
    """
    finite = [i for i, (x, y) in enumerate(points) if math.isfinite(x) and math.isfinite(y)]
    order = sorted(finite, key=lambda i: (points[i][0], points[i][1], i))
    front: list[int] = []
    best = math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def frontier_error(points: Sequence[tuple[float, float]], activity: float) -> float:
    """The best error of the points with activity at most ``activity``: ``min {y : x <= a}``.

    ``inf`` when no point is that calm.
    """
    ys = [y for x, y in points if math.isfinite(x) and math.isfinite(y) and x <= activity]
    return min(ys) if ys else math.inf


# ---------------------------------------------------------------------------------- running
def _predictor(agent: FrontierAgent, env: gym.Env, calibration: dict[str, Any]) -> Any:
    """The agent on ``env`` (whose sensing it must have).

    ``calibration``: ``{"env": the calibration env}``; ``smcspo-ff``'s identified levels are
    kept in it under ``"levels"`` for the condition's other references.
    """
    if agent.law == "smcspo-ff":
        from smcspo_gym.evaluation.calibration import feedforward_agent, identify_coulomb

        if "levels" not in calibration:
            calibration["levels"] = identify_coulomb(calibration["env"]).levels
        return feedforward_agent("smcspo-ff", env, levels=calibration["levels"])
    paper = np.asarray(SMCSPO.from_env(env).lambda_d, float)
    lam = paper * float(agent.lambda_scale or 1.0)
    if agent.law == "smcspo":
        return SMCSPO.from_env(env, lambda_d=lam, observer=agent.observer or "spo")
    cls = SMC if agent.law == "smc" else CTM
    if agent.observer is None:
        return cls.from_env(env, lambda_d=lam)
    kwargs = {**observer_kwargs(agent.observer, env), "tuning": agent.tuning or "poles"}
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
    from smcspo_gym.evaluation.run import TRAINED_PREFIXES, _load_trained, build_agent, parse_agent

    spec = parse_agent(agent.spec or "")
    if spec.kind in TRAINED_PREFIXES:  # by the RL layer's registered loader (a higher layer)
        return _load_trained(spec, condition.env_id, kwargs)
    env = gym.make(condition.env_id, **kwargs, velocity_sensor=spec.needs_velocity)
    plain = {k: v for k, v in condition.options.items()}
    run = Run(Condition.of(condition.env_id, plain), spec, "paper" if spec.classical else None)
    try:
        return build_agent(run, env)
    except BaseException:
        env.close()
        raise


@dataclass
class FrontierResult:
    """What :func:`run_frontier` measured.

    Attributes:
        rows: One dict per condition and agent (see :func:`run_frontier`).
        conditions: The conditions run.
        seeds: The episodes' reset seeds.
        cpu_seconds: CPU time of the process over the run (``time.process_time``), s.
        wall_seconds: Wall time, s.
    """

    rows: list[dict[str, Any]]
    conditions: list[FrontierCondition]
    seeds: list[int]
    cpu_seconds: float
    wall_seconds: float

    def panel(self, label: str) -> list[dict[str, Any]]:
        """The rows of one condition."""
        return [r for r in self.rows if r["condition"] == label]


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
        "error_norm_rms": s.error_norm_rms,
        "torque_step_norm_rms": s.torque_step_norm_rms,
        "torque_norm_rms": s.torque_norm_rms,
        "rms_error": s.rms_error.tolist(),
        "rms_torque_step": s.rms_torque_step.tolist(),
        "episodes": len(traces),
        "failures": list(s.failures),
    }


def _unit(
    condition: FrontierCondition, chunk: Sequence[FrontierAgent], seeds: Sequence[int]
) -> list[dict[str, Any]]:
    """One worker's share: some agents on one condition (run in a spawned process)."""
    import smcspo_gym  # noqa: F401 - registers the envs in the worker

    return _run_condition(condition, chunk, seeds, None)


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished child processes (the workers), s."""
    import resource

    own = time.process_time()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + children.ru_utime + children.ru_stime


def run_frontier(
    conditions: Sequence[FrontierCondition] = CONDITIONS,
    agents: Sequence[FrontierAgent] | None = None,
    extra: Sequence[str] = (),
    seeds: Sequence[int] = (0,),
    progress: bool = False,
    workers: int = 1,
) -> FrontierResult:
    """Run every agent on every condition and mark each condition's Pareto front.

    Args:
        conditions: The panels.
        agents: The classical agents (default :func:`classical_agents`).
        extra: ``smcspo-eval`` agent specs to draw beside them (not in the front).
        seeds: One episode per seed and reference.
        progress: A progress bar on stderr.
        workers: Processes to run the episodes in (``1``: this one). The agents of each
            condition are split into ``workers`` shares; each episode is the same either way,
            and so are the rows and their order. The CPU time counts the workers'.

    Returns:
        The rows: per condition and agent, its ``error_norm_rms`` (rad), ``torque_step_norm_rms``
        (N*m), their per-joint values (``rms_error``, ``rms_torque_step``), ``torque_norm_rms``,
        the failures, and ``on_front`` (classical agents that completed every episode only).

    Raises:
        ValueError: For a bad agent spec (before any episode runs).
    """
    from tqdm import tqdm

    chosen = list(classical_agents() if agents is None else agents)
    for spec in extra:  # a bad spec, or a policy for none of the envs, fails before any episode
        agent = FrontierAgent("extra", lambda_scale=None, spec=spec, env_id=_trained_env(spec))
        if not any(agent.runs_on(c) for c in conditions):
            envs = ", ".join(dict.fromkeys(c.env_id for c in conditions))
            raise ValueError(
                f"{spec} was trained on {agent.env_id}; the frontier's conditions run {envs}"
            )
        chosen.append(agent)
    seeds = [int(s) for s in seeds]
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    cpu, wall = _cpu_seconds(), time.perf_counter()
    rows: list[dict[str, Any]] = []
    if workers == 1:
        total = len(seeds) * sum(
            len(c.references) * sum(a.runs_on(c) for a in chosen) for c in conditions
        )
        with tqdm(total=total, disable=not progress, unit="episode", desc="frontier") as bar:
            for condition in conditions:
                rows += _run_condition(condition, chosen, seeds, bar)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        size = math.ceil(len(chosen) / workers)
        units = [(c, chosen[i : i + size]) for c in conditions for i in range(0, len(chosen), size)]
        units = [(c, chunk) for c, chunk in units if any(a.runs_on(c) for a in chunk)]
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=context) as pool:
            futures = [pool.submit(_unit, c, chunk, seeds) for c, chunk in units]
            with tqdm(total=len(units), disable=not progress, unit="share", desc="frontier") as bar:
                for future in futures:
                    rows += future.result()
                    bar.update()
    for condition in conditions:
        panel = [r for r in rows if r["condition"] == condition.label]
        eligible = [r for r in panel if r["classical"] and not r["failures"]]
        points = [(r["torque_step_norm_rms"], r["error_norm_rms"]) for r in eligible]
        front = {id(eligible[i]) for i in pareto_front(points)}
        for r in panel:
            r["on_front"] = id(r) in front
            r["frontier_error"] = frontier_error(points, r["torque_step_norm_rms"])
    return FrontierResult(
        rows,
        list(conditions),
        seeds,
        _cpu_seconds() - cpu,
        time.perf_counter() - wall,
    )


def _run_condition(
    condition: FrontierCondition, chosen: Sequence[FrontierAgent], seeds: Sequence[int], bar: Any
) -> list[dict[str, Any]]:
    chosen = [agent for agent in chosen if agent.runs_on(condition)]
    base = dict(condition.options)
    envs: dict[tuple[int, bool], gym.Env] = {}
    # smcspo-ff identifies its levels once, on the env's own reference at its default length and
    # without payload (as the RL evaluation's smcspo_ff), and keeps them on every reference.
    drop = ("trajectory", "episode_seconds", "payload_kg")
    calibration_env = gym.make(condition.env_id, **{k: v for k, v in base.items() if k not in drop})
    calibration: dict[str, Any] = {"env": calibration_env}
    traces: dict[int, list[Trace]] = {i: [] for i in range(len(chosen))}
    try:
        for r, ref in enumerate(condition.references):
            kwargs = base | dict(ref)
            for i, agent in enumerate(chosen):
                if bar is not None:
                    bar.set_postfix_str(f"{condition.label} {agent.label}", refresh=False)
                if agent.law == "extra":
                    env, predictor = _extra(agent, condition, kwargs)
                    try:
                        traces[i] += [run_episode(env, predictor, s) for s in seeds]
                    finally:
                        env.close()
                else:
                    key = (r, agent.needs_velocity)
                    if key not in envs:
                        envs[key] = gym.make(
                            condition.env_id, **kwargs, velocity_sensor=agent.needs_velocity
                        )
                    env = envs[key]
                    predictor = _predictor(agent, env, calibration)
                    traces[i] += [run_episode(env, predictor, s) for s in seeds]
                if bar is not None:
                    bar.update(len(seeds))
            for key in [k for k in envs if k[0] == r]:
                envs.pop(key).close()
    finally:
        calibration_env.close()
        for env in envs.values():
            env.close()
    return [_row(condition, agent, traces[i]) for i, agent in enumerate(chosen)]


# ---------------------------------------------------------------------------------- output
def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def to_json(result: FrontierResult, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The frontier.json document (SI units)."""
    from smcspo_gym import __version__

    return {
        "package": "smcspo-gym",
        "version": __version__,
        "units": {
            "error_norm_rms": "rad",
            "torque_step_norm_rms": "N*m (RMS torque change per control step, norm over joints)",
            "torque_norm_rms": "N*m",
            "frontier_error": "rad (best classical error at this activity or less)",
        },
        "seeds": result.seeds,
        "conditions": [
            {
                "label": c.label,
                "env": c.env_id,
                "options": {k: repr(v) for k, v in c.options.items()},
                "references": len(c.references),
                "window_start_s": c.window_start,
                "samples": c.samples,
            }
            for c in result.conditions
        ],
        "rows": [{k: _finite(v) for k, v in r.items()} for r in result.rows],
        "cpu_seconds": round(result.cpu_seconds, 2),
        "wall_seconds": round(result.wall_seconds, 2),
        **(extra or {}),
    }


CSV_FIELDS = (
    "condition",
    "agent",
    "spec",
    "law",
    "observer",
    "tuning",
    "lambda_scale",
    "classical",
    "on_front",
    "error_norm_rms_rad",
    "torque_step_norm_rms_Nm",
    "torque_norm_rms_Nm",
    "frontier_error_rad",
    "failures",
)


def to_csv(result: FrontierResult) -> str:
    """frontier.csv: one row per condition and agent (SI units)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for r in result.rows:
        writer.writerow(
            {
                "condition": r["condition"],
                "agent": r["agent"],
                "spec": r["spec"],
                "law": r["law"],
                "observer": r["observer"] or "",
                "tuning": r["tuning"] or "",
                "lambda_scale": "" if r["lambda_scale"] is None else f"{r['lambda_scale']:g}",
                "classical": r["classical"],
                "on_front": r["on_front"],
                "error_norm_rms_rad": f"{r['error_norm_rms']:.6e}",
                "torque_step_norm_rms_Nm": f"{r['torque_step_norm_rms']:.6e}",
                "torque_norm_rms_Nm": f"{r['torque_norm_rms']:.6e}",
                "frontier_error_rad": f"{r['frontier_error']:.6e}",
                "failures": len(r["failures"]),
            }
        )
    return buf.getvalue()


def markdown_frontier(result: FrontierResult) -> str:
    """Per condition: the front, then the extras with their distance to it."""
    out: list[str] = []
    for c in result.conditions:
        panel = result.panel(c.label)
        out.append(f"### {c.label}: the classical Pareto front\n")
        out.append("| agent | RMS error (mrad) | RMS torque change / step (N*m) |")
        out.append("|---|---:|---:|")
        front = sorted((r for r in panel if r["on_front"]), key=lambda r: r["torque_step_norm_rms"])
        for r in front:
            out.append(
                f"| {r['agent']} | {1e3 * r['error_norm_rms']:.3f} | "
                f"{r['torque_step_norm_rms']:.4g} |"
            )
        failed = [r["agent"] for r in panel if r["failures"]]
        out.append(
            f"\n{len(panel)} agents, {sum(r['classical'] for r in panel)} classical, "
            f"{len(front)} on the front"
            + (f"; ended early (not in the front): {', '.join(failed)}" if failed else "")
            + "\n"
        )
        extras = [r for r in panel if not r["classical"]]
        if extras:
            out.append(
                "| agent | RMS error (mrad) | RMS torque change / step (N*m) | "
                "frontier's error at its activity (mrad) | beyond the frontier |"
            )
            out.append("|---|---:|---:|---:|---|")
            for r in extras:
                fe = r["frontier_error"]
                beyond = r["error_norm_rms"] < fe
                out.append(
                    f"| {r['agent']} | {1e3 * r['error_norm_rms']:.3f} | "
                    f"{r['torque_step_norm_rms']:.4g} | "
                    f"{'-' if not math.isfinite(fe) else f'{1e3 * fe:.3f}'} | "
                    f"{'yes' if beyond else 'no'} |"
                )
            out.append("")
    return "\n".join(out)


def plot_frontier(result: FrontierResult, path: str | Path) -> Path:
    """frontier.png: per condition, RMS error against RMS torque change per step, log axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(result.conditions)
    fig, axes = plt.subplots(1, n, figsize=(6.4 * n, 5.2), squeeze=False)
    colours = {
        "smcspo": "tab:blue",
        "smc": "tab:orange",
        "ctm": "tab:green",
        "smcspo-ff": "tab:purple",
        "extra": "tab:red",
    }
    markers = {0.5: "v", 1.0: "o", 2.0: "^"}
    for ax, c in zip(axes[0], result.conditions, strict=True):
        panel = [r for r in result.panel(c.label) if not r["failures"]]
        seen: set[str] = set()
        for r in panel:
            x, y = r["torque_step_norm_rms"], 1e3 * r["error_norm_rms"]
            if not (math.isfinite(x) and math.isfinite(y) and x > 0 and y > 0):
                continue
            law = r["law"]
            label = {"extra": "other agents"}.get(law, law) if law not in seen else None
            seen.add(law)
            if law == "extra":
                ax.plot(x, y, "*", ms=14, color=colours[law], mec="k", label=None)
                ax.annotate(
                    Path(r["spec"]).parent.name or r["spec"],
                    (x, y),
                    fontsize=7,
                    xytext=(4, 4),
                    textcoords="offset points",
                )
                continue
            ax.plot(
                x,
                y,
                markers.get(r["lambda_scale"], "o"),
                color=colours[law],
                alpha=0.7,
                ms=5,
                label=label,
                mfc="none" if r["tuning"] == "bandwidth" else None,
            )
        front = sorted((r for r in panel if r["on_front"]), key=lambda r: r["torque_step_norm_rms"])
        if front:
            xs = [r["torque_step_norm_rms"] for r in front]
            ys = [1e3 * r["error_norm_rms"] for r in front]
            # The staircase: the best error at an activity of at most x.
            sx, sy = [xs[0]], [ys[0]]
            for x, y in zip(xs[1:], ys[1:], strict=True):
                sx += [x, x]
                sy += [sy[-1], y]
            sx.append(xs[-1] * 3)
            sy.append(ys[-1])
            ax.plot(sx, sy, "k-", lw=1.2, label="classical Pareto front")
            for r, x, y in zip(front, xs, ys, strict=True):
                ax.annotate(
                    r["agent"], (x, y), fontsize=6, xytext=(3, -9), textcoords="offset points"
                )
        if any(r["law"] == "extra" for r in panel):
            ax.plot([], [], "*", ms=10, color=colours["extra"], mec="k", label="--agents")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("RMS torque change per control step, N*m (norm over joints)")
        ax.set_ylabel("RMS tracking error, mrad (norm over joints)")
        ax.set_title(c.label, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.text(
        0.01,
        0.01,
        "marker: v x0.5, o x1, ^ x2 the paper's lambda_d; hollow: bandwidth tuning",
        fontsize=7,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    out = Path(path)
    write_bytes(out, buf.getvalue())
    return out


def write_frontier(
    result: FrontierResult,
    out_dir: str | Path,
    extra: Mapping[str, Any] | None = None,
    figure: bool = True,
) -> list[Path]:
    """Write frontier.csv, frontier.md, frontier.png (if ``figure``), then frontier.json."""
    out = Path(out_dir)
    doc = json_text(to_json(result, extra), path=out / "frontier.json")
    write_text(out / "frontier.csv", to_csv(result))
    write_text(out / "frontier.md", markdown_frontier(result) + "\n")
    files = [out / "frontier.json", out / "frontier.csv", out / "frontier.md"]
    if figure:
        files.append(plot_frontier(result, out / "frontier.png"))
    write_text(out / "frontier.json", doc)
    return files
