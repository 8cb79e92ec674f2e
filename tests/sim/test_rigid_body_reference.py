"""The plant's rigid body against an independent implementation read from the same URDF.

For each arm, the env's PyBullet body (``env.unwrapped.sim``, as simulated: the inertias PyBullet
zeroes restored, massless links massless, non-actuated joints fixed) is compared with
roboticstoolbox-python's model of the same URDF file (its own parser, its own recursive
Newton-Euler ``rne``): the mass matrix ``M(q)``, the gravity torque ``g(q) = rne(q, 0, 0)`` and
the Coriolis and centrifugal torque ``C(q, qd) qd = rne(q, qd, 0)`` without gravity (the
toolbox's ``coriolis()`` and ``gravload()`` fail on URDFs with fixed links after the joints, as
the PUMA's wrist) at 20 random poses within the joint limits (velocities up to
2 rad/s). The toolbox model has every movable joint of the URDF; joints the env does not actuate
are held at zero there (as the env fixes them), and the env's joints are matched by their child
link. The tolerance, 1e-9 relative to the largest entry, is rounding: the two codes agree to
about 1e-14 where they agree at all.

Add an arm by adding an entry to ``ARMS``: a name and a function that makes its env.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pybullet_data
import pytest

import smcspo_gym  # noqa: F401 - registers the ids
from smcspo_gym.envs.robots import RobotSpec
from smcspo_gym.envs.tracking import ArmTrackingEnv
from smcspo_gym.sim import urdf as urdf_model
from smcspo_gym.sim.simulator import asset_path

rtb = pytest.importorskip("roboticstoolbox")

KUKA = str(Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf")
POSES = 20
RELATIVE = 1e-9

#: name -> a function making the env whose plant is checked.
ARMS: dict[str, Callable[[], Any]] = {
    "SCARA-v0": lambda: gym.make("SCARA-v0").unwrapped,
    "PUMA560-v0": lambda: gym.make("PUMA560-v0").unwrapped,
    "kuka_iiwa (from_urdf)": lambda: ArmTrackingEnv(RobotSpec.from_urdf(KUKA)),
}


def _toolbox(path: str) -> Any:
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        links, name, _ = URDF_file(path)
        return rtb.Robot(links, name=name)


@pytest.mark.parametrize("arm", sorted(ARMS))
def test_mass_matrix_gravity_and_coriolis_equal_the_toolboxs(arm: str) -> None:
    env = ARMS[arm]()
    try:
        env.reset(seed=0)
        spec = env.spec_robot
        path = asset_path(spec.urdf)
        robot = _toolbox(path)
        doc = urdf_model.parse(path)
        column = {link.name: link.jindex for link in robot.links if link.isjoint}
        index = np.array([column[doc.joint(name).child] for name in spec.joint_names])
        sim = env.sim
        rng = np.random.default_rng(2024)
        lower, upper = sim.lower, sim.upper
        lower, upper = np.maximum(lower, -np.pi), np.minimum(upper, np.pi)
        for _ in range(POSES):
            q = rng.uniform(lower, upper)
            qd = rng.uniform(-2.0, 2.0, len(q))
            q_full, qd_full = np.zeros(robot.n), np.zeros(robot.n)
            q_full[index], qd_full[index] = q, qd
            m_ref = robot.inertia(q_full)[np.ix_(index, index)]
            rest = np.zeros(robot.n)
            g_ref = robot.rne(q_full, rest, rest, gravity=[0.0, 0.0, -9.81])[index]
            c_ref = robot.rne(q_full, qd_full, rest, gravity=[0.0, 0.0, 0.0])[index]
            m = sim.mass_matrix(q)
            g = sim.bias_torque(q, np.zeros(len(q)))
            c = sim.bias_torque(q, qd) - g
            np.testing.assert_allclose(m, m_ref, rtol=0, atol=RELATIVE * np.abs(m_ref).max())
            scale = max(np.abs(g_ref).max(), np.abs(c_ref).max(), 1.0)
            np.testing.assert_allclose(g, g_ref, rtol=0, atol=RELATIVE * scale)
            np.testing.assert_allclose(c, c_ref, rtol=0, atol=RELATIVE * scale)
    finally:
        env.close()
