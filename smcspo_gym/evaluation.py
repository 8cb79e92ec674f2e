"""The baseline evaluation: every agent on every env on the same seeds, metrics and paper claims.

:func:`evaluate` runs agents x envs x seeds and returns an :class:`Evaluation`, which holds

- one :class:`Table` per env and nominal model: per joint the RMS and maximum tracking error,
  the mean error (the DC offset of Section 9), the RMS torque, and each agent's ratio of the RMS
  tracking-error norm to SMCSPO's, all over a window (default from 1 s to the end, as the
  paper's comparison);
- the "paper vs measured" :class:`Claim` list built by :func:`paper_claims` (Sections 6-9);
- every episode's :class:`Trace`, from which :mod:`smcspo_gym.figures` draws the paper's figures.

:func:`write_results` writes ``results.json`` and ``results.csv`` atomically (a temporary file in
the same folder, then :func:`os.replace`), so a failed or interrupted run never leaves a
half-written file behind.

Agents are named by spec strings: ``smcspo`` (SMCSPO, eqs. (21)-(37)), ``smcspo-so`` (the same
controller on the sliding observer of eq. (15)), ``smc`` (eq. (53)), ``ctm`` (eq. (54)), and
trained policies ``residual:PATH`` or ``rl:PATH``, loaded by
:func:`smcspo_gym.policies.load_trained`. Each agent gets the env it needs: encoders only for
SMCSPO, a tachometer too (``velocity_sensor=True``) for SMC and CTM.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import CTM, SMC, SMCSPO
from smcspo_gym import ENV_IDS, __version__
from smcspo_gym.robots import ROBOTS

#: The paper's classical agents: spec -> (controller class, ``from_env`` keywords).
CLASSICAL_AGENTS: dict[str, tuple[type, dict[str, Any]]] = {
    "smcspo": (SMCSPO, {}),
    "smcspo-so": (SMCSPO, {"observer": "so"}),
    "smc": (SMC, {}),
    "ctm": (CTM, {}),
}
#: Prefixes of trained-policy specs, ``PREFIX:PATH``.
TRAINED_PREFIXES = ("residual", "rl")
#: Start of the metrics window, s: the paper compares the controllers after the first second.
DEFAULT_WINDOW_START = 1.0
#: The reference agent of the ratio column.
REFERENCE_AGENT = "smcspo"


# ---------------------------------------------------------------------------------- agent specs
@dataclass(frozen=True)
class AgentSpec:
    """A parsed agent spec.

    Attributes:
        kind: ``smcspo``, ``smcspo-so``, ``smc``, ``ctm``, ``residual`` or ``rl``.
        path: Model file of a trained policy, else ``None``.
    """

    kind: str
    path: str | None = None

    @property
    def label(self) -> str:
        """The spec as written: ``smcspo`` or ``residual:PATH``."""
        return self.kind if self.path is None else f"{self.kind}:{self.path}"

    @property
    def classical(self) -> bool:
        """Whether this is one of the paper's controllers (built from a nominal model)."""
        return self.kind in CLASSICAL_AGENTS

    @property
    def needs_velocity(self) -> bool:
        """SMC and CTM use the tachometer, eqs. (53)-(54); SMCSPO uses positions only."""
        return self.kind in ("smc", "ctm")


def parse_agent(text: str) -> AgentSpec:
    """Parse an agent spec (see the module docstring).

    Raises:
        ValueError: For an unknown agent name.
        FileNotFoundError: For a trained policy whose model file does not exist.
    """
    name = text.strip()
    if name in CLASSICAL_AGENTS:
        return AgentSpec(name)
    kind, sep, path = name.partition(":")
    if sep and kind in TRAINED_PREFIXES and path:
        if not Path(path).exists():
            raise FileNotFoundError(f"model file not found for agent {name!r}: {path}")
        return AgentSpec(kind, path)
    known = ", ".join([*CLASSICAL_AGENTS, *(f"{p}:PATH" for p in TRAINED_PREFIXES)])
    raise ValueError(f"unknown agent {text!r}; agents are: {known}")


def _build_classical(spec: AgentSpec, env: gym.Env, nominal: str) -> Any:
    cls, kwargs = CLASSICAL_AGENTS[spec.kind]
    return cls.from_env(env, nominal=nominal, **kwargs)


def _load_trained(spec: AgentSpec, env_id: str, env_kwargs: dict[str, Any]) -> tuple[gym.Env, Any]:
    try:
        from smcspo_gym.policies import load_trained
    except ImportError as exc:
        raise ImportError(
            f"agent {spec.label!r} needs smcspo_gym.policies and the [rl] extra "
            f"(pip install '.[rl]'): {exc}"
        ) from exc
    return load_trained(spec.path, env_id, env_kwargs)


# ------------------------------------------------------------------------- transfer functions
def poly_pole(lambda_d: float, order: int) -> np.ndarray:
    """Coefficients of ``(p + lambda_d)^order``, highest power first."""
    return np.poly(np.full(order, -float(lambda_d)))


def tf_spo_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (45): ``x2~(p) / Psi(p) = -p (p + 3 lambda_d) / (p + lambda_d)^3`` (SPO)."""
    return -np.array([1.0, 3.0 * lambda_d, 0.0]), poly_pole(lambda_d, 3)


def tf_so_velocity_error(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (46), SO: ``x2~/Psi = -(p + 3 lambda_d) / (p^2 + 3 lambda_d p + 3 lambda_d^2)``.

    Its DC gain, ``1 / lambda_d``, normalises Fig. 3.
    """
    lam = float(lambda_d)
    return -np.array([1.0, 3.0 * lam]), np.array([1.0, 3.0 * lam, 3.0 * lam * lam])


def tf_smcspo_sliding(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (48): ``s(p) / Psi(p) = p (p^2 + 5 lambda_d p + 10 lambda_d^2) / (p + lambda_d)^4``."""
    lam = float(lambda_d)
    return np.array([1.0, 5.0 * lam, 10.0 * lam * lam, 0.0]), poly_pole(lam, 4)


def tf_smc_sliding(lambda_d: float) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (50): ``s(p) / Psi(p) = 1 / (p + lambda_d)`` (SMC with full state feedback)."""
    return np.array([1.0]), poly_pole(lambda_d, 1)


def magnitude(tf: tuple[np.ndarray, np.ndarray], omega: np.ndarray | float) -> np.ndarray:
    """``|G(j omega)|`` of a transfer function ``(num, den)``."""
    jw = 1j * np.asarray(omega, dtype=float)
    return np.abs(np.polyval(tf[0], jw) / np.polyval(tf[1], jw))


def filter_response(tf: tuple[np.ndarray, np.ndarray], u: np.ndarray, dt: float) -> np.ndarray:
    """The output of ``tf`` driven by samples ``u`` held over each period (zero-order hold).

    This is how Section 8 predicts ``x2~`` and ``s``: the recorded ``Psi`` fed through eqs. (45)
    and (48). ``u[k]`` is the perturbation averaged over ``[t_k, t_k+1]``, so the output at
    ``t_k`` is ``scipy.signal.lsim(..., interp=False)`` evaluated at the sample times.
    """
    from scipy import signal

    u = np.asarray(u, dtype=float)
    if u.size < 2:
        return np.zeros_like(u)
    t = np.arange(u.size) * dt
    _, y, _ = signal.lsim(signal.lti(*tf), u, t, interp=False)
    return np.asarray(y, dtype=float).reshape(u.shape)


def crossover(
    tf_a: Callable[[float], tuple[np.ndarray, np.ndarray]],
    tf_b: Callable[[float], tuple[np.ndarray, np.ndarray]],
    low: float,
    high: float,
) -> float:
    """The normalised frequency ``omega / lambda_d`` in ``[low, high]`` where ``|a| = |b|``."""
    from scipy.optimize import brentq

    a, b = tf_a(1.0), tf_b(1.0)
    return float(brentq(lambda x: math.log(magnitude(a, x) / magnitude(b, x)), low, high))


# ---------------------------------------------------------------------------------- episodes
@dataclass
class Trace:
    """One episode, sampled at the control instants ``t_k = k dt`` (arrays of shape (T, n)).

    Attributes:
        time: ``t_k`` (the env's ``info["time"]``), s.
        q, qd: True joint angles (rad) and velocities (rad/s) at ``t_k``.
        q_ref, qd_ref: The reference at ``t_k``.
        torque: Torque applied over ``[t_k, t_k+1]``, N*m.
        perturbation: True ``Psi`` of eq. (2) averaged over ``[t_k, t_k+1]``, rad/s^2.
        qd_hat: The agent's velocity estimate at ``t_k`` (right after ``predict``), or ``None``.
        s_hat: The agent's estimated sliding function, eq. (31), or ``None``.
        lambda_d: The agent's pole location per joint, rad/s, or ``None``.
        seed: The reset seed.
        failure: ``info["failure"]`` if the episode terminated early, else ``None``.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    torque: np.ndarray
    perturbation: np.ndarray
    qd_hat: np.ndarray | None
    s_hat: np.ndarray | None
    lambda_d: np.ndarray | None
    seed: int
    failure: str | None = None

    @property
    def error(self) -> np.ndarray:
        """Tracking error ``q - q_ref``, rad."""
        return self.q - self.q_ref

    @property
    def dt(self) -> float:
        """Control period, s."""
        return float(self.time[1] - self.time[0]) if len(self.time) > 1 else math.nan


def run_episode(env: gym.Env, predictor: Any, seed: int) -> Trace:
    """Run one episode of ``predictor`` (SB3's ``predict`` protocol) on ``env`` from ``seed``.

    Every control step is recorded, also when one action spans several (a wrapper that lists
    them in ``info["step_infos"]``, as :class:`~smcspo_gym.wrappers.ResidualAction` does).
    """
    obs, info = env.reset(seed=seed)
    if callable(getattr(predictor, "reset", None)):
        predictor.reset()
    keys = ("time", "q", "qd", "q_ref", "qd_ref")
    states: dict[str, list[Any]] = {k: [info[k]] for k in keys}  # at t_0, t_1, ...
    steps: dict[str, list[Any]] = {"torque": [], "perturbation": []}  # over [t_k, t_k+1]
    qd_hat: list[np.ndarray] = []
    s_hat: list[np.ndarray] = []
    state, start, failure = None, True, None
    while True:
        action, state = predictor.predict(
            obs, state=state, episode_start=np.array([start]), deterministic=True
        )
        start = False
        estimate = getattr(predictor, "estimate", None)
        if estimate is not None:
            qd_hat.append(np.array(estimate.qd_hat, dtype=float))
            s_hat.append(np.array(estimate.s_hat, dtype=float))
        obs, _, terminated, truncated, info = env.step(action)
        for step in info.get("step_infos", (info,)):
            for k in keys:
                states[k].append(step[k])
            for k in steps:
                steps[k].append(step[k])
        if terminated or truncated:
            failure = info.get("failure") if terminated else None
            break
    count = len(steps["torque"])
    arrays = {k: np.array(v[:count], dtype=float) for k, v in {**states, **steps}.items()}
    n = arrays["q"].shape[1]
    lam = getattr(predictor, "lambda_d", None)
    every_step = len(qd_hat) == count  # estimates line up with the control steps
    return Trace(
        **arrays,
        qd_hat=np.array(qd_hat) if every_step and qd_hat else None,
        s_hat=np.array(s_hat) if every_step and s_hat else None,
        lambda_d=None if lam is None else np.broadcast_to(np.asarray(lam, float), (n,)).copy(),
        seed=int(seed),
        failure=failure,
    )


# ---------------------------------------------------------------------------------- metrics
@dataclass(frozen=True)
class Summary:
    """Metrics of one agent on one condition over the window, pooled over seeds (SI units).

    Attributes:
        rms_error: RMS of ``q - q_ref`` per joint, rad.
        max_error: Maximum of ``|q - q_ref|`` per joint, rad.
        mean_error: Mean of ``q - q_ref`` per joint (the DC offset), rad.
        rms_torque: RMS torque per joint, N*m.
        rms_torque_step: RMS of the torque change between control steps per joint, N*m: the
            control activity that velocity noise causes (Section 9).
        error_norm_rms: RMS of the tracking-error norm ``||q - q_ref||``, rad.
        velocity_error_rms: RMS of ``x2~ = qd_hat - qd`` per joint (rad/s), for observer agents.
        samples: Samples in the window, over all seeds.
        failures: ``info["failure"]`` of each episode that ended early.
    """

    rms_error: np.ndarray
    max_error: np.ndarray
    mean_error: np.ndarray
    rms_torque: np.ndarray
    rms_torque_step: np.ndarray
    error_norm_rms: float
    velocity_error_rms: np.ndarray | None
    samples: int
    failures: tuple[str, ...]


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=0)) if len(x) else np.full(x.shape[1:], np.nan)


def window_mask(trace: Trace, start: float) -> np.ndarray:
    """Samples with ``t_k >= start`` (s)."""
    return trace.time >= start - 1e-9


def summarise(traces: Sequence[Trace], window_start: float) -> Summary:
    """Pool the windowed samples of several episodes into a :class:`Summary`."""
    n = traces[0].q.shape[1]

    def pool(get: Callable[[Trace], np.ndarray | None]) -> np.ndarray:
        parts = []
        for tr in traces:
            value = get(tr)
            if value is not None:
                parts.append(value[window_mask(tr, window_start)])
        return np.concatenate(parts) if parts else np.zeros((0, n))

    err = pool(lambda tr: tr.error)
    torque = pool(lambda tr: tr.torque)
    steps = pool(lambda tr: np.vstack([np.zeros((1, n)), np.diff(tr.torque, axis=0)]))
    has_estimate = all(tr.qd_hat is not None for tr in traces)
    x2 = pool(lambda tr: tr.qd_hat - tr.qd) if has_estimate else None  # type: ignore[operator]
    return Summary(
        rms_error=_rms(err),
        max_error=np.max(np.abs(err), axis=0) if len(err) else np.full(n, np.nan),
        mean_error=np.mean(err, axis=0) if len(err) else np.full(n, np.nan),
        rms_torque=_rms(torque),
        rms_torque_step=_rms(steps),
        error_norm_rms=float(np.sqrt(np.mean(np.sum(err * err, axis=1)))) if len(err) else math.nan,
        velocity_error_rms=None if x2 is None else _rms(x2),
        samples=len(err),
        failures=tuple(tr.failure for tr in traces if tr.failure),
    )


# ---------------------------------------------------------------------------------- runs
def _frozen(value: Any) -> Any:
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_frozen(v) for v in value)
    if isinstance(value, Mapping):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    return value


@dataclass(frozen=True)
class Condition:
    """An env id and its options, hashable. Build with :meth:`of`."""

    env_id: str
    options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def of(cls, env_id: str, options: Mapping[str, Any] | None = None) -> Condition:
        """The canonical condition: unset or ``None`` ``coulomb_friction`` is the robot's default.

        Raises:
            ValueError: For an env id that is not one of :data:`smcspo_gym.ENV_IDS`.
        """
        if env_id not in ENV_IDS:
            raise ValueError(f"unknown env {env_id!r}; envs are: {', '.join(ENV_IDS)}")
        opts = dict(options or {})
        if opts.get("coulomb_friction") is None:
            robot = gym.spec(env_id).kwargs["robot"]
            opts["coulomb_friction"] = ROBOTS[robot].coulomb_default
        return cls(env_id, tuple(sorted((k, _frozen(v)) for k, v in opts.items())))

    @property
    def kwargs(self) -> dict[str, Any]:
        """The options as ``gym.make`` keywords."""
        return dict(self.options)

    def with_options(self, **changes: Any) -> Condition:
        """The same env with some options changed."""
        return Condition.of(self.env_id, {**self.kwargs, **changes})


@dataclass(frozen=True)
class Run:
    """One agent on one condition (over all seeds); ``nominal`` is ``None`` for trained policies."""

    condition: Condition
    agent: AgentSpec
    nominal: str | None

    @property
    def key(self) -> str:
        """The agent's key in a table: the spec, with ``[nominal]`` unless it is ``paper``."""
        if self.nominal in (None, "paper"):
            return self.agent.label
        return f"{self.agent.label}[{self.nominal}]"


class Runner:
    """Runs each :class:`Run` once over the seeds, reusing envs; results are cached by run."""

    def __init__(self, seeds: Sequence[int], window_start: float) -> None:
        self.seeds = [int(s) for s in seeds]
        self.window_start = float(window_start)
        self._envs: dict[tuple[Condition, bool], gym.Env] = {}
        self._predictors: dict[Run, tuple[gym.Env, Any]] = {}
        self._sensing: dict[Run, str] = {}
        self.traces: dict[Run, list[Trace]] = {}
        self.summaries: dict[Run, Summary] = {}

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
            if run.agent.classical:
                env = self.env(run.condition, run.agent.needs_velocity)
                assert run.nominal is not None
                self._predictors[run] = (env, _build_classical(run.agent, env, run.nominal))
            else:
                self._predictors[run] = _load_trained(
                    run.agent, run.condition.env_id, run.condition.kwargs
                )
            tachometer = getattr(self._predictors[run][0].unwrapped, "velocity_sensor", False)
            self._sensing[run] = "encoder+tachometer" if tachometer else "encoder"
        return self._predictors[run]

    def execute(self, runs: Iterable[Run], progress: bool = False) -> None:
        """Prepare every run first (so bad input fails fast), then run the episodes."""
        from tqdm import tqdm

        todo = [r for r in dict.fromkeys(runs) if r not in self.traces]
        for run in todo:
            self.prepare(run)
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
                for seed in self.seeds:
                    traces.append(run_episode(env, predictor, seed))
                    bar.update()
                self.traces[run] = traces
                self.summaries[run] = summarise(traces, self.window_start)

    def sensing(self, run: Run) -> str:
        """What a prepared run measured: encoders, plus the tachometer if its env has one."""
        return self._sensing[run]

    def close(self) -> None:
        """Close every env this runner made or loaded."""
        envs = list(self._envs.values()) + [e for e, _ in self._predictors.values()]
        for env in {id(e): e for e in envs}.values():
            env.close()
        self._envs.clear()
        self._predictors.clear()


# ---------------------------------------------------------------------------------- evaluation
@dataclass
class Table:
    """One env and nominal model: a row per agent."""

    condition: Condition
    nominal: str
    runs: list[Run]


@dataclass
class Claim:
    """One "paper vs measured" line.

    Attributes:
        id: Stable identifier, e.g. ``order_of_magnitude/no_coulomb/paper``.
        section: Where the paper makes the claim.
        statement: The claim, in the paper's terms.
        condition: The env condition measured.
        paper: The paper's figure.
        measured: The measured figure, formatted.
        reproduced: ``True``/``False``, or ``None`` if it could not be measured.
        values: The numbers behind ``measured`` (SI units), for results.json.
    """

    id: str
    section: str
    statement: str
    condition: str
    paper: str
    measured: str
    reproduced: bool | None
    values: dict[str, Any] = field(default_factory=dict)


@dataclass
class Evaluation:
    """Everything a run of :func:`evaluate` produced."""

    tables: list[Table]
    claims: list[Claim]
    runner: Runner
    env_info: dict[str, dict[str, Any]]
    seeds: list[int]
    window_start: float
    agents: list[str]

    def summary(self, run: Run) -> Summary:
        """The metrics of a run."""
        return self.runner.summaries[run]

    def traces(self, run: Run) -> list[Trace]:
        """The episodes of a run."""
        return self.runner.traces[run]

    def find(self, env_id: str, agent: str, nominal: str | None = None) -> Run | None:
        """The run of ``agent`` in the table of ``env_id`` and ``nominal`` (default: the first)."""
        for table in self.tables:
            if table.condition.env_id == env_id and nominal in (None, table.nominal):
                for run in table.runs:
                    if run.agent.label == agent:
                        return run
        return None

    def ratio(self, run: Run, table: Table) -> float | None:
        """``run``'s RMS error norm over SMCSPO's in the same table (``None`` without SMCSPO)."""
        ref = next((r for r in table.runs if r.agent.kind == REFERENCE_AGENT), None)
        if ref is None:
            return None
        return self.summary(run).error_norm_rms / self.summary(ref).error_norm_rms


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
        claims: Also run what the paper's claims need (see :func:`claim_runs`) and check them.
        progress: Show a tqdm progress bar on stderr.

    Raises:
        ValueError: For an unknown env, agent, option or nominal model, a bad option value, or a
            window that starts after the episodes end.
        FileNotFoundError: For a missing model file.
    """
    from smcspo_gym.options import env_option_names

    unknown = sorted(set(options or {}) - set(env_option_names()))
    if unknown:
        raise ValueError(
            f"unknown env option {unknown[0]!r}; options are: {', '.join(env_option_names())}"
        )
    specs = [parse_agent(a) for a in agents]
    if not specs:
        raise ValueError("no agents given")
    if not env_ids:
        raise ValueError("no envs given")
    if not seeds:
        raise ValueError("no seeds given")
    for env_id in env_ids:
        Condition.of(env_id)  # an unknown env id fails before anything runs
    runner = Runner(seeds, window_start)
    try:
        tables: list[Table] = []
        env_info: dict[str, dict[str, Any]] = {}
        for env_id in dict.fromkeys(env_ids):
            condition = Condition.of(env_id, options)
            env = runner.env(condition)
            info = _env_info(env, condition)
            if window_start >= info["episode_seconds"]:
                raise ValueError(
                    f"the metrics window starts at {window_start:g} s but {env_id} episodes last "
                    f"{info['episode_seconds']:g} s; pass a smaller window start"
                )
            env_info[env_id] = info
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
        planned = [r for t in tables for r in t.runs]
        if claims:
            planned += claim_runs(tables)
        runner.execute(planned, progress=progress)
        result = Evaluation(
            tables=tables,
            claims=[],
            runner=runner,
            env_info=env_info,
            seeds=list(runner.seeds),
            window_start=float(window_start),
            agents=[s.label for s in specs],
        )
        if claims:
            result.claims = paper_claims(result)
        return result
    finally:
        runner.close()


# ---------------------------------------------------------------------------------- claims
#: The Coulomb friction levels of the order-of-magnitude claim (``coulomb_friction`` values).
COULOMB_LEVELS: dict[str, tuple[Any, str]] = {
    "no_coulomb": (False, "no Coulomb friction (Assumption 1 holds)"),
    "coulomb_3Nm": (3.0, "Coulomb 3 N*m, the paper's assumed bound"),
    "coulomb_corke": (True, "Coulomb at the Corke levels"),
}
_PUMA = "PUMA560-v0"
_SCARA = "SCARA-v0"
_COMPARED = ("smcspo", "smc", "ctm")


def _main_tables(tables: Sequence[Table], env_id: str) -> list[Table]:
    return [t for t in tables if t.condition.env_id == env_id]


def claim_runs(tables: Sequence[Table]) -> list[Run]:
    """The runs :func:`paper_claims` needs beyond the tables, given the tables' conditions.

    - PUMA: SMCSPO, SMC and CTM at each level of :data:`COULOMB_LEVELS`, for each nominal model
      of the tables (Section 9, the order-of-magnitude claim measured three ways);
    - each env's first table: SMCSPO and SMCSPO on the SO (eqs. (45)/(46)), SMC and CTM.
    """
    runs: list[Run] = []
    for table in _main_tables(tables, _PUMA):
        for level, _ in COULOMB_LEVELS.values():
            cond = table.condition.with_options(coulomb_friction=level)
            runs += [Run(cond, AgentSpec(a), table.nominal) for a in _COMPARED]
    for env_id in (_PUMA, _SCARA):
        for table in _main_tables(tables, env_id)[:1]:
            runs += [
                Run(table.condition, AgentSpec(a), table.nominal)
                for a in ("smcspo", "smcspo-so", "smc", "ctm")
            ]
    return runs


ORDER_OF_MAGNITUDE = (
    "SMCSPO's overall tracking accuracy is at least one order of magnitude better than SMC's "
    "and CTM's"
)


def _order_of_magnitude(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA):
        for name, (level, label) in COULOMB_LEVELS.items():
            cond = table.condition.with_options(coulomb_friction=level)
            s = {a: ev.summary(Run(cond, AgentSpec(a), table.nominal)) for a in _COMPARED}
            ratios = {a: s[a].error_norm_rms / s["smcspo"].error_norm_rms for a in ("smc", "ctm")}
            worst = min(ratios.values())
            out.append(
                Claim(
                    id=f"order_of_magnitude/{name}/{table.nominal}",
                    section="Sec. 9, Figs. 11-13",
                    statement=ORDER_OF_MAGNITUDE,
                    condition=f"PUMA, {label}, nominal '{table.nominal}'",
                    paper=">= 10x",
                    measured=f"{ratios['smc']:.1f}x vs SMC, {ratios['ctm']:.1f}x vs CTM",
                    reproduced=bool(worst >= 10.0),
                    values={
                        "ratio_vs_smc": ratios["smc"],
                        "ratio_vs_ctm": ratios["ctm"],
                        "error_norm_rms": {a: s[a].error_norm_rms for a in _COMPARED},
                        "coulomb_friction": level,
                        "nominal": table.nominal,
                    },
                )
            )
    return out


def _smc_vs_ctm(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        diffs = {}
        for name, (level, _) in COULOMB_LEVELS.items():
            cond = table.condition.with_options(coulomb_friction=level)
            smc = ev.summary(Run(cond, AgentSpec("smc"), table.nominal)).error_norm_rms
            ctm = ev.summary(Run(cond, AgentSpec("ctm"), table.nominal)).error_norm_rms
            diffs[name] = abs(smc - ctm) / ctm
        worst = max(diffs.values())
        out.append(
            Claim(
                id="smc_equals_ctm",
                section="Sec. 9, Figs. 11-12",
                statement="The results of CTM and SMC are almost identical",
                condition=f"PUMA, all three Coulomb levels, nominal '{table.nominal}'",
                paper="almost identical",
                measured=f"RMS error norms differ by at most {100 * worst:.1f} %",
                reproduced=bool(worst <= 0.20),
                values={"relative_difference": diffs},
            )
        )
    return out


#: ``|mean error| / RMS error`` from which an error counts as carrying a DC offset: the mean then
#: holds at least 9 % of the error power.
DC_OFFSET_FRACTION = 0.3


def _dc_offset(ev: Evaluation) -> list[Claim]:
    """The mean error as a fraction of the RMS error, per joint: 1 for a pure offset, 0 for none."""
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        s = {a: ev.summary(Run(table.condition, AgentSpec(a), table.nominal)) for a in _COMPARED}
        frac = {a: np.abs(s[a].mean_error) / s[a].rms_error for a in _COMPARED}

        def describe(names: Sequence[str], s: dict[str, Summary] = s, frac: Any = frac) -> str:
            return "; ".join(
                f"{a.upper()} mean "
                + "/".join(f"{1e3 * v:.2f}" for v in s[a].mean_error)
                + " mrad, |mean|/RMS "
                + "/".join(f"{v:.2f}" for v in frac[a])
                for a in names
            )

        condition = f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'"
        values = {
            "mean_error": {a: s[a].mean_error.tolist() for a in _COMPARED},
            "mean_over_rms": {a: frac[a].tolist() for a in _COMPARED},
            "threshold": DC_OFFSET_FRACTION,
        }
        section = "Sec. 9, Figs. 11-13"
        out.append(
            Claim(
                id="dc_offset/smc_ctm",
                section=section,
                statement="CTM and SMC errors carry a DC offset in every joint (gravity)",
                condition=condition,
                paper="offset in all the CTM and SMC plots",
                measured=describe(("smc", "ctm"))
                + f" (offset if |mean|/RMS >= {DC_OFFSET_FRACTION})",
                reproduced=all(bool(np.all(frac[a] >= DC_OFFSET_FRACTION)) for a in ("smc", "ctm")),
                values=values,
            )
        )
        out.append(
            Claim(
                id="dc_offset/smcspo",
                section=section + "; eq. (48) has a zero at p = 0",
                statement="SMCSPO's errors carry no DC offset",
                condition=condition,
                paper="no offset",
                measured=describe(("smcspo",)) + f" (none if |mean|/RMS < {DC_OFFSET_FRACTION})",
                reproduced=bool(np.all(frac["smcspo"] < DC_OFFSET_FRACTION)),
                values=values,
            )
        )
    return out


def _condition_label(condition: Condition) -> str:
    level = condition.kwargs.get("coulomb_friction")
    for value, label in COULOMB_LEVELS.values():
        if level == value and type(level) is type(value):
            return label
    return f"coulomb_friction={level}"


def _env_label(condition: Condition) -> str:
    if condition.env_id == _SCARA:
        return "SCARA, Section 8"
    return f"PUMA, {_condition_label(condition)}"


def analytic_claims() -> list[Claim]:
    """The claims of Figs. 3 and 4, from eqs. (45), (46), (48) and (50) alone."""
    x_cross = crossover(tf_spo_velocity_error, tf_so_velocity_error, 0.05, 2.0)
    omega = np.logspace(-3, 0, 400) * 0.999 * x_cross
    worst_below = float(
        np.max(
            magnitude(tf_spo_velocity_error(1.0), omega)
            / magnitude(tf_so_velocity_error(1.0), omega)
        )
    )
    s_cross = crossover(tf_smcspo_sliding, tf_smc_sliding, 0.01, 0.5)
    omega = np.logspace(-1, 2, 600)
    gap = 20 * np.log10(
        magnitude(tf_smcspo_sliding(1.0), omega) / magnitude(tf_smc_sliding(1.0), omega)
    )
    gap_max, gap_at = float(np.max(gap)), float(omega[np.argmax(gap)])
    return [
        Claim(
            id="spo_vs_so/analytic",
            section="Sec. 6, Fig. 3, eqs. (45)-(46)",
            statement="SPO attenuates the perturbation more than SO up to about 0.4 lambda_d",
            condition="analytic",
            paper="omega/lambda_d ~ 0.4",
            measured=f"|45| = |46| at omega/lambda_d = {x_cross:.3f}; |45|/|46| < 1 below it",
            reproduced=bool(abs(x_cross - 0.4) <= 0.05 and worst_below < 1.0),
            values={"crossover_omega_over_lambda": x_cross},
        ),
        Claim(
            id="smcspo_vs_smc/analytic",
            section="Sec. 7, Fig. 4, eqs. (48), (50)",
            statement="SMCSPO attenuates s more than full-state SMC up to 0.1 lambda_d; above, "
            "SMC is better by at most about 10 dB",
            condition="analytic",
            paper="crossover 0.1 lambda_d, gap ~10 dB",
            measured=f"crossover at omega/lambda_d = {s_cross:.3f}, largest gap {gap_max:.1f} dB "
            f"at {gap_at:.2f}",
            reproduced=bool(abs(s_cross - 0.1) <= 0.02 and abs(gap_max - 10.0) <= 2.5),
            values={
                "crossover_omega_over_lambda": s_cross,
                "max_gap_db": gap_max,
                "max_gap_at_omega_over_lambda": gap_at,
            },
        ),
    ]


def _observer_claims(ev: Evaluation) -> list[Claim]:
    out = []
    for env_id in (_SCARA, _PUMA):
        for table in _main_tables(ev.tables, env_id)[:1]:
            spo = Run(table.condition, AgentSpec("smcspo"), table.nominal)
            so = Run(table.condition, AgentSpec("smcspo-so"), table.nominal)
            measured = ev.summary(spo).velocity_error_rms / ev.summary(so).velocity_error_rms
            predicted = _predicted_so_ratio(ev.traces(spo), ev.traces(so), ev.window_start)
            out.append(
                Claim(
                    id=f"spo_vs_so/{env_id}",
                    section="Sec. 6, eqs. (45)-(46)",
                    statement="SPO estimates velocity better than SO for Psi below 0.4 lambda_d",
                    condition=_env_label(table.condition),
                    paper="RMS x2~ ratio SPO/SO < 1",
                    measured="RMS x2~ SPO/SO per joint "
                    + "/".join(f"{v:.3f}" for v in measured)
                    + " (eqs. 45/46 on the recorded Psi: "
                    + "/".join(f"{v:.3f}" for v in predicted)
                    + ")",
                    reproduced=bool(np.all(measured < 1.0)),
                    values={
                        "measured_ratio": measured.tolist(),
                        "predicted_ratio": predicted.tolist(),
                    },
                )
            )
    return out


def _predicted_so_ratio(spo: Sequence[Trace], so: Sequence[Trace], start: float) -> np.ndarray:
    def rms(traces: Sequence[Trace], tf: Callable[[float], Any]) -> np.ndarray:
        parts = []
        for tr in traces:
            y = np.column_stack(
                [
                    filter_response(tf(lam), tr.perturbation[:, j], tr.dt)
                    for j, lam in enumerate(tr.lambda_d)  # type: ignore[arg-type]
                ]
            )
            parts.append(y[window_mask(tr, start)])
        return _rms(np.concatenate(parts))

    return rms(spo, tf_spo_velocity_error) / rms(so, tf_so_velocity_error)


def prediction_mismatch(trace: Trace, start: float) -> dict[str, np.ndarray]:
    """Section 8: relative RMS mismatch of actual vs predicted ``x2~`` (45) and ``s`` (48).

    The true sliding function is ``s = (qd - qd_ref) + c (q - q_ref)`` with ``c = lambda_d``,
    eq. (43). Returns per-joint ``RMS(actual - predicted) / RMS(actual)`` over ``t >= start``.
    """
    actual, predicted = transfer_function_check(trace)
    mask = window_mask(trace, start)
    return {k: _rms(actual[k][mask] - predicted[k][mask]) / _rms(actual[k][mask]) for k in actual}


def transfer_function_check(trace: Trace) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Actual and predicted ``x2~`` (eq. (45)) and ``s`` (eq. (48)) of an SMCSPO episode."""
    if trace.qd_hat is None or trace.lambda_d is None:
        raise ValueError("the trace has no observer estimate: it is not an SMCSPO episode")
    lam = trace.lambda_d
    actual = {
        "x2": trace.qd_hat - trace.qd,
        "s": (trace.qd - trace.qd_ref) + lam * (trace.q - trace.q_ref),
    }
    predicted = {
        name: np.column_stack(
            [
                filter_response(tf(lam[j]), trace.perturbation[:, j], trace.dt)
                for j in range(len(lam))
            ]
        )
        for name, tf in (("x2", tf_spo_velocity_error), ("s", tf_smcspo_sliding))
    }
    return actual, predicted


def _section8_claims(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _SCARA)[:1]:
        trace = ev.traces(Run(table.condition, AgentSpec("smcspo"), table.nominal))[0]
        mismatch = prediction_mismatch(trace, ev.window_start)
        for key, eq, fig in (("x2", "45", "7"), ("s", "48", "8")):
            m = mismatch[key]
            out.append(
                Claim(
                    id=f"eq{eq}_prediction",
                    section=f"Sec. 8, Fig. {fig}, eq. ({eq})",
                    statement=f"Eq. ({eq}) fed with the actual Psi predicts the actual "
                    + ("velocity estimation error" if key == "x2" else "sliding function"),
                    condition="SCARA, Section 8",
                    paper="curves coincide after the filter transient",
                    measured="relative RMS mismatch per joint "
                    + "/".join(f"{100 * v:.2f} %" for v in m),
                    reproduced=bool(np.all(m < 0.05)),
                    values={"relative_rms_mismatch": m.tolist()},
                )
            )
    return out


def _control_activity(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        s = {a: ev.summary(Run(table.condition, AgentSpec(a), table.nominal)) for a in _COMPARED}
        step = {a: s[a].rms_torque_step for a in _COMPARED}
        less = all(np.all(step["smcspo"] < step[a]) for a in ("smc", "ctm"))
        out.append(
            Claim(
                id="control_activity",
                section="Sec. 9, Figs. 11(b)-13(b)",
                statement="SMCSPO achieves better performance with less control activity (no "
                "tachometer ripple in its feedback)",
                condition=f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'",
                paper="less control activity",
                measured="RMS torque change per step (N*m) per joint: "
                + "; ".join(
                    f"{a.upper()} " + "/".join(f"{v:.3g}" for v in step[a]) for a in _COMPARED
                ),
                reproduced=bool(less),
                values={
                    "rms_torque_step": {a: step[a].tolist() for a in _COMPARED},
                    "rms_torque": {a: s[a].rms_torque.tolist() for a in _COMPARED},
                },
            )
        )
    return out


def velocity_reversals(trace: Trace) -> list[np.ndarray]:
    """Per joint, the times (s) where the reference velocity changes sign."""
    out = []
    for j in range(trace.qd_ref.shape[1]):
        v = trace.qd_ref[:, j]
        idx = np.flatnonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0) + 1
        out.append(trace.time[idx])
    return out


def _reversal_peaks(ev: Evaluation) -> list[Claim]:
    out = []
    for table in _main_tables(ev.tables, _PUMA)[:1]:
        trace = ev.traces(Run(table.condition, AgentSpec("smcspo"), table.nominal))[0]
        mask = window_mask(trace, ev.window_start)
        lag = []
        for j, times in enumerate(velocity_reversals(trace)):
            t_peak = trace.time[mask][np.argmax(np.abs(trace.error[mask, j]))]
            before = times[times <= t_peak + 1e-9]
            lag.append(float(t_peak - before[-1]) if len(before) else math.nan)
        out.append(
            Claim(
                id="peaks_at_reversals",
                section="Sec. 9, Fig. 13",
                statement="SMCSPO's peak errors occur where the velocity changes sign",
                condition=f"PUMA, {_condition_label(table.condition)}, nominal '{table.nominal}'",
                paper="peaks at the reversals",
                measured="peak |error| after the last reversal by (s) "
                + "/".join(f"{v:.2f}" for v in lag)
                + " (within 0.5 s counts)",
                reproduced=None if any(map(math.isnan, lag)) else all(v <= 0.5 for v in lag),
                values={"peak_after_reversal_s": lag},
            )
        )
    return out


def paper_claims(ev: Evaluation) -> list[Claim]:
    """Every "paper vs measured" claim that the evaluated envs allow (see :func:`claim_runs`)."""
    return [
        *_order_of_magnitude(ev),
        *_smc_vs_ctm(ev),
        *_dc_offset(ev),
        *analytic_claims(),
        *_observer_claims(ev),
        *_section8_claims(ev),
        *_control_activity(ev),
        *_reversal_peaks(ev),
    ]


# ---------------------------------------------------------------------------------- output
def _clean(value: Any) -> Any:
    """JSON-safe: arrays to lists, non-finite floats to ``None``."""
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def to_json(ev: Evaluation, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The results.json document (SI units: rad, N*m)."""
    envs: dict[str, Any] = {}
    for table in ev.tables:
        env_id = table.condition.env_id
        entry = envs.setdefault(env_id, {**ev.env_info[env_id], "agents": {}})
        names = entry["joint_names"]
        for run in table.runs:
            s = ev.summary(run)
            entry["agents"][run.key] = {
                "agent": run.agent.label,
                "nominal": run.nominal,
                "sensing": ev.runner.sensing(run),
                "error_norm_rms": s.error_norm_rms,
                "ratio_vs_smcspo": ev.ratio(run, table),
                "episodes": [
                    {"seed": tr.seed, "steps": len(tr.time), "failure": tr.failure}
                    for tr in ev.traces(run)
                ],
                "joints": {
                    name: {
                        "rms_error": s.rms_error[j],
                        "max_error": s.max_error[j],
                        "mean_error": s.mean_error[j],
                        "rms_torque": s.rms_torque[j],
                    }
                    for j, name in enumerate(names)
                },
            }
    doc = {
        "package": "smcspo-gym",
        "version": __version__,
        "units": {
            "rms_error": "rad",
            "max_error": "rad",
            "mean_error": "rad",
            "rms_torque": "N*m",
            "error_norm_rms": "rad",
        },
        "seeds": ev.seeds,
        "agents": ev.agents,
        "window": {"start_s": ev.window_start, "end": "episode end"},
        "envs": envs,
        "claims": [
            {
                "id": c.id,
                "section": c.section,
                "statement": c.statement,
                "condition": c.condition,
                "paper": c.paper,
                "measured": c.measured,
                "reproduced": c.reproduced,
                "values": c.values,
            }
            for c in ev.claims
        ],
        **(extra or {}),
    }
    return _clean(doc)


CSV_FIELDS = (
    "env",
    "nominal",
    "agent",
    "sensing",
    "joint",
    "rms_error_rad",
    "max_error_rad",
    "mean_error_rad",
    "rms_torque_Nm",
    "error_norm_rms_rad",
    "ratio_vs_smcspo",
    "episodes",
    "failures",
)


def to_csv(ev: Evaluation) -> str:
    """results.csv: one row per env, nominal model, agent and joint (SI units)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    for table in ev.tables:
        names = ev.env_info[table.condition.env_id]["joint_names"]
        for run in table.runs:
            s = ev.summary(run)
            ratio = ev.ratio(run, table)
            for j, name in enumerate(names):
                writer.writerow(
                    {
                        "env": table.condition.env_id,
                        "nominal": run.nominal or "",
                        "agent": run.agent.label,
                        "sensing": ev.runner.sensing(run),
                        "joint": name,
                        "rms_error_rad": f"{s.rms_error[j]:.6e}",
                        "max_error_rad": f"{s.max_error[j]:.6e}",
                        "mean_error_rad": f"{s.mean_error[j]:.6e}",
                        "rms_torque_Nm": f"{s.rms_torque[j]:.6e}",
                        "error_norm_rms_rad": f"{s.error_norm_rms:.6e}",
                        "ratio_vs_smcspo": "" if ratio is None else f"{ratio:.4f}",
                        "episodes": len(ev.traces(run)),
                        "failures": len(s.failures),
                    }
                )
    return buf.getvalue()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_results(
    ev: Evaluation, out_dir: str | Path, extra: Mapping[str, Any] | None = None
) -> list[Path]:
    """Write results.csv, then results.json, into ``out_dir``, each atomically.

    results.json is written last, so its presence means the whole run completed.
    """
    out = Path(out_dir)
    doc = json.dumps(to_json(ev, extra), indent=2, allow_nan=False) + "\n"
    table = to_csv(ev)
    write_atomic(out / "results.csv", table)
    write_atomic(out / "results.json", doc)
    return [out / "results.json", out / "results.csv"]


# ---------------------------------------------------------------------------------- markdown
def _row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def markdown_tables(ev: Evaluation) -> str:
    """One Markdown table per env and nominal model: errors in mrad, torques in N*m."""
    blocks = []
    for table in ev.tables:
        env_id = table.condition.env_id
        info = ev.env_info[env_id]
        names = [f"j{j + 1}" for j in range(len(info["joint_names"]))]
        opts = ", ".join(f"{k}={v}" for k, v in table.condition.options)
        head = (
            f"### {env_id}, nominal model '{table.nominal}'\n\n"
            f"{opts}; seeds {ev.seeds}; window {ev.window_start:g}-"
            f"{info['episode_seconds']:g} s; control {info['control_hz']:g} Hz. "
            "e = q - q_d (true q), u = torque; error ratio = RMS of ||e|| over SMCSPO's.\n"
        )
        cols = [
            "agent",
            "sensing",
            *(f"RMS e {n} (mrad)" for n in names),
            *(f"max e {n} (mrad)" for n in names),
            *(f"RMS u {n} (N*m)" for n in names),
            "error ratio vs SMCSPO",
        ]
        lines = [head, _row(cols), _row(["---"] * 2 + ["---:"] * (len(cols) - 2))]
        for run in table.runs:
            s = ev.summary(run)
            ratio = ev.ratio(run, table)
            label = run.agent.label + (" (failed: " + s.failures[0] + ")" if s.failures else "")
            lines.append(
                _row(
                    [
                        label,
                        ev.runner.sensing(run),
                        *(f"{1e3 * v:.3f}" for v in s.rms_error),
                        *(f"{1e3 * v:.3f}" for v in s.max_error),
                        *(f"{v:.2f}" for v in s.rms_torque),
                        "-" if ratio is None else f"{ratio:.2f}",
                    ]
                )
            )
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"


def markdown_claims(ev: Evaluation) -> str:
    """The "paper vs measured" table."""
    lines = [
        "### Paper vs measured\n",
        _row(["claim", "where", "condition", "paper", "measured", "reproduced"]),
        _row(["---"] * 6),
    ]
    for c in ev.claims:
        verdict = {True: "yes", False: "**no**", None: "not measured"}[c.reproduced]
        lines.append(_row([c.statement, c.section, c.condition, c.paper, c.measured, verdict]))
    return "\n".join(lines) + "\n"
