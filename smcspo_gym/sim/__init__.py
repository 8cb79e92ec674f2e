"""The simulator layer: PyBullet and the drive model, knowing nothing of Gymnasium.

- :mod:`~smcspo_gym.sim.simulator`: :class:`Simulator`, the PyBullet adapter (one client per
  instance, the URDF, state I/O) and the physics substep loop;
- :mod:`~smcspo_gym.sim.world`: the world build at each reset (the URDF, the link data);
- :mod:`~smcspo_gym.sim.native`: which compiled extensions are built, and the warning if not;
- :mod:`~smcspo_gym.sim.linalg`: plain-float small linear algebra for the hot paths;
- ``_substeps``: the same substep loop in C, built at install when a compiler is found.
"""

from smcspo_gym.sim.simulator import (
    GRAVITY,
    Simulator,
    asset_path,
    native_available,
    pybullet,
    quiet_stdout,
    solve_box_friction,
)

__all__ = [
    "GRAVITY",
    "Simulator",
    "asset_path",
    "native_available",
    "pybullet",
    "quiet_stdout",
    "solve_box_friction",
]
