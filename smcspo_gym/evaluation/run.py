"""The baseline evaluation: every agent on every env on the same seeds, and their metrics.

:func:`evaluate` runs agents x envs x seeds and returns an
:class:`~smcspo_gym.evaluation.records.Evaluation`, which holds

- one :class:`~smcspo_gym.evaluation.records.Table` per env and nominal model: per joint the
  RMS and maximum tracking error, the mean error (the DC offset of Section 9), the RMS torque,
  and each agent's ratio of the RMS tracking-error norm to SMCSPO's, all over a window (default
  from 1 s to the end, as the paper's comparison);
- the "paper vs measured" claims built by
  :func:`smcspo_gym.evaluation.claims.paper_claims` (Sections 6-9);
- every episode's :class:`~smcspo_gym.episodes.Trace`, recorded by
  :func:`smcspo_gym.episodes.run_episode` (the one episode loop; its metrics are
  :func:`smcspo_gym.episodes.summarise`, with the error sampled ``"before"`` each torque), from
  which :mod:`smcspo_gym.evaluation.figures` draws the paper's figures.

:mod:`smcspo_gym.evaluation.report` writes it out as ``results.json``, ``results.csv`` and Markdown.

Agents are named by spec strings, each a name of the one registry
:data:`smcspo_gym.agent_names.AGENT_NAMES` (which also says what each needs): ``smcspo``
(SMCSPO, eqs. (21)-(37)), ``smcspo-so`` (the same controller on the sliding observer of eq.
(15)), ``smc`` (eq. (53)), ``ctm`` (eq. (54)), ``smcspo-ff`` (SMCSPO plus a Coulomb feedforward
whose levels one calibration episode identifies) and ``smcspo-ff-oracle`` (the same with the
plant's true levels: an oracle), both opt-in (see :mod:`smcspo_gym.evaluation.calibration`),
and trained policies ``residual:PATH`` or ``rl:PATH``, loaded by the loader the RL layer
registers (:func:`smcspo_gym.agent_names.register_loader`; importing
:mod:`smcspo_gym.rl.policies` does it, and ``smcspo-eval`` does that). Each agent gets the env it
needs: encoders only for SMCSPO (with or without feedforward), a tachometer too
(``velocity_sensor=True``) for SMC and CTM. The laws on an observer are ``LAW:OBSERVER``
(``smc:eso``, ``ctm:dob``, ... for every name of :data:`agents.observers.NAMES`) and ``adrc``
(``ctm:eso``), position-only; a bring-your-own agent is ``MODULE:FACTORY``
(:mod:`smcspo_gym.factories`), built by ``factory(env)`` on the position-only env, or with the
tachometer if its factory has ``velocity_sensor = True``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym import ENV_IDS
from smcspo_gym.agent_names import TRAINED_PREFIXES, loader, lookup  # noqa: F401 (re-export)
from smcspo_gym.episodes import run_episode, summarise
from smcspo_gym.evaluation.claims import claim_runs, paper_claims
from smcspo_gym.evaluation.eq47 import EQ47_PRODUCT, eq47_point, eq47_sweep, eq47_tasks
from smcspo_gym.evaluation.records import (
    BASELINE_AGENTS,
    CLASSICAL_AGENTS,
    FACTORY_KIND,
    FEEDFORWARD_AGENTS,
    OBSERVER_AGENTS,
    AgentSpec,
    Condition,
    Evaluation,
    Run,
    Summary,
    Table,
    Trace,
)

#: Start of the metrics window, s: the paper compares the controllers after the first second.
DEFAULT_WINDOW_START = 1.0


# ---------------------------------------------------------------------------------- agent specs
def parse_agent(text: str) -> AgentSpec:
    """Parse an agent spec, by the one registry of names (:mod:`smcspo_gym.agent_names`).

    Raises:
        ValueError: For an unknown agent name or observer, a ``MODULE:FACTORY`` whose module
            cannot be imported or has no such callable, a model of the other kind
            (``residual:`` naming a pure-RL model, ``rl:`` a residual one), or a trained
            policy whose loader is not registered (see :func:`~smcspo_gym.agent_names.loader`).
        FileNotFoundError: For a trained policy whose model file does not exist.
    """
    entry, arg = lookup(text)
    name = text.strip()
    if entry.kind == "trained":
        kind = name.partition(":")[0]
        return AgentSpec(kind, arg, loader=loader(kind, name))
    if entry.kind == FACTORY_KIND:
        return AgentSpec(FACTORY_KIND, name)
    return AgentSpec(name)


def _build_classical(spec: AgentSpec, env: gym.Env, nominal: str) -> Any:
    if spec.kind in FEEDFORWARD_AGENTS:
        from smcspo_gym.evaluation.calibration import feedforward_agent

        return feedforward_agent(spec.kind, env, nominal)  # smcspo-ff calibrates on env
    cls, kwargs = (
        CLASSICAL_AGENTS.get(spec.kind)
        or BASELINE_AGENTS.get(spec.kind)
        or OBSERVER_AGENTS[spec.kind]
    )
    if spec.kind in OBSERVER_AGENTS:
        from smcspo_gym.evaluation.observers import observer_kwargs

        extra = observer_kwargs(kwargs["observer"], env)  # the Kalman filter's resolution
        kwargs = {**kwargs, "observer_kwargs": extra} if extra else kwargs
    return cls.from_env(env, nominal=nominal, **kwargs)


def load_trained_agent(
    spec: AgentSpec, env_id: str, env_kwargs: dict[str, Any]
) -> tuple[gym.Env, Any]:
    """The env and policy of ``residual:PATH`` or ``rl:PATH``, by the RL layer's loader.

    The frontier suite loads its trained ``--agents`` through this too.
    """
    assert spec.path is not None
    trained_loader = spec.loader or loader(spec.kind, spec.label)
    return trained_loader.load(spec.path, env_id, env_kwargs)


def build_agent(run: Run, env: gym.Env | None = None) -> tuple[gym.Env, Any]:
    """The env (with the agent's sensing) and the predictor of one run, as ``smcspo-eval`` builds.

    A classical agent gets ``env`` if given (it must have the agent's sensing), else a new
    ``gym.make(condition)`` with a tachometer for SMC and CTM (``velocity_sensor=True``,
    eqs. (53)-(54)) and encoders only for SMCSPO; a trained policy loads its own env. The sweeps
    call this too, so both name and build agents alike.

    Raises:
        ValueError: For a bad option value.
        ImportError: For a trained policy without the [rl] extra.
    """
    if run.agent.classical:
        if env is None:
            env = gym.make(
                run.condition.env_id,
                **run.condition.kwargs,
                velocity_sensor=run.agent.needs_velocity,
            )
        assert run.nominal is not None
        return env, _build_classical(run.agent, env, run.nominal)
    if run.agent.kind == FACTORY_KIND:  # bring your own: factory(env) on the position-only env
        from smcspo_gym.factories import build_agent as build_from_factory

        if env is None:  # the tachometer if the factory asks for it (velocity_sensor = True)
            env = gym.make(
                run.condition.env_id,
                **run.condition.kwargs,
                velocity_sensor=run.agent.needs_velocity,
            )
        return env, build_from_factory(run.agent.label, env)
    return load_trained_agent(run.agent, run.condition.env_id, run.condition.kwargs)


# ---------------------------------------------------------------------------------- runs
def sensing_label(env: gym.Env) -> str:
    """What an env's observation measures, as the tables label it.

    ``encoder`` (quantised positions) or ``ideal position`` (``encoder_counts=None``, as on
    SCARA-v0 and Panda-v0), with ``+tachometer`` if the env has one.
    """
    u = env.unwrapped
    ideal = getattr(getattr(u, "encoder", None), "resolution", None) is None
    position = "ideal position" if ideal else "encoder"
    return f"{position}+tachometer" if getattr(u, "velocity_sensor", False) else position


class Runner:
    """Runs each :class:`Run` once over the seeds, reusing envs; results are cached by run."""

    def __init__(self, seeds: Sequence[int], window_start: float) -> None:
        self.seeds = [int(s) for s in seeds]
        self.window_start = float(window_start)
        self._envs: dict[tuple[Condition, bool], gym.Env] = {}
        self._predictors: dict[Run, tuple[gym.Env, Any]] = {}
        self._sensing: dict[Run, str] = {}
        #: The Coulomb levels of each feedforward agent's run (``smcspo-ff``, the oracle).
        self.feedforward_levels: dict[Run, np.ndarray] = {}
        self.traces: dict[Run, list[Trace]] = {}
        self.summaries: dict[Run, Summary] = {}
        #: The runs whose agent raised during an episode: ``{env, agent, nominal, seed, error}``.
        self.errors: dict[Run, dict[str, Any]] = {}

    def env(self, condition: Condition, velocity_sensor: bool = False) -> gym.Env:
        """The (cached) env of a condition; building it checks the options."""
        key = (condition, velocity_sensor)
        if key not in self._envs:
            self._envs[key] = gym.make(
                condition.env_id, **condition.kwargs, velocity_sensor=velocity_sensor
            )
        return self._envs[key]

    def prepare(self, run: Run) -> tuple[gym.Env, Any]:
        """Build (or load) the run's env and predictor, raising on bad input before any episode."""
        if run not in self._predictors:
            own_env = run.agent.classical or run.agent.kind == FACTORY_KIND
            env = self.env(run.condition, run.agent.needs_velocity) if own_env else None
            self._predictors[run] = build_agent(run, env)
            levels = getattr(self._predictors[run][1], "levels", None)
            if levels is not None:
                self.feedforward_levels[run] = np.array(levels)
            self._sensing[run] = sensing_label(self._predictors[run][0])
        return self._predictors[run]

    def execute(
        self,
        runs: Iterable[Run],
        progress: bool = False,
        pool: Any = None,
        also: Sequence[tuple[Callable[[Any], Any], Any, bool]] = (),
    ) -> list[Any] | None:
        """Prepare every run first (so bad input fails fast), then run the episodes.

        An agent that raises during an episode (a NaN or wrongly shaped action, an exception of
        its own) fails its run only: the error, naming the agent, the env and the seed, goes to
        :attr:`errors`, and the other runs go on, as a sweep keeps a failed row.

        With a :class:`~smcspo_gym.evaluation.pool.Pool` of more than one worker, each episode
        (a run and a seed) runs in a worker, which builds the run's env and agent anew
        (:func:`run_one_episode`); the traces are the same, bit for bit, and so are the errors
        (a run's first failing seed).

        ``also`` are more independent tasks ``(fn, arg, early)`` for such a pool (``fn`` a
        module-level function: the eq. (47) sweep's points): they go to the workers in the same
        submission as the episodes, those with ``early`` true before the episodes and the others
        after them, so that no worker waits for a long task left to run alone between two
        batches, and ``[fn(arg) ...]`` is returned in their order. Without such a pool they are
        not run, and ``None`` is returned (the caller runs them).
        """
        todo = [r for r in dict.fromkeys(runs) if r not in self.traces and r not in self.errors]
        for run in todo:
            self.prepare(run)
        if pool is not None and pool.workers > 1:
            episodes = [(run_one_episode, (run, seed)) for run in todo for seed in self.seeds]
            early = [(fn, arg) for fn, arg, first in also if first]
            late = [(fn, arg) for fn, arg, first in also if not first]
            desc = "smcspo-eval episodes" + (" and eq. (47) sweep" if also else "")
            results = pool.map(call_task, early + episodes + late, desc=desc)
            self._collect(todo, results[len(early) : len(early) + len(episodes)])
            firsts = iter(results[: len(early)])
            lasts = iter(results[len(early) + len(episodes) :])
            return [next(firsts if first else lasts) for _, _, first in also]
        self._execute_here(todo, progress)
        return None

    def _collect(self, todo: Sequence[Run], done: Sequence[Trace | Exception]) -> None:
        """File the pool's episodes (``len(self.seeds)`` per run of ``todo``, in order)."""
        for i, run in enumerate(todo):
            mine = done[i * len(self.seeds) : (i + 1) * len(self.seeds)]
            pairs = zip(self.seeds, mine, strict=True)
            failed = [(seed, r) for seed, r in pairs if isinstance(r, Exception)]
            if failed:
                self.errors[run] = _run_error(run, *failed[0])
                continue
            self.traces[run] = mine  # type: ignore[assignment]
            self.summaries[run] = summarise(mine, self.window_start)  # type: ignore[arg-type]

    def _execute_here(self, todo: Sequence[Run], progress: bool) -> None:
        """Run the episodes of ``todo`` in this process, with the runs' prepared envs."""
        from tqdm import tqdm

        with tqdm(
            total=len(todo) * len(self.seeds),
            disable=not progress,
            unit="episode",
            desc="smcspo-eval",
            dynamic_ncols=True,
        ) as bar:
            for run in todo:
                env, predictor = self._predictors[run]
                bar.set_postfix_str(f"{run.condition.env_id} {run.key}", refresh=False)
                traces = []
                for k, seed in enumerate(self.seeds):
                    try:
                        traces.append(run_episode(env, predictor, seed))
                    except Exception as exc:
                        self.errors[run] = _run_error(run, seed, exc)
                        bar.update(len(self.seeds) - k)
                        break
                    bar.update()
                if run in self.errors:
                    continue
                self.traces[run] = traces
                self.summaries[run] = summarise(traces, self.window_start)

    def sensing(self, run: Run) -> str:
        """What a prepared run measured (:func:`sensing_label`)."""
        return self._sensing[run]

    def close(self) -> None:
        """Close every env this runner made or loaded."""
        envs = list(self._envs.values()) + [e for e, _ in self._predictors.values()]
        for env in {id(e): e for e in envs}.values():
            env.close()
        self._envs.clear()
        self._predictors.clear()


def call_task(task: tuple[Callable[[Any], Any], Any]) -> Any:
    """``fn(arg)`` for a task ``(fn, arg)`` of :meth:`Runner.execute` (what a pool worker runs)."""
    fn, arg = task
    return fn(arg)


def run_one_episode(task: tuple[Run, int]) -> Trace | Exception:
    """One episode of a run under a seed, in a fresh env and agent (what a pool worker runs).

    An exception of the episode (not of the env's or agent's making, which the parent has
    checked) is returned, not raised, as :meth:`Runner.execute` records it (as a
    ``RuntimeError`` with the same text if it cannot be pickled).
    """
    import pickle

    from smcspo_gym.sim.simulator import quiet_stdout

    run, seed = task
    with quiet_stdout():
        env, predictor = build_agent(run)
    try:
        return run_episode(env, predictor, seed)
    except Exception as exc:
        try:
            pickle.dumps(exc)
        except Exception:
            return RuntimeError(f"{type(exc).__name__}: {exc}")
        return exc
    finally:
        env.close()


def _run_error(run: Run, seed: int, exc: Exception) -> dict[str, Any]:
    """What :attr:`Runner.errors` records of a run whose episode raised."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    nominal = f" (nominal {run.nominal})" if run.nominal else ""
    return {
        "env": run.condition.env_id,
        "agent": run.agent.label,
        "nominal": run.nominal,
        "seed": int(seed),
        "error": f"agent {run.agent.label!r}{nominal} on {run.condition.env_id}, seed {seed}: "
        f"{type(exc).__name__}: {text}",
    }


# ---------------------------------------------------------------------------------- evaluation
def _env_info(env: gym.Env, condition: Condition) -> dict[str, Any]:
    base = env.unwrapped
    return {
        "options": condition.kwargs,
        "joint_names": list(base.spec_robot.joint_names),
        "control_hz": float(base.control_hz),
        "physics_hz": float(base.physics_hz),
        "episode_seconds": float(base.episode_seconds),
        "nominal_models": sorted(base.nominal_models),
    }


def _checked_specs(
    env_ids: Sequence[str],
    agents: Sequence[str],
    options: Mapping[str, Any] | None,
    seeds: Sequence[int],
    window_start: float,
) -> list[AgentSpec]:
    """The agents' specs, once every input of :func:`evaluate` is checked (its ``Raises``)."""
    from smcspo_gym.envs.options import EnvOptions, env_option_names, unknown_option_message
    from smcspo_gym.envs.robots import ROBOTS

    unknown = sorted(set(options or {}) - set(env_option_names()))
    if unknown:
        raise ValueError(unknown_option_message(unknown[0]))
    specs = [parse_agent(a) for a in agents]
    if not specs:
        raise ValueError("no agents given")
    if not env_ids:
        raise ValueError("no envs given")
    if not seeds:
        raise ValueError("no seeds given")
    bad_seed = next(
        (s for s in seeds if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0),
        None,
    )
    if bad_seed is not None:
        raise ValueError(f"seeds must be integers >= 0, got {bad_seed!r}")
    if not isinstance(window_start, numbers.Real) or not math.isfinite(window_start):
        raise ValueError(f"the metrics window start must be a finite number, got {window_start!r}")
    if window_start < 0:
        raise ValueError(f"the metrics window start must be >= 0 s, got {window_start:g}")
    for env_id in env_ids:
        condition = Condition.of(env_id, options)  # an unknown env id fails before anything runs
        try:  # a bad value is named here, not by gym.make with its whole kwargs dict
            EnvOptions.create(ROBOTS[gym.spec(env_id).kwargs["robot"]], **condition.kwargs)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{env_id}: {exc}") from None
    return specs


def _env_tables(
    runner: Runner,
    env_id: str,
    options: Mapping[str, Any] | None,
    specs: Sequence[AgentSpec],
    nominals: Sequence[str] | None,
    window_start: float,
) -> tuple[dict[str, Any], list[Table]]:
    """One env's info and tables (one per nominal model), its window and models checked."""
    tables: list[Table] = []
    condition = Condition.of(env_id, options)
    env = runner.env(condition)
    info = _env_info(env, condition)
    if window_start >= info["episode_seconds"]:
        raise ValueError(
            f"the metrics window starts at {window_start:g} s but {env_id} episodes last "
            f"{info['episode_seconds']:g} s; pass a smaller window start"
        )
    # The samples are at t_k = k dt, k < episode_seconds / dt: the last one is one control
    # period before the end, and a window after it would hold no sample (NaN metrics).
    steps = max(1, round(info["episode_seconds"] * info["control_hz"]))
    last = (steps - 1) / info["control_hz"]
    if window_start > last + 1e-9:  # the tolerance of records.window_mask
        raise ValueError(
            f"the metrics window starts at {window_start:g} s, after the last control "
            f"step of {env_id} at {last:g} s (episodes of {info['episode_seconds']:g} s "
            f"at {info['control_hz']:g} Hz); pass a smaller window start"
        )
    available = info["nominal_models"]
    chosen = [n for n in (nominals or available) if n in available]
    if not chosen:
        raise ValueError(
            f"{env_id} has none of the nominal models {list(nominals or [])}; "
            f"it has: {', '.join(available)}"
        )
    for i, nominal in enumerate(chosen):
        runs = [Run(condition, s, nominal) for s in specs if s.classical]
        if i == 0:
            runs += [Run(condition, s, None) for s in specs if not s.classical]
        if runs:
            tables.append(Table(condition, nominal, runs))
    return info, tables


def _sweep_tasks(
    tables: Sequence[Table], seed: int, window_start: float
) -> list[tuple[Callable[[Any], Any], Any, bool]]:
    """The eq. (47) sweep's points as :meth:`Runner.execute`'s ``also``, the likely longest early.

    The points from 8x eq. (47)'s product up, where SMCSPO chatters or breaks and the sliding
    observer integrates its nonlinear phase finely (on SCARA-v0 about 3x an 8 s run's episode,
    against a fifth of one for the others), go to the workers before the runs' episodes; the
    others after them.
    """
    tasks = eq47_tasks(tables, seed, window_start)
    return [(eq47_point, t, t[4] >= 8 * EQ47_PRODUCT - 1e-12) for t in tasks]


def evaluate(
    env_ids: Sequence[str] = ENV_IDS,
    agents: Sequence[str] = tuple(CLASSICAL_AGENTS),
    *,
    options: Mapping[str, Any] | None = None,
    seeds: Sequence[int] = (0,),
    nominals: Sequence[str] | None = None,
    window_start: float = DEFAULT_WINDOW_START,
    claims: bool = True,
    progress: bool = False,
    workers: int | None = 1,
) -> Evaluation:
    """Run agents x envs x seeds and check the paper's claims.

    Args:
        env_ids: Env ids, from :data:`smcspo_gym.ENV_IDS`.
        agents: Agent specs (see :func:`parse_agent`).
        options: Env options (``--set``), applied to every env.
        seeds: Reset seeds; each agent runs one episode per seed.
        nominals: Nominal models of the classical agents (``paper``, ``paper+motor``); ``None``
            for every model each env has. Trained policies appear in the first table of an env.
        window_start: Start of the metrics window, s.
        claims: Also run what the paper's claims need (see
            :func:`smcspo_gym.evaluation.claims.claim_runs`) and check them.
        progress: Show a tqdm progress bar on stderr (the episodes, then the eq. (47) sweep).
        workers: Processes that run the episodes (:class:`~smcspo_gym.evaluation.pool.Pool`;
            ``None``: one per available core; 1: all here). The results do not depend on it.

    Raises:
        ValueError: For an unknown env, agent, option or nominal model, a bad option value, a
            negative or non-integer seed, a window start that is negative, not finite or
            after the episodes' end, or fewer than one worker.
        FileNotFoundError: For a missing model file.
    """
    specs = _checked_specs(env_ids, agents, options, seeds, window_start)
    from smcspo_gym.evaluation.pool import Pool

    pool = Pool(workers, progress=progress)
    runner = Runner(seeds, window_start)
    try:
        tables: list[Table] = []
        env_info: dict[str, dict[str, Any]] = {}
        for env_id in dict.fromkeys(env_ids):
            info, env_tables = _env_tables(runner, env_id, options, specs, nominals, window_start)
            env_info[env_id] = info
            tables += env_tables
        planned = [r for t in tables for r in t.runs]
        needed = claim_runs(tables) if claims else []
        also = _sweep_tasks(tables, runner.seeds[0], window_start) if claims else []
        points = runner.execute(planned + needed, progress=progress, pool=pool, also=also)
        if runner.errors:  # keep what finished: the tables without the failed runs
            tables = [
                Table(t.condition, t.nominal, [r for r in t.runs if r not in runner.errors])
                for t in tables
            ]
            tables = [t for t in tables if t.runs]
            # the claims compare given runs: without one of them they cannot be measured
            compared = [r for r in planned if r.agent.classical] + needed
            claims = claims and not any(r in runner.errors for r in compared)
        result = Evaluation(
            tables=tables,
            claims=[],
            runner=runner,
            env_info=env_info,
            seeds=list(runner.seeds),
            window_start=float(window_start),
            agents=[s.label for s in specs],
            errors=list(runner.errors.values()),
        )
        if claims:
            if points is None:  # no pool: the sweep runs here, after the runs
                points = eq47_sweep(tables, runner.seeds[0], window_start, pool=pool)
            result.sweeps["eq47"] = points
            result.claims = paper_claims(result)
        return result
    finally:
        pool.close()
        runner.close()
