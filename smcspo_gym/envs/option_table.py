"""The one table of the env's options: each option's name, type, default, unit, doc and check.

:data:`OPTIONS` is the one home of every option's default (:attr:`Option.value`, or
:data:`ROBOT`: the arm's, read from its ``RobotSpec``) and of its check (:attr:`Option.check`,
``(name, value, spec) -> value``), which :meth:`smcspo_gym.envs.options.EnvOptions.create`
applies; the docs' options table and ``--set`` read the same table.

Types are strict: a number is an ``int`` or a ``float`` (or a numpy number), never a string or a
bool, so ``control_hz="600"`` is refused with an :class:`OptionTypeError` (a ``TypeError`` that
is also a ``ValueError``) naming the option; flags are bools. A value of the right type but out
of range gets a ``ValueError`` naming the option and the range.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents import validation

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


class _Robot:
    """The type of :data:`ROBOT`."""

    def __repr__(self) -> str:
        return "ROBOT"


#: An option's default that is the arm's (:attr:`Option.spec_attr` of its ``RobotSpec``).
ROBOT: Any = _Robot()


# ---------------------------------------------------------------------------------- checks
def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def number(name: str, value: Any) -> float:
    """``value`` as a float, or a ``TypeError`` naming the option (strings and bools refused)."""
    if not _is_number(value):
        raise OptionTypeError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    return float(value)


def positive(name: str, value: Any, spec: Any = None) -> float:
    """A positive finite number."""
    x = number(name, value)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a positive finite number (> 0), got {value!r}")
    return x


def non_negative(name: str, value: Any, spec: Any = None) -> float:
    """A finite number ``>= 0``."""
    x = number(name, value)
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return x


def whole(name: str, value: Any, spec: Any = None) -> int:
    """``value`` as an int ``>= 0``; a float, a string or a bool is refused, naming the option."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise OptionTypeError(
            f"{name} must be a whole number (an int >= 0), got {value!r} ({type(value).__name__})"
        )
    if value < 0:
        raise ValueError(f"{name} must be an int >= 0, got {value!r}")
    return int(value)


def flag(name: str, value: Any, spec: Any = None) -> bool:
    """A bool (numpy's too)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise OptionTypeError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")


def choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of ``choices``."""
    if not isinstance(value, str):
        raise OptionTypeError(f"{name} must be one of {list(choices)}, got {value!r}")
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def reward_shape(name: str, value: Any, spec: Any = None) -> str:
    """One of :data:`REWARD_SHAPES`."""
    return choice(name, value, REWARD_SHAPES)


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


def offsets(name: str, value: Any, spec: Any) -> tuple[float, ...]:
    """A finite number, or one per joint of ``spec``."""
    return per_joint(name, value, spec.n_joints)


def coulomb(name: str, value: Any, spec: Any) -> bool | tuple[float, ...]:
    """A bool (the catalogued levels, or none), or a level ``>= 0``, one or one per joint."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    return per_joint(name, value, spec.n_joints, minimum=0.0)


def encoder(name: str, value: Any, spec: Any = None) -> float | None:
    """``None`` (ideal positions), or a whole number of counts per motor revolution ``>= 1``."""
    if value is None:
        return None
    counts = positive(name, value)
    if counts < 1 or not counts.is_integer():
        raise ValueError(
            f"{name} must be {OPTIONS[name].range} (a whole number of counts per motor "
            f"revolution, at least 1; None for ideal positions), got {value!r}"
        )
    return counts


def trajectory(name: str, value: Any, spec: Any = None) -> Any:
    """``None`` (the arm's reference), or a callable ``t -> (q, qd, qdd)``."""
    if value is None:
        return None
    if not callable(value):
        raise OptionTypeError(f"{name} must be a callable t -> (q, qd, qdd), got {value!r}")
    return value


def render_mode(name: str, value: Any, spec: Any = None) -> str | None:
    """``None``, or one of :data:`RENDER_MODES`."""
    if value is not None and value not in RENDER_MODES:
        raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {value!r}")
    return value


def lag(name: str, value: Any, spec: Any = None) -> float:
    """A motor-torque lag in ``[0, MAX_ACTUATOR_TIME_CONSTANT]`` s."""
    x = non_negative(name, value)
    if x > MAX_ACTUATOR_TIME_CONSTANT:
        raise ValueError(
            f"{name} must be in {OPTIONS[name].range} (the paper's PUMA about 1e-3 s), "
            f"got {value!r}"
        )
    return x


def mass_scale(name: str, value: Any, spec: Any) -> float:
    """``mass_scale`` inside the arm's ``RobotSpec.mass_scale_range`` (where the plant works)."""
    x = positive(name, value)
    low, high = spec.mass_scale_range
    if not low <= x <= high:
        raise ValueError(
            f"mass_scale must be in [{low:g}, {high:g}] for the {spec.name} "
            f"(RobotSpec.mass_scale_range: outside it PyBullet's inverse dynamics refuses the "
            f"scaled inertias, or the drive's friction terms are unstable), got {value!r}"
        )
    return x


def _unchecked(name: str, value: Any, spec: Any = None) -> Any:
    return value


# ---------------------------------------------------------------------------------- the table
@dataclass(frozen=True)
class Option:
    """One env option: what the docs, ``--set``, the sweeps and ``EnvOptions.create`` know of it.

    Attributes:
        name: Keyword of ``gym.make`` and ``ArmTrackingEnv``.
        type: Its type, as written in the docs.
        value: The default, or :data:`ROBOT` (the arm's: ``spec_attr`` of its ``RobotSpec``).
        unit: Physical unit, or ``""``.
        doc: One line.
        reset: Whether ``reset(options=...)`` may change it.
        cli: Whether ``--set`` may change it (not those fixed by the env id or the agent).
        range: The values accepted, as the docs and the error messages state them (numbers
            only; ``None`` is accepted only where ``nullable``).
        check: ``(name, value, spec) -> value``: the value checked and resolved.
        spec_attr: The ``RobotSpec`` attribute that holds a :data:`ROBOT` default (``None``:
            the default is ``None``, e.g. the arm's own reference).
        nullable: Whether ``None`` may be given.
    """

    name: str
    type: str
    value: Any
    unit: str
    doc: str
    reset: bool = False
    cli: bool = True
    range: str = ""
    check: Callable[[str, Any, Any], Any] = _unchecked
    spec_attr: str | None = None
    nullable: bool = False

    @property
    def default(self) -> str:
        """The default as a user reads it: ``"robot"`` for the arm's, else the value."""
        if self.value is ROBOT:
            return "robot"
        return self.value if isinstance(self.value, str) else repr(self.value)

    def default_for(self, spec: Any) -> Any:
        """The default for the arm ``spec``."""
        if self.value is not ROBOT:
            return self.value
        return None if self.spec_attr is None else getattr(spec, self.spec_attr)


OPTIONS: dict[str, Option] = {
    o.name: o
    for o in (
        Option(
            "control_hz",
            "float",
            ROBOT,
            "Hz",
            "control rate (PUMA 600, SCARA 1000)",
            range="> 0",
            check=positive,
            spec_attr="control_hz",
        ),
        Option(
            "physics_hz",
            "float",
            ROBOT,
            "Hz",
            "physics rate, a whole multiple of control_hz (PUMA 6000, SCARA 10000)",
            range=f"> 0, a whole multiple of control_hz, at most {MAX_SUBSTEPS} times it",
            check=positive,
            spec_attr="physics_hz",
        ),
        Option(
            "episode_seconds",
            "float",
            DEFAULT_EPISODE_SECONDS,
            "s",
            "episode length",
            range="> 0",
            check=positive,
        ),
        Option(
            "gravity",
            "bool",
            ROBOT,
            "",
            "gravity on (SCARA is horizontal: no effect)",
            check=flag,
            spec_attr="gravity_default",
        ),
        Option(
            "viscous_friction", "bool", True, "", "link-side viscous friction B G^2 on", check=flag
        ),
        Option("armature", "bool", True, "", "exact reflected rotor inertia Jm G^2 on", check=flag),
        Option(
            "sigmoid_friction",
            "bool",
            True,
            "",
            "the arm's sigmoid joint friction (Gaz et al. 2019; Panda) on, where it has one",
            check=flag,
        ),
        Option(
            "coulomb_friction",
            "bool | float | per joint",
            ROBOT,
            "N*m",
            "True: the catalogued levels; False: none; a number: a symmetric link-side level",
            range="a bool, or >= 0 (one, or one per joint)",
            check=coulomb,
            spec_attr="coulomb_default",
        ),
        Option(
            "velocity_sensor",
            "bool",
            False,
            "",
            "append a tachometer reading to the observation",
            cli=False,
            check=flag,
        ),
        Option(
            "encoder_counts",
            "float | None",
            ROBOT,
            "counts/motor rev",
            "encoder resolution, None for ideal positions (PUMA 5000, SCARA None)",
            range="a whole number >= 1, or None",
            check=encoder,
            spec_attr="encoder_counts",
            nullable=True,
        ),
        Option(
            "payload_kg",
            "float",
            0.0,
            "kg",
            "point mass at the wrist or tip",
            reset=True,
            range=">= 0",
            check=non_negative,
        ),
        Option(
            "trajectory",
            "callable t -> (q, qd, qdd)",
            ROBOT,
            "rad",
            "the reference; default the paper's",
            reset=True,
            cli=False,
            check=trajectory,
            nullable=True,
        ),
        Option(
            "initial_offset",
            "float | per joint",
            0.0,
            "rad",
            "offset of the initial position from the reference's",
            reset=True,
            range="finite (one, or one per joint), inside the joint limits",
            check=offsets,
        ),
        Option(
            "render_mode",
            "None | 'rgb_array' | 'human'",
            None,
            "",
            "rgb_array: headless frames; human: PyBullet's GUI (needs a display)",
            cli=False,
            check=render_mode,
            nullable=True,
        ),
        Option(
            "tachometer_ripple",
            "float",
            ROBOT,
            "",
            "relative tachometer ripple (0.05)",
            range=">= 0",
            check=non_negative,
            spec_attr="tachometer_ripple",
        ),
        Option(
            "reward_error_scale",
            "float",
            0.01,
            "rad",
            "tracking-error scale of the reward",
            range="> 0",
            check=positive,
        ),
        Option(
            "reward_shape",
            "'log' | 'quadratic'",
            "log",
            "",
            "log: -log(1 + sum((e/scale)^2)), O(1) to O(10) per step; quadratic: -sum((e/scale)^2)",
            check=reward_shape,
        ),
        Option(
            "reward_torque_weight",
            "float",
            1e-3,
            "",
            "weight of the reward's torque term",
            range=">= 0",
            check=non_negative,
        ),
        Option(
            "torque_change_penalty",
            "float",
            0.0,
            "",
            "weight of the reward's torque-change term, "
            "-w * sum(((u_k - u_(k-1)) / limit)^2) per control step (0: none; the first step's "
            "change counts as 0)",
            range=">= 0",
            check=non_negative,
        ),
        # Plant and sensor conditions (issue 14). None may change at reset: each is part of the
        # plant or the sensors an episode is run on, fixed for the env's life.
        Option(
            "actuator_time_constant",
            "float",
            0.0,
            "s",
            "first-order lag of the motor torque behind the command, in the physics substeps "
            "(0: none; the paper's PUMA about 1e-3)",
            range=f"[0, {MAX_ACTUATOR_TIME_CONSTANT:g}] s",
            check=lag,
        ),
        Option(
            "measurement_delay",
            "int",
            0,
            "control periods",
            "the sensor readings are this many samples old (the initial reading until then)",
            range="a whole number >= 0, less than the episode's control steps "
            "(episode_seconds * control_hz)",
            check=whole,
        ),
        Option(
            "encoder_noise",
            "float",
            0.0,
            "counts",
            "std of Gaussian encoder noise, added before the rounding (needs encoder_counts)",
            range=">= 0",
            check=non_negative,
        ),
        Option(
            "mass_scale",
            "float",
            1.0,
            "",
            "factor on every link's mass and inertia of the plant, not of the nominal model",
            range="the arm's RobotSpec.mass_scale_range: PUMA 560 [0.01, 20], SCARA [0.05, 1000]",
            check=mass_scale,
        ),
    )
}
