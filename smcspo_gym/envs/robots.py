"""Per-arm data that a URDF cannot hold: the spec, the built-in arms, any arm from a URDF.

The names of this module are those of the modules that hold them, each named after its job:

- :mod:`smcspo_gym.envs.spec`: :class:`RobotSpec` (drive data, limits, rates, sensing, the
  reference, the nominal models, the camera, the residual-RL scale) and :func:`urdf_spec`;
- :mod:`smcspo_gym.envs.spec_factories`: its picklable parts, :class:`Camera`,
  :class:`NominalModels`, :class:`CopyOf`, :class:`DefaultReference`, :func:`default_reference`;
- :mod:`smcspo_gym.envs.arms`: the built-in arms, :data:`PUMA560`, :data:`SCARA` and the Panda
  (``PANDA``, built on first access), and :data:`ROBOTS`;
- :mod:`smcspo_gym.envs.urdf_arm`: ``RobotSpec.from_urdf`` (:data:`URDF_FIELDS`), whose stages
  are :mod:`smcspo_gym.envs.urdf_stages`;
- :mod:`smcspo_gym.envs.gain_design`: the default-gain design (:func:`reference_torques`,
  :func:`peak_perturbation`, :data:`MIN_ROBUST_GAIN`).

No module branches on a robot's name: a new arm is a new :class:`RobotSpec`
(``tests/env/test_envs.py`` builds a one-joint arm from data alone), and
``smcspo_gym.register_arm`` makes it a Gymnasium id.
"""

from __future__ import annotations

from typing import Any

from smcspo_gym.envs import arms
from smcspo_gym.envs.arms import PANDA_FRICTION, PANDA_GAINS, PANDA_HOME, PUMA560, ROBOTS, SCARA
from smcspo_gym.envs.gain_design import MIN_ROBUST_GAIN, peak_perturbation, reference_torques
from smcspo_gym.envs.spec import RobotSpec, urdf_spec
from smcspo_gym.envs.spec_factories import (
    Camera,
    CopyOf,
    DefaultReference,
    NominalModels,
    default_reference,
)
from smcspo_gym.envs.urdf_arm import URDF_FIELDS
from smcspo_gym.envs.urdf_stages import consistent_inertias, derived_models, explicit_step_check


def __getattr__(name: str) -> Any:
    """``PANDA``, built on first access (:func:`smcspo_gym.envs.arms.panda`)."""
    if name == "PANDA":
        return arms.panda()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "MIN_ROBUST_GAIN",
    "PANDA_FRICTION",
    "PANDA_GAINS",
    "PANDA_HOME",
    "PUMA560",
    "ROBOTS",
    "SCARA",
    "URDF_FIELDS",
    "Camera",
    "CopyOf",
    "DefaultReference",
    "NominalModels",
    "RobotSpec",
    "consistent_inertias",
    "default_reference",
    "derived_models",
    "explicit_step_check",
    "peak_perturbation",
    "reference_torques",
    "urdf_spec",
]
