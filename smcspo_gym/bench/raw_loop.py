"""Section 1, the floor: a raw PyBullet loop on the env's URDF and substeps, no Gymnasium."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.sim.simulator import Simulator, pybullet  # quiet import


def substeps_per_control_step(spec: RobotSpec) -> int:
    """The physics steps of one control step of ``spec``."""
    return round(spec.physics_hz / spec.control_hz)


def _reference_start(spec: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """The paper reference's start state, the env's initial state with default options."""
    q, qd, _ = spec.reference()(0.0)
    return q, qd


def raw_pybullet_rate(
    spec: RobotSpec, actions: Sequence[np.ndarray], steps: int, repeats: int
) -> tuple[float, tuple[list[float], list[float]]]:
    """Control steps/s of a bare PyBullet loop on the env's URDF and substeps.

    The world is set up as the simulator sets it up (inertia from the file, the restored
    inertias, no damping, the velocity motors off) and starts at the reference's start state.
    Each control step holds one of ``actions`` for ``physics_hz / control_hz`` physics steps,
    each with a ``getJointStates`` read, a ``TORQUE_CONTROL`` command and a ``stepSimulation``,
    all called with ``physicsClientId=`` (no ``BulletClient`` wrapper). With the torques of an
    env run with :data:`EXTRAS_OFF`, the arm makes exactly that run's motion. When ``actions``
    run out the world is rebuilt (outside the timing) and the replay starts over.

    Args:
        spec: The arm.
        actions: Motor torques, one per control step.
        steps: Control steps per repeat.
        repeats: Repeats; the fastest is reported.

    Returns:
        Control steps per second, and the joint state (q, qd) after ``min(steps, len(actions))``
        steps of the first repeat.
    """
    pb = pybullet
    # The same world as the env's, built by the Simulator; the timed loop is raw PyBullet.
    sim = Simulator(
        spec,
        physics_hz=spec.physics_hz,
        gravity=spec.gravity_default,
        viscous=None,
        coulomb=None,
        armature=None,
        payload_kg=0.0,
    )
    try:
        q0, qd0 = _reference_start(spec)
        forces = [[float(x) for x in a] for a in actions]
        substeps = range(substeps_per_control_step(spec))
        torque = pb.TORQUE_CONTROL
        read, command, step = pb.getJointStates, pb.setJointMotorControlArray, pb.stepSimulation
        best = math.inf
        first_state: tuple[list[float], list[float]] = ([], [])
        for repeat in range(repeats):
            elapsed = 0.0
            done = 0
            while done < steps:
                sim.reset(q0, qd0)
                cid, body, joints = sim.client_id, sim.body_id, sim.joint_ids
                chunk = forces[: steps - done]
                start = time.perf_counter()
                for f in chunk:
                    for _ in substeps:
                        read(body, joints, physicsClientId=cid)
                        command(body, joints, torque, forces=f, physicsClientId=cid)
                        step(physicsClientId=cid)
                elapsed += time.perf_counter() - start
                if repeat == 0 and done == 0:
                    first_state = sim.joint_state()
                done += len(chunk)
            best = min(best, elapsed)
        return steps / best, first_state
    finally:
        sim.close()
