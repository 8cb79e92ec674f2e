"""Old module paths that moved in 0.2: each goes on working for one release, with a warning.

The old paths are no files. :data:`MOVED` is their one table, and :class:`AliasFinder`, a
finder and loader on :data:`sys.meta_path` (installed when ``smcspo_gym`` is imported), serves
them: ``import smcspo_gym.env``, ``from smcspo_gym.env import ArmTrackingEnv``,
``importlib.import_module("smcspo_gym.env")`` and a pickle naming ``smcspo_gym.env.X`` all get
the new module object itself (:mod:`smcspo_gym.envs.tracking`), so every name (private ones
too) and every monkeypatch behave as before. The first import of an old path in a process
warns once (``DeprecationWarning``, naming both paths); later ones find it in
:data:`sys.modules`, as any import does.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from types import ModuleType

#: Old path -> new path, for every module that moved in 0.2.
MOVED: dict[str, str] = {
    "smcspo_gym.env": "smcspo_gym.envs.tracking",
    "smcspo_gym.robots": "smcspo_gym.envs.robots",
    "smcspo_gym.nominal": "smcspo_gym.envs.nominal",
    "smcspo_gym.sensors": "smcspo_gym.envs.sensors",
    "smcspo_gym.trajectories": "smcspo_gym.envs.trajectories",
    "smcspo_gym.wrappers": "smcspo_gym.envs.wrappers",
    "smcspo_gym.options": "smcspo_gym.envs.options",
    "smcspo_gym.linalg": "smcspo_gym.sim.linalg",
    "smcspo_gym.claims": "smcspo_gym.evaluation.claims",
    "smcspo_gym.report": "smcspo_gym.evaluation.report",
    "smcspo_gym.records": "smcspo_gym.evaluation.records",
    "smcspo_gym.figures": "smcspo_gym.evaluation.figures",
    "smcspo_gym.training": "smcspo_gym.rl.train",
    "smcspo_gym.rl_evaluation": "smcspo_gym.rl.evaluate",
    "smcspo_gym.policies": "smcspo_gym.rl.policies",
}


def message(old: str) -> str:
    """The warning for the old path ``old``."""
    return f"{old} moved to {MOVED[old]}; the old path will be removed in the next release"


class AliasFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds the old paths of :data:`MOVED` and loads each as its new module, with a warning.

    The import system makes a placeholder module for the old name and calls
    :meth:`exec_module`, which binds :data:`sys.modules` ``[old]`` to the new module; the import
    statement then returns what :data:`sys.modules` holds, the new module itself (and binds it
    as the ``smcspo_gym`` attribute).
    """

    def find_spec(
        self, fullname: str, path: object = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        """A spec served by this loader for an old path, else ``None`` (not ours)."""
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> None:
        """The default placeholder module (replaced in :meth:`exec_module`)."""
        return None

    def exec_module(self, module: ModuleType) -> None:
        """Warn, then make the old name the new module in :data:`sys.modules`."""
        old = module.__name__
        # stacklevel 2: the frames of importlib._bootstrap are skipped, so the warning points
        # at the user's import statement.
        warnings.warn(message(old), DeprecationWarning, stacklevel=2)
        sys.modules[old] = importlib.import_module(MOVED[old])


def install() -> None:
    """Put one :class:`AliasFinder` at the end of :data:`sys.meta_path` (idempotent)."""
    if not any(isinstance(finder, AliasFinder) for finder in sys.meta_path):
        sys.meta_path.append(AliasFinder())
