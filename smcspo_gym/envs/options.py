"""The env's options: one frozen, validated object, :class:`EnvOptions`.

:data:`OPTIONS` (:mod:`smcspo_gym.envs.option_table`) holds each option's name, type, default,
unit, doc and check, once. :class:`EnvOptions` is the validated set for one arm:
``ArmTrackingEnv.__init__`` builds it from keyword arguments, ``reset(options=...)`` derives a
new one with :meth:`EnvOptions.replace`, pickling stores :meth:`EnvOptions.as_kwargs`, and
``--set key=value`` (:func:`smcspo_gym.cli.set_options.parse_set_options`) and the sweeps name
options from :data:`OPTIONS`.

Types are strict: a number is an ``int`` or a ``float`` (or a numpy number), never a string or a
bool, so ``control_hz="600"`` is refused with an :class:`OptionTypeError` (a ``TypeError`` that
is also a ``ValueError``) naming the option; flags are bools.
A value of the right type but out of range gets a ``ValueError`` naming the option and the range.
"""

from __future__ import annotations

import ast
import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from smcspo_gym.envs import trajectories
from smcspo_gym.envs.option_table import (
    DEFAULT_EPISODE_SECONDS,
    MAX_ACTUATOR_TIME_CONSTANT,
    MAX_SUBSTEPS,
    OPTIONS,
    RENDER_MODES,
    REWARD_SHAPES,
    ROBOT,
    Option,
    OptionTypeError,
    per_joint,
)
from smcspo_gym.envs.robots import RobotSpec


def check_together(values: Mapping[str, Any]) -> None:
    """The checks that tie options together, on the values :data:`OPTIONS` has checked.

    The physics rate a whole multiple of the control rate (at most :data:`MAX_SUBSTEPS` times
    it), ``encoder_noise`` only with an encoder, ``render_mode="human"`` only with a display,
    ``measurement_delay`` shorter than the episode.
    """
    control_hz, physics_hz = values["control_hz"], values["physics_hz"]
    ratio = physics_hz / control_hz
    substeps = round(ratio)
    if substeps < 1 or abs(ratio - substeps) > 1e-9 * ratio:
        raise ValueError(
            f"physics_hz ({physics_hz:g}) must be a whole multiple of control_hz "
            f"({control_hz:g}); their ratio is {ratio:g}"
        )
    if substeps > MAX_SUBSTEPS:
        raise ValueError(
            f"physics_hz / control_hz = {ratio:g} physics steps per control step; at most "
            f"{MAX_SUBSTEPS} are allowed (control_hz {control_hz:g} Hz is too low, or "
            f"physics_hz {physics_hz:g} Hz too high)"
        )
    noise = values["encoder_noise"]
    if noise > 0.0 and values["encoder_counts"] is None:
        raise ValueError(
            f"encoder_noise ({noise:g}) is a standard deviation in encoder counts and needs "
            "an encoder: set encoder_counts (this arm's default is ideal positions, "
            "encoder_counts=None)"
        )
    if values["render_mode"] == "human" and not os.environ.get("DISPLAY"):
        raise ValueError(
            "render_mode='human' opens PyBullet's GUI and needs a display, but DISPLAY is "
            "not set; use render_mode='rgb_array' for headless rendering"
        )
    episode_seconds, delay = values["episode_seconds"], values["measurement_delay"]
    steps = max(1, round(episode_seconds * control_hz))
    if delay >= steps:
        raise ValueError(
            f"measurement_delay must be {OPTIONS['measurement_delay'].range}: less than the "
            f"episode's {steps} control steps ({episode_seconds:g} s at {control_hz:g} Hz), "
            f"got {delay} (the observation would stay the initial reading all episode)"
        )


# ---------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class EnvOptions:
    """The validated options of one env; see :data:`OPTIONS` and ``ArmTrackingEnv``.

    Build it with :meth:`create`, which fills the robot's defaults and checks every value. The
    fields hold resolved values (the robot defaults filled in), which are themselves valid
    inputs: ``EnvOptions.create(spec, **opts.as_kwargs()) == opts``.
    """

    control_hz: float
    physics_hz: float
    episode_seconds: float
    gravity: bool
    viscous_friction: bool
    armature: bool
    coulomb_friction: bool | tuple[float, ...]
    velocity_sensor: bool
    encoder_counts: float | None
    payload_kg: float
    trajectory: trajectories.Trajectory | None
    initial_offset: tuple[float, ...]
    render_mode: str | None
    tachometer_ripple: float
    reward_error_scale: float
    reward_torque_weight: float
    reward_shape: str
    actuator_time_constant: float
    measurement_delay: int
    encoder_noise: float
    mass_scale: float
    sigmoid_friction: bool
    torque_change_penalty: float

    @classmethod
    def create(cls, spec: RobotSpec, **kwargs: Any) -> EnvOptions:
        """Validate ``kwargs`` for the arm ``spec``; an option not given takes its default.

        Each option's default and check are its :data:`OPTIONS` entry's
        (:attr:`Option.value`, :attr:`Option.check`); the checks that tie options together
        follow (:func:`check_together`).

        Raises:
            TypeError: For an unknown option, or a value of the wrong type, naming it.
            ValueError: For a value out of range, naming the option and the range.
        """
        unknown = sorted(set(kwargs) - set(OPTIONS))
        if unknown:
            raise OptionTypeError(
                f"unknown env option(s) {unknown}; the options are: {', '.join(OPTIONS)}"
            )
        values = {}
        for name, option in OPTIONS.items():
            if name not in kwargs:
                value = option.default_for(spec)
            elif kwargs[name] is None and not option.nullable:
                raise OptionTypeError(
                    f"{name} must be {option.range or option.type} ({option.unit or 'no unit'}), "
                    f"got None; leave it out for the default ({option.default})"
                )
            else:
                value = kwargs[name]
            values[name] = option.check(name, value, spec)
        check_together(values)
        return cls(**values)

    def as_kwargs(self) -> dict[str, Any]:
        """The options as keyword arguments (for pickling, logs and :meth:`create`)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, spec: RobotSpec, **changes: Any) -> EnvOptions:
        """A new validated set with ``changes`` applied; this one is left as it was."""
        return EnvOptions.create(spec, **{**self.as_kwargs(), **changes})

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.physics_hz / self.control_hz)

    @property
    def dt(self) -> float:
        """The control period, s."""
        return 1.0 / self.control_hz

    @property
    def max_episode_steps(self) -> int:
        """Control steps per episode."""
        return max(1, round(self.episode_seconds * self.control_hz))

    def coulomb_levels(self, spec: RobotSpec) -> np.ndarray:
        """Link-side Coulomb levels, shape (n, 2): ``(Tc+ >= 0, Tc- <= 0)`` per joint."""
        if self.coulomb_friction is True:
            return spec.coulomb
        if self.coulomb_friction is False:
            return np.zeros((spec.n_joints, 2))
        level = np.array(self.coulomb_friction)
        return np.stack([level, -level], axis=1)


def reset_options(options: Any) -> dict[str, Any]:
    """Check ``reset(options=...)``: a mapping of the options :data:`OPTIONS` marks ``reset``.

    Raises:
        TypeError: For a non-mapping.
        ValueError: For an unknown key, naming it and the keys that exist.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise OptionTypeError(
            f"reset options must be a dict, got {options!r} ({type(options).__name__})"
        )
    allowed = sorted(name for name, o in OPTIONS.items() if o.reset)
    unknown = sorted(map(str, set(options) - set(allowed)))
    if unknown:
        raise ValueError(f"unknown reset option(s) {unknown}; the options are {allowed}")
    return dict(options)


# ---------------------------------------------------------------------------------- --set
def env_option_names() -> list[str]:
    """The options ``--set`` accepts (those not fixed by the env id or the agent).

    ``--set`` itself is parsed by :func:`smcspo_gym.cli.set_options.parse_set_options`.
    """
    return sorted(name for name, o in OPTIONS.items() if o.cli)


#: Why an option of :data:`OPTIONS` that ``--set`` does not take is not set there.
_NOT_SET = {
    "velocity_sensor": "the agent decides it: smc and ctm read the tachometer (eqs. (53)-(54)), "
    "the others encoder positions only",
    "trajectory": "it is a Python callable; pass it to gym.make or reset(options=...)",
    "render_mode": "pass it to gym.make",
}


def unknown_option_message(key: str) -> str:
    """The error for ``--set KEY=...`` when ``KEY`` is not one of :func:`env_option_names`.

    A documented option that ``--set`` does not take is named as such, with the reason.
    """
    if key in OPTIONS:
        reason = _NOT_SET.get(key, "it is fixed by the env id or the agent")
        return f"env option {key!r} cannot be set with --set: {reason}"
    return f"unknown env option {key!r}; options are: {', '.join(env_option_names())}"


def parse_value(text: str) -> Any:
    """A command-line value as a Python value (``--set``, ``--grid``).

    Values are read as Python literals where they are ones (numbers, lists, ``None``), as
    booleans for ``true``/``false`` (and yes/no, on/off) in any case, and as strings otherwise.
    """
    lowered = text.strip().lower()
    if lowered in ("true", "yes", "on"):
        return True
    if lowered in ("false", "no", "off"):
        return False
    if lowered in ("none", "null"):
        return None
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


__all__ = [
    "DEFAULT_EPISODE_SECONDS",
    "MAX_ACTUATOR_TIME_CONSTANT",
    "MAX_SUBSTEPS",
    "OPTIONS",
    "RENDER_MODES",
    "REWARD_SHAPES",
    "ROBOT",
    "EnvOptions",
    "Option",
    "OptionTypeError",
    "check_together",
    "env_option_names",
    "parse_value",
    "unknown_option_message",
    "per_joint",
    "reset_options",
]
