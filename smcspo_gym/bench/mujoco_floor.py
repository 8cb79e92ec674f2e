"""Section 1, the other floor: the same arm's URDF stepped by MuJoCo (the ``[bench]`` extra).

How far the plant is from the fastest CPU engine: :func:`mujoco_rate` loads the env's URDF into
MuJoCo (``mujoco.MjModel.from_xml_string``, the compiler told to keep every link as a body and
to accept what it refuses otherwise: the PUMA's massless first link and the links whose
inertia is singular or breaks the triangle inequality get ``boundmass`` 1e-9 kg,
``boundinertia`` 1e-9 kg*m^2 and ``balanceinertia``; the other links keep the URDF's), sets
the same physics step (``1 / physics_hz``) and gravity, and runs the same control loop as the
raw PyBullet loop: for each of the recorded torques, the torque held (``qfrc_applied``) over
``physics_hz / control_hz`` calls of ``mj_step`` with a joint read at every substep. No
friction, armature or damping, as the raw loop's. MuJoCo integrates its own way (semi-implicit
Euler, its own contact solver), so the motion is close to PyBullet's, not equal: this row is a
speed floor, not a second plant.

``mujoco`` is not a dependency of the package: without it (``pip install "smcspo-gym[bench]"``)
:func:`mujoco_rate` returns ``None`` and the row says so.
"""

from __future__ import annotations

import importlib.util
import math
import re
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from smcspo_gym.bench.raw_loop import substeps_per_control_step
from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.sim.world import asset_path

#: The compiler options put into the URDF for MuJoCo (see the module docstring).
COMPILER = (
    '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="true" '
    'boundinertia="1e-9" boundmass="1e-9"/></mujoco>'
)


def mujoco_available() -> bool:
    """Whether the ``mujoco`` package can be imported (the ``[bench]`` extra)."""
    return importlib.util.find_spec("mujoco") is not None


def _urdf_path(spec: RobotSpec) -> str:
    path = Path(spec.urdf)
    return str(path) if path.is_absolute() else asset_path(spec.urdf)


def mujoco_model(spec: RobotSpec) -> tuple[object, list[int], list[int]]:
    """The arm's URDF as a MuJoCo model, and the ``qpos`` and ``qvel`` addresses of its joints.

    Raises:
        ValueError: If MuJoCo's model lacks one of the spec's actuated joints.
    """
    import mujoco

    text = Path(_urdf_path(spec)).read_text()
    text = re.sub(r"(<robot\b[^>]*>)", r"\1" + COMPILER, text, count=1)
    model = mujoco.MjModel.from_xml_string(text)
    model.opt.timestep = 1.0 / spec.physics_hz
    if not spec.gravity_default:
        model.opt.gravity[:] = 0.0
    names = [model.joint(i).name for i in range(model.njnt)]
    missing = [j for j in spec.joint_names if j not in names]
    if missing:
        raise ValueError(f"MuJoCo's model of {spec.urdf} has no joint(s) {missing}")
    ids = [names.index(j) for j in spec.joint_names]
    return model, [int(model.jnt_qposadr[i]) for i in ids], [int(model.jnt_dofadr[i]) for i in ids]


def mujoco_rate(
    spec: RobotSpec, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> float | None:
    """Control steps/s of MuJoCo on the arm's URDF and substeps, or ``None`` without mujoco.

    Args:
        spec: The arm.
        actions: Motor torques, one per control step (replayed from the start when they run
            out; the state is reset then, outside the timing).
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.
    """
    if not mujoco_available():
        return None
    import mujoco

    model, qadr, vadr = mujoco_model(spec)
    data = mujoco.MjData(model)
    q0, qd0, _ = spec.reference()(0.0)  # the env's start with default options, as the raw loop
    forces = [np.asarray(a, dtype=float) for a in actions]
    substeps = range(substeps_per_control_step(spec))
    step, applied, qpos, qvel = mujoco.mj_step, data.qfrc_applied, data.qpos, data.qvel
    best = math.inf
    for _ in range(repeats):
        elapsed, done = 0.0, 0
        while done < steps:
            mujoco.mj_resetData(model, data)
            qpos[qadr], qvel[vadr] = q0, qd0
            mujoco.mj_forward(model, data)
            chunk = forces[: steps - done]
            start = time.perf_counter()
            for f in chunk:
                applied[vadr] = f
                for _ in substeps:
                    qpos[qadr], qvel[vadr]  # noqa: B018 - the joint read of every substep
                    step(model, data)
            elapsed += time.perf_counter() - start
            done += len(chunk)
        best = min(best, elapsed)
    return steps / best
