"""The env's options: one frozen, validated object, and the one table of their names and docs.

:data:`OPTIONS` holds each option's name, type, default, unit and doc, once. :class:`EnvOptions`
is the validated set for one arm: ``ArmTrackingEnv.__init__`` builds it from keyword arguments,
``reset(options=...)`` derives a new one with :meth:`EnvOptions.replace`, pickling stores
:meth:`EnvOptions.as_kwargs`, and ``--set key=value`` (:func:`parse_set_options`) and the sweeps
name options from :data:`OPTIONS`.

Types are strict: a number is an ``int`` or a ``float`` (or a numpy number), never a string or a
bool, so ``control_hz="600"`` is refused with an :class:`OptionTypeError` (a ``TypeError`` that
is also a ``ValueError``) naming the option; flags are bools.
A value of the right type but out of range gets a ``ValueError`` naming the option and the range.
"""

from __future__ import annotations

import ast
import dataclasses
import math
import numbers
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents import validation
from smcspo_gym.envs import trajectories
from smcspo_gym.envs.robots import RobotSpec

#: Most physics steps one control step may hold (a guard against nonsensical rates).
MAX_SUBSTEPS = 10_000
#: Render modes the env offers.
RENDER_MODES = ("human", "rgb_array")
#: Shapes of the reward's tracking term (see ``ArmTrackingEnv``).
REWARD_SHAPES = ("log", "quadratic")
#: The default ``episode_seconds``, s: two periods of the paper's 4 s references.
DEFAULT_EPISODE_SECONDS = 8.0
#: Longest motor-torque lag, s: a thousand times the paper's PUMA's (about 1e-3 s) and a quarter
#: of the paper references' 4 s period; a longer lag leaves the motor unable to follow one
#: period of the reference (issue 19: 1e6 s was accepted).
MAX_ACTUATOR_TIME_CONSTANT = 1.0


class OptionTypeError(validation.PerJointTypeError):
    """An option of the wrong type (a string where a number belongs, a number for a flag).

    A ``TypeError``, and also a ``ValueError``, so that code written against the documented
    "bad values raise ValueError" catches it too.
    """


@dataclass(frozen=True)
class Option:
    """One env option: what the docs, ``--set`` and the sweeps know of it.

    Attributes:
        name: Keyword of ``gym.make`` and ``ArmTrackingEnv``.
        type: Its type, as written in the docs.
        default: The default as a user reads it (``"robot"``: the RobotSpec's).
        unit: Physical unit, or ``""``.
        doc: One line.
        reset: Whether ``reset(options=...)`` may change it.
        cli: Whether ``--set`` may change it (not those fixed by the env id or the agent).
        range: The values accepted, as the docs and the error messages state them (numbers
            only; ``None`` is accepted only where ``type`` says so).
    """

    name: str
    type: str
    default: str
    unit: str
    doc: str
    reset: bool = False
    cli: bool = True
    range: str = ""


OPTIONS: dict[str, Option] = {
    o.name: o
    for o in (
        Option(
            "control_hz",
            "float",
            "robot",
            "Hz",
            "control rate (PUMA 600, SCARA 1000)",
            range="> 0",
        ),
        Option(
            "physics_hz",
            "float",
            "robot",
            "Hz",
            "physics rate, a whole multiple of control_hz (PUMA 6000, SCARA 10000)",
            range=f"> 0, a whole multiple of control_hz, at most {MAX_SUBSTEPS} times it",
        ),
        Option("episode_seconds", "float", "8.0", "s", "episode length", range="> 0"),
        Option("gravity", "bool", "robot", "", "gravity on (SCARA is horizontal: no effect)"),
        Option("viscous_friction", "bool", "True", "", "link-side viscous friction B G^2 on"),
        Option("armature", "bool", "True", "", "exact reflected rotor inertia Jm G^2 on"),
        Option(
            "sigmoid_friction",
            "bool",
            "True",
            "",
            "the arm's sigmoid joint friction (Gaz et al. 2019; Panda) on, where it has one",
        ),
        Option(
            "coulomb_friction",
            "bool | float | per joint",
            "robot",
            "N*m",
            "True: the catalogued levels; False: none; a number: a symmetric link-side level",
            range="a bool, or >= 0 (one, or one per joint)",
        ),
        Option(
            "velocity_sensor",
            "bool",
            "False",
            "",
            "append a tachometer reading to the observation",
            cli=False,
        ),
        Option(
            "encoder_counts",
            "float | None",
            "robot",
            "counts/motor rev",
            "encoder resolution, None for ideal positions (PUMA 5000, SCARA None)",
            range="a whole number >= 1, or None",
        ),
        Option(
            "payload_kg",
            "float",
            "0.0",
            "kg",
            "point mass at the wrist or tip",
            reset=True,
            range=">= 0",
        ),
        Option(
            "trajectory",
            "callable t -> (q, qd, qdd)",
            "robot",
            "rad",
            "the reference; default the paper's",
            reset=True,
            cli=False,
        ),
        Option(
            "initial_offset",
            "float | per joint",
            "0.0",
            "rad",
            "offset of the initial position from the reference's",
            reset=True,
            range="finite (one, or one per joint), inside the joint limits",
        ),
        Option(
            "render_mode",
            "None | 'rgb_array' | 'human'",
            "None",
            "",
            "rgb_array: headless frames; human: PyBullet's GUI (needs a display)",
            cli=False,
        ),
        Option(
            "tachometer_ripple",
            "float",
            "robot",
            "",
            "relative tachometer ripple (0.05)",
            range=">= 0",
        ),
        Option(
            "reward_error_scale",
            "float",
            "0.01",
            "rad",
            "tracking-error scale of the reward",
            range="> 0",
        ),
        Option(
            "reward_shape",
            "'log' | 'quadratic'",
            "log",
            "",
            "log: -log(1 + sum((e/scale)^2)), O(1) to O(10) per step; quadratic: -sum((e/scale)^2)",
        ),
        Option(
            "reward_torque_weight",
            "float",
            "1e-3",
            "",
            "weight of the reward's torque term",
            range=">= 0",
        ),
        Option(
            "torque_change_penalty",
            "float",
            "0.0",
            "",
            "weight of the reward's torque-change term, "
            "-w * sum(((u_k - u_(k-1)) / limit)^2) per control step (0: none; the first step's "
            "change counts as 0)",
            range=">= 0",
        ),
        # Plant and sensor conditions (issue 14). None may change at reset: each is part of the
        # plant or the sensors an episode is run on, fixed for the env's life.
        Option(
            "actuator_time_constant",
            "float",
            "0.0",
            "s",
            "first-order lag of the motor torque behind the command, in the physics substeps "
            "(0: none; the paper's PUMA about 1e-3)",
            range=f"[0, {MAX_ACTUATOR_TIME_CONSTANT:g}] s",
        ),
        Option(
            "measurement_delay",
            "int",
            "0",
            "control periods",
            "the sensor readings are this many samples old (the initial reading until then)",
            range="a whole number >= 0, less than the episode's control steps "
            "(episode_seconds * control_hz)",
        ),
        Option(
            "encoder_noise",
            "float",
            "0.0",
            "counts",
            "std of Gaussian encoder noise, added before the rounding (needs encoder_counts)",
            range=">= 0",
        ),
        Option(
            "mass_scale",
            "float",
            "1.0",
            "",
            "factor on every link's mass and inertia of the plant, not of the nominal model",
            range="the arm's RobotSpec.mass_scale_range: PUMA 560 [0.01, 20], SCARA [0.05, 1000]",
        ),
    )
}


# ---------------------------------------------------------------------------------- checks
def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _number(name: str, value: Any) -> float:
    """``value`` as a float, or a ``TypeError`` naming the option (strings and bools refused)."""
    if not _is_number(value):
        raise OptionTypeError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    return float(value)


def _positive(name: str, value: Any) -> float:
    x = _number(name, value)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a positive finite number (> 0), got {value!r}")
    return x


def _non_negative(name: str, value: Any) -> float:
    x = _number(name, value)
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return x


def _whole(name: str, value: Any) -> int:
    """``value`` as an int ``>= 0``; a float, a string or a bool is refused, naming the option."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise OptionTypeError(
            f"{name} must be a whole number (an int >= 0), got {value!r} ({type(value).__name__})"
        )
    if value < 0:
        raise ValueError(f"{name} must be an int >= 0, got {value!r}")
    return int(value)


def _mass_scale(spec: RobotSpec, value: Any) -> float:
    """``mass_scale`` inside the arm's ``RobotSpec.mass_scale_range`` (where the plant works)."""
    x = _positive("mass_scale", value)
    low, high = spec.mass_scale_range
    if not low <= x <= high:
        raise ValueError(
            f"mass_scale must be in [{low:g}, {high:g}] for the {spec.name} "
            f"(RobotSpec.mass_scale_range: outside it PyBullet's inverse dynamics refuses the "
            f"scaled inertias, or the drive's friction terms are unstable), got {value!r}"
        )
    return x


def _flag(name: str, value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise OptionTypeError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str):
        raise OptionTypeError(f"{name} must be one of {list(choices)}, got {value!r}")
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def per_joint(name: str, value: Any, n: int, *, minimum: float = -math.inf) -> tuple[float, ...]:
    """A number (for every joint) or ``n`` numbers, each finite and ``>= minimum``.

    The check is :func:`agents.validation.per_joint`'s (``minimum`` is ``-inf`` or ``0``).

    Raises:
        TypeError: For anything but numbers (strings included): an :class:`OptionTypeError`.
        ValueError: For the wrong count, a non-finite value or one below ``minimum``.
    """
    if minimum not in (-math.inf, 0.0):
        raise ValueError(f"per_joint checks minimum -inf or 0, got {minimum!r}")
    constraint = "finite" if minimum == -math.inf else "non-negative"
    try:
        return validation.per_joint(name, value, n, constraint)
    except validation.PerJointTypeError as err:
        raise OptionTypeError(str(err)) from None


def _trajectory(name: str, value: Any, n: int) -> trajectories.Trajectory | None:
    if value is None:
        return None
    if not callable(value):
        raise OptionTypeError(f"{name} must be a callable t -> (q, qd, qdd), got {value!r}")
    return value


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
    actuator_time_constant: float = 0.0
    measurement_delay: int = 0
    encoder_noise: float = 0.0
    mass_scale: float = 1.0
    sigmoid_friction: bool = True
    torque_change_penalty: float = 0.0

    @classmethod
    def create(cls, spec: RobotSpec, **kwargs: Any) -> EnvOptions:
        """Validate ``kwargs`` for the arm ``spec``; an option not given takes its default.

        Raises:
            TypeError: For an unknown option, or a value of the wrong type, naming it.
            ValueError: For a value out of range, naming the option and the range.
        """
        unknown = sorted(set(kwargs) - set(OPTIONS))
        if unknown:
            raise OptionTypeError(
                f"unknown env option(s) {unknown}; the options are: {', '.join(OPTIONS)}"
            )
        n = spec.n_joints
        get = kwargs.get

        def given(name: str, default: Any) -> Any:
            """The value given for ``name``, else ``default``; ``None`` only where it has one."""
            if name not in kwargs:
                return default
            value = kwargs[name]
            if value is None:
                option = OPTIONS[name]
                raise OptionTypeError(
                    f"{name} must be {option.range or option.type} ({option.unit or 'no unit'}), "
                    f"got None; leave it out for the default ({option.default})"
                )
            return value

        control_hz = _positive("control_hz", given("control_hz", spec.control_hz))
        physics_hz = _positive("physics_hz", given("physics_hz", spec.physics_hz))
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
        coulomb: Any = given("coulomb_friction", spec.coulomb_default)
        if isinstance(coulomb, (bool, np.bool_)):
            coulomb = bool(coulomb)
        else:
            coulomb = per_joint("coulomb_friction", coulomb, n, minimum=0.0)
        encoder = get("encoder_counts", spec.encoder_counts)
        if encoder is not None:
            encoder = _positive("encoder_counts", encoder)
            if encoder < 1 or not encoder.is_integer():
                raise ValueError(
                    f"encoder_counts must be {OPTIONS['encoder_counts'].range} (a whole number "
                    f"of counts per motor revolution, at least 1; None for ideal positions), "
                    f"got {kwargs['encoder_counts']!r}"
                )
        noise = _non_negative("encoder_noise", given("encoder_noise", 0.0))
        if noise > 0.0 and encoder is None:
            raise ValueError(
                f"encoder_noise ({noise:g}) is a standard deviation in encoder counts and needs "
                "an encoder: set encoder_counts (this arm's default is ideal positions, "
                "encoder_counts=None)"
            )
        render_mode = get("render_mode")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        if render_mode == "human" and not os.environ.get("DISPLAY"):
            raise ValueError(
                "render_mode='human' opens PyBullet's GUI and needs a display, but DISPLAY is "
                "not set; use render_mode='rgb_array' for headless rendering"
            )
        episode_seconds = _positive(
            "episode_seconds", given("episode_seconds", DEFAULT_EPISODE_SECONDS)
        )
        delay = _whole("measurement_delay", given("measurement_delay", 0))
        steps = max(1, round(episode_seconds * control_hz))
        if delay >= steps:
            raise ValueError(
                f"measurement_delay must be {OPTIONS['measurement_delay'].range}: less than the "
                f"episode's {steps} control steps ({episode_seconds:g} s at {control_hz:g} Hz), "
                f"got {delay} (the observation would stay the initial reading all episode)"
            )
        lag = _non_negative("actuator_time_constant", given("actuator_time_constant", 0.0))
        if lag > MAX_ACTUATOR_TIME_CONSTANT:
            raise ValueError(
                f"actuator_time_constant must be in {OPTIONS['actuator_time_constant'].range} "
                f"(the paper's PUMA about 1e-3 s), got {kwargs['actuator_time_constant']!r}"
            )
        return cls(
            control_hz=control_hz,
            physics_hz=physics_hz,
            episode_seconds=episode_seconds,
            gravity=_flag("gravity", given("gravity", spec.gravity_default)),
            viscous_friction=_flag("viscous_friction", given("viscous_friction", True)),
            armature=_flag("armature", given("armature", True)),
            sigmoid_friction=_flag("sigmoid_friction", given("sigmoid_friction", True)),
            coulomb_friction=coulomb,
            velocity_sensor=_flag("velocity_sensor", given("velocity_sensor", False)),
            encoder_counts=encoder,
            payload_kg=_non_negative("payload_kg", given("payload_kg", 0.0)),
            trajectory=_trajectory("trajectory", get("trajectory"), n),
            initial_offset=per_joint("initial_offset", given("initial_offset", 0.0), n),
            render_mode=render_mode,
            tachometer_ripple=_non_negative(
                "tachometer_ripple", given("tachometer_ripple", spec.tachometer_ripple)
            ),
            reward_error_scale=_positive("reward_error_scale", given("reward_error_scale", 0.01)),
            reward_torque_weight=_non_negative(
                "reward_torque_weight", given("reward_torque_weight", 1e-3)
            ),
            reward_shape=_choice("reward_shape", given("reward_shape", "log"), REWARD_SHAPES),
            actuator_time_constant=lag,
            measurement_delay=delay,
            encoder_noise=noise,
            mass_scale=_mass_scale(spec, given("mass_scale", 1.0)),
            torque_change_penalty=_non_negative(
                "torque_change_penalty", given("torque_change_penalty", 0.0)
            ),
        )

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
    """The options ``--set`` accepts (those not fixed by the env id or the agent)."""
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
    """A command-line value as a Python value.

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


def parse_set_options(items: Iterable[str] | None) -> dict[str, Any]:
    """Parse ``key=value`` strings into env options; keys are checked against :data:`OPTIONS`.

    Raises:
        ValueError: For an item without ``=``, an option the env does not have, or an option
            given twice (which of the two was meant is not for the parser to guess).
    """
    allowed = env_option_names()
    options: dict[str, Any] = {}
    given: dict[str, str] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set expects key=value, got {item!r}")
        if key not in allowed:
            raise ValueError(unknown_option_message(key))
        if key in given:
            raise ValueError(
                f"--set gives {key!r} twice ({given[key]!r} and {item!r}): give each option once"
            )
        given[key] = item
        options[key] = parse_value(value)
    return options


__all__ = [
    "DEFAULT_EPISODE_SECONDS",
    "MAX_ACTUATOR_TIME_CONSTANT",
    "MAX_SUBSTEPS",
    "OPTIONS",
    "EnvOptions",
    "Option",
    "OptionTypeError",
    "env_option_names",
    "parse_set_options",
    "parse_value",
    "unknown_option_message",
    "per_joint",
    "reset_options",
]
