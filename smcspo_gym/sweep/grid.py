"""A sweep's spec (envs x agents x conditions x seeds), from the command line or TOML, validated.

:class:`SweepSpec` is what defines a sweep's rows: the env ids, the agents (named as in
``smcspo-eval``, plus ``package.module:factory``), the grid axes (any env option of
:data:`smcspo_gym.envs.options.OPTIONS` that ``--set`` accepts, each with a list of values),
the fixed options, the seeds, the classical agents' nominal model and the metrics window.
:meth:`SweepSpec.cells` checks every value before any work: each cell's options go through
``EnvOptions.create(robot_spec, **options)``, the one validation of the env, so a new env
option is sweepable as soon as it is in the table.

Values on the command line are read by :func:`smcspo_gym.envs.options.parse_value` (numbers,
``true``/``false``, ``none``, lists); a grid axis is ``name=v1,v2,...``, where commas inside
brackets stay with their value (``coulomb_friction=[1,2,3],false``).
"""

from __future__ import annotations

import itertools
import math
import numbers
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from smcspo_gym import ALL_ENV_IDS, __version__
from smcspo_gym.envs.options import EnvOptions, env_option_names, parse_value
from smcspo_gym.envs.robots import ROBOTS, RobotSpec
from smcspo_gym.evaluation.run import DEFAULT_WINDOW_START
from smcspo_gym.sweep.agent_specs import resolve_agent
from smcspo_gym.sweep.cells import Cell, cell_key

__all__ = [
    "DEFAULT_NOMINAL",
    "SPEC_KEYS",
    "SweepSpec",
    "load_toml",
    "parse_axis",
    "robot_of",
    "split_values",
    "value_text",
]

#: The classical agents' nominal model in a sweep unless another is chosen.
DEFAULT_NOMINAL = "paper"
#: Keys a TOML spec may hold: those of the sweep itself, then how to run and draw it.
SPEC_KEYS = (
    "env",
    "agents",
    "grid",
    "set",
    "seeds",
    "nominal",
    "window_start",
    "out",
    "backend",
    "workers",
    "address",
    "episode_timeout",
    "baseline",
    "heatmap",
)


# ---------------------------------------------------------------------------------- values
def split_values(text: str) -> list[str]:
    """Split ``v1,v2,...`` at the commas outside brackets and quotes."""
    parts: list[str] = []
    depth, quote, current = 0, "", []
    for char in text:
        if quote:
            quote = "" if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth -= 1
        elif char == "," and depth == 0:
            parts.append("".join(current))
            current = []
            continue
        current.append(char)
    parts.append("".join(current))
    return [p.strip() for p in parts]


def parse_axis(text: str) -> tuple[str, list[Any]]:
    """``name=v1,v2,...`` as ``(name, [values])``.

    Raises:
        ValueError: For an item without ``=``, or an empty value.
    """
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ValueError(f"--grid expects name=value1,value2,..., got {text!r}")
    items = split_values(values)
    if any(not item for item in items):
        raise ValueError(f"--grid {name}: empty value in {values!r}")
    return name, [parse_value(item) for item in items]


def _plain(value: Any) -> Any:
    """A value as JSON holds it (tuples and numpy arrays as lists, numpy scalars as Python)."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def value_text(value: Any) -> str:
    """A condition value as written in the tables: JSON (``true``, ``2``, ``[1.0, 2.0]``)."""
    import json

    return json.dumps(_plain(value))


# ---------------------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class SweepSpec:
    """What defines a sweep's rows (stored as ``sweep.json``; a rerun must match it).

    Attributes:
        envs: Env ids.
        agents: Agent specs as written.
        grid: Grid axes in order: ``(option, values)``.
        fixed: Options applied to every cell (``--set``).
        seeds: Reset seeds.
        nominal: The classical agents' nominal model (the default, ``"paper"``, means an arm's
            own first model on an arm that has no ``"paper"`` model, such as the Panda's
            ``"rigid"``).
        window_start: Start of the metrics window, s.
    """

    envs: tuple[str, ...]
    agents: tuple[str, ...]
    grid: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    fixed: tuple[tuple[str, Any], ...] = ()
    seeds: tuple[int, ...] = (0,)
    nominal: str = DEFAULT_NOMINAL
    window_start: float = DEFAULT_WINDOW_START

    @classmethod
    def build(
        cls,
        envs: Iterable[str],
        agents: Iterable[str],
        grid: Mapping[str, Sequence[Any]] | Iterable[tuple[str, Sequence[Any]]] = (),
        fixed: Mapping[str, Any] | None = None,
        seeds: Iterable[int] = (0,),
        nominal: str = DEFAULT_NOMINAL,
        window_start: float = DEFAULT_WINDOW_START,
    ) -> SweepSpec:
        """A spec from plain values; checks the shapes (:meth:`cells` checks the values)."""
        items = list(grid.items()) if isinstance(grid, Mapping) else list(grid)
        axes: list[tuple[str, tuple[Any, ...]]] = []
        for name, values in items:
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
                values = [values]
            axes.append((str(name), tuple(_plain(v) for v in values)))
        if isinstance(envs, str):
            envs = [envs]
        if isinstance(agents, str):
            agents = [agents]
        return cls(
            envs=tuple(envs),
            agents=tuple(agents),
            grid=tuple(axes),
            fixed=tuple((str(k), _plain(v)) for k, v in (fixed or {}).items()),
            seeds=tuple(seeds),
            nominal=nominal,
            window_start=window_start,
        )

    @property
    def axes(self) -> list[str]:
        """The grid's option names, in order."""
        return [name for name, _ in self.grid]

    @property
    def condition_columns(self) -> list[str]:
        """The options that are columns of the tables: the grid axes, then the fixed options."""
        return [*self.axes, *(name for name, _ in self.fixed)]

    def to_json(self) -> dict[str, Any]:
        """The spec as stored in ``sweep.json`` (with the package version, part of every key)."""
        return {
            "version": __version__,
            "envs": list(self.envs),
            "agents": list(self.agents),
            "grid": [[name, list(values)] for name, values in self.grid],
            "set": [[name, value] for name, value in self.fixed],
            "seeds": list(self.seeds),
            "nominal": self.nominal,
            "window_start": self.window_start,
        }

    # ------------------------------------------------------------------------- validation
    def _check_shapes(self) -> None:
        if not self.envs:
            raise ValueError("no envs given")
        for env_id in self.envs:
            if env_id not in ALL_ENV_IDS:
                raise ValueError(f"unknown env {env_id!r}; envs are: {', '.join(ALL_ENV_IDS)}")
        if not self.agents:
            raise ValueError("no agents given")
        if len(set(self.agents)) != len(self.agents):
            raise ValueError(f"an agent is given twice: {list(self.agents)}")
        if not self.seeds:
            raise ValueError("no seeds given")
        for seed in self.seeds:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ValueError(f"seeds must be integers >= 0, got {seed!r}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"a seed is given twice: {list(self.seeds)}")
        ws = self.window_start
        if isinstance(ws, bool) or not isinstance(ws, numbers.Real) or not math.isfinite(ws):
            raise ValueError(f"the metrics window start must be a finite number, got {ws!r}")
        if ws < 0:
            raise ValueError(f"the metrics window start must be >= 0 s, got {ws:g}")
        if not isinstance(self.nominal, str):
            raise ValueError(f"the nominal model must be a name, got {self.nominal!r}")
        allowed = env_option_names()
        seen: set[str] = set()
        for name, values in [*self.grid, *((n, (v,)) for n, v in self.fixed)]:
            if name not in allowed:
                raise ValueError(
                    f"unknown env option {name!r} (or one the sweep may not set); "
                    f"options are: {', '.join(allowed)}"
                )
            if name in seen:
                raise ValueError(f"option {name!r} is given twice (grid axis or --set)")
            seen.add(name)
            if not values:
                raise ValueError(f"grid axis {name!r} has no values")
            texts = [value_text(v) for v in values]
            if len(set(texts)) != len(texts):
                raise ValueError(f"grid axis {name!r} has a value twice: {list(values)}")

    def conditions(self) -> list[dict[str, Any]]:
        """Every combination of the grid's values, with the fixed options (grid order)."""
        names = self.axes
        combos = itertools.product(*(values for _, values in self.grid))
        return [{**dict(zip(names, combo)), **dict(self.fixed)} for combo in combos]

    def cells(self) -> list[Cell]:
        """Every cell of the sweep, each value checked first.

        Raises:
            ValueError: For an unknown env, agent, option or nominal model, a bad value (type
                or range, as ``EnvOptions.create`` refuses it, naming the cell), a bad seed, or
                a metrics window after an episode's last control step.
            FileNotFoundError: For a missing model file.
        """
        self._check_shapes()
        agents = {label: resolve_agent(label) for label in self.agents}
        conditions = self.conditions()
        cells: list[Cell] = []
        for env_id in self.envs:
            spec = robot_of(env_id)
            env_nominal = self.nominal
            if any(a.classical for a in agents.values()):
                models = list(spec.nominal_models(spec))
                if env_nominal == DEFAULT_NOMINAL and env_nominal not in models:
                    # An arm without the paper's model (the Panda): its own default, the first.
                    env_nominal = models[0]
                if env_nominal not in models:
                    raise ValueError(
                        f"{env_id} has no nominal model {self.nominal!r}; it has: "
                        f"{', '.join(models)}"
                    )
            for options in conditions:
                resolved = {
                    sensing: _validated(env_id, spec, options, sensing, self.window_start)
                    for sensing in {a.velocity_sensor for a in agents.values()}
                }
                for agent in agents.values():
                    env_options = resolved[agent.velocity_sensor]
                    nominal = env_nominal if agent.classical else None
                    for seed in self.seeds:
                        key = cell_key(
                            __version__,
                            env_id,
                            env_options,
                            agent.label,
                            nominal,
                            int(seed),
                            float(self.window_start),
                            agent.model,
                        )
                        cells.append(
                            Cell(
                                key=key,
                                env_id=env_id,
                                agent=agent.label,
                                nominal=nominal,
                                options=dict(options),
                                seed=int(seed),
                                window_start=float(self.window_start),
                                columns={k: value_text(v) for k, v in options.items()},
                                episode_seconds=float(env_options["episode_seconds"]),
                            )
                        )
        seen: dict[str, Cell] = {}
        for cell in cells:
            twin = seen.setdefault(cell.key, cell)
            if twin is not cell:
                raise ValueError(
                    f"two cells are the same episode ({twin.columns} and {cell.columns} resolve "
                    "to the same options): give each grid value once"
                )
        return cells


def robot_of(env_id: str) -> RobotSpec:
    """The RobotSpec behind an env id."""
    return ROBOTS[gym.spec(env_id).kwargs["robot"]]


def _validated(
    env_id: str, spec: RobotSpec, options: Mapping[str, Any], sensing: bool, window_start: float
) -> dict[str, Any]:
    """The resolved options of one cell (``EnvOptions.create``), or a ValueError naming it."""
    where = ", ".join(f"{k}={value_text(v)}" for k, v in options.items()) or "default options"
    try:
        opts = EnvOptions.create(spec, **options, velocity_sensor=sensing)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{env_id} with {where}: {exc}") from None
    steps = opts.max_episode_steps
    last = (steps - 1) / opts.control_hz
    if window_start > last + 1e-9:
        raise ValueError(
            f"{env_id} with {where}: the metrics window starts at {window_start:g} s, after the "
            f"last control step at {last:g} s (episodes of {opts.episode_seconds:g} s); pass a "
            "smaller --window-start"
        )
    return opts.as_kwargs()


def load_toml(path: Path) -> dict[str, Any]:
    """Read a TOML sweep spec; unknown keys are refused.

    Raises:
        ValueError: For a file that cannot be read or parsed, or an unknown key.
    """
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read the spec {path}: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"the spec {path} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - set(SPEC_KEYS))
    if unknown:
        raise ValueError(
            f"the spec {path} has unknown key(s) {unknown}; keys are: {', '.join(SPEC_KEYS)}"
        )
    for table in ("grid", "set"):
        if table in data and not isinstance(data[table], Mapping):
            raise ValueError(f"the spec {path}: {table!r} must be a table ([{table}])")
    return data
