"""The compiled extensions' diagnostics: which are built, which copy shadows which, the warning.

Five optional C extensions serve the hot paths, each with a pure-Python twin that gives the same
results (slower): ``smcspo_gym.sim._substeps`` (the physics substeps, ``_substeps.c``),
``smcspo_gym.sim._rigid`` (the ``"rigid"`` nominal model's mass matrix, ``_rigid.c``),
``agents._kernel`` (the small dense kernel :mod:`agents.kernel`, ``smallmat.h``),
``agents._laws`` (SMCSPO's per-joint law) and ``agents.observers._steps`` (the SO/SPO
boundary-layer step and Levant's differentiator). An editable
install (``pip install -e .``) builds them in the source tree; a regular ``pip install .`` builds
them into site-packages only, so a script run from the repository's root (its folder first on
``sys.path``) imports the source tree, where none is built: :func:`shadowed_builds` finds that
case and :func:`not_built_message` says so, with the slowdown measured for the arm.

The source tree is not made to load the other copy's binaries: they were built from whatever
that copy's sources were, and a stale binary would silently run other physics than the Python
twin beside it.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path

from agents import kernel

try:
    from smcspo_gym.sim import _substeps
except ImportError:  # not built (no C compiler at install time): the Python loop is used
    _substeps = None
try:
    from smcspo_gym.sim import _rigid
except ImportError:  # not built: the numpy mass matrix serves
    _rigid = None

#: Largest arm the compiled substep loop serves, every drive term included: the kernel's
#: (``agents.kernel.MAX_N``), whose Cholesky factor inverts ``M + A`` above 3x3.
NATIVE_MAX_JOINTS = kernel.MAX_N
#: Largest arm the compiled loop serves with armature or Coulomb friction: the same since the
#: kernel (3 before, when the loop had only the closed-form inverses).
NATIVE_MAX_JOINTS_INVERSE = NATIVE_MAX_JOINTS

#: The compiled extensions, as ``(module, package folder, file stem)``.
EXTENSIONS = (
    ("smcspo_gym.sim._substeps", "smcspo_gym/sim", "_substeps"),
    ("smcspo_gym.sim._rigid", "smcspo_gym/sim", "_rigid"),
    ("agents._kernel", "agents", "_kernel"),
    ("agents._laws", "agents", "_laws"),
    ("agents.observers._steps", "agents/observers", "_steps"),
)
#: What each extension computes, for the messages.
ROLES = {
    "smcspo_gym.sim._substeps": "the physics substeps",
    "smcspo_gym.sim._rigid": "the rigid nominal model's mass matrix",
    "agents._kernel": "the small-matrix kernel",
    "agents._laws": "SMCSPO's law",
    "agents.observers._steps": "the sliding observers' and Levant's steps",
}

#: How many times slower a closed loop runs (``env.step`` and ``SMCSPO.predict``, defaults) with
#: none of the first three extensions built (``_substeps``, ``_rigid``, ``_kernel``; measured
#: before ``_laws`` and ``_steps`` existed) than with them, per built-in arm: the best of three
#: runs of 1000 steps each way (SCARA 0.200 s and 0.277 s, PUMA 0.427 s and 0.643 s, Panda
#: 0.291 s and 6.10 s), on the shared 2-core machine (load average about 10) at the commit that
#: added this table. ``scripts/measure_unbuilt_slowdown.py`` remeasures it. The Panda's cost is
#: mostly its ``"rigid"`` nominal mass matrix in numpy.
SLOWDOWN = {"SCARA": 1.4, "PUMA560": 1.5, "Panda": 21.0}

#: Messages already warned in this process (:func:`warn_not_built` warns once each).
_warned: set[str] = set()


def native_available() -> bool:
    """Whether the compiled physics loop ``smcspo_gym.sim._substeps`` is built and importable."""
    return _substeps is not None


def _importable(module: str) -> bool:
    """Whether the compiled ``module`` imports here (it is built in this copy)."""
    import importlib

    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True


def missing_extensions(*, substeps_built: bool | None = None) -> list[str]:
    """The compiled extensions of :data:`EXTENSIONS` that this copy cannot import.

    Args:
        substeps_built: Whether ``_substeps`` counts as built (the simulator's own view of it);
            ``None``: whether it imported here.
    """
    substeps = native_available() if substeps_built is None else substeps_built
    built = {
        "smcspo_gym.sim._substeps": substeps,
        "smcspo_gym.sim._rigid": _rigid is not None,
        "agents._kernel": kernel.native_available(),
        "agents._laws": _importable("agents._laws"),
        "agents.observers._steps": _importable("agents.observers._steps"),
    }
    return [name for name, _, _ in EXTENSIONS if not built[name]]


def _package_roots(top: str) -> list[Path]:
    """Every folder the top-level package ``top`` could be imported from: sys.path and finders."""
    from importlib.machinery import PathFinder

    roots: list[Path] = [Path(entry or os.getcwd()) / top for entry in sys.path]
    for finder in sys.meta_path:
        if finder is PathFinder or not hasattr(finder, "find_spec"):
            continue
        try:
            spec = finder.find_spec(top, None)
        except Exception:  # a finder we do not know; it has nothing for us
            continue
        if spec is not None and spec.submodule_search_locations:
            roots += [Path(p) for p in spec.submodule_search_locations]
    return roots


def shadowed_builds() -> list[Path]:
    """Built extensions of other copies of this package on the import path (see the module).

    When this copy lacks an extension but another copy has it built, this copy shadows it:
    typically a script run from the repository's root after a regular ``pip install .``. Looks
    at every ``sys.path`` entry and at what the other import finders (an editable install's)
    would load, for each of :data:`EXTENSIONS`.
    """
    from importlib.machinery import EXTENSION_SUFFIXES

    here = Path(__file__).resolve().parents[2]  # the folder holding smcspo_gym/ and agents/
    found: list[Path] = []
    for _, folder, stem in EXTENSIONS:
        top, _, sub = folder.partition("/")
        for root in _package_roots(top):
            try:
                if root.resolve() == here / top or not root.is_dir():
                    continue
            except OSError:
                continue
            for suffix in EXTENSION_SUFFIXES:
                built = root.joinpath(*sub.split("/") if sub else (), f"{stem}{suffix}")
                if built.is_file() and built not in found:
                    found.append(built)
    return found


def _slowdown(arm: str | None) -> str:
    factor = SLOWDOWN.get(arm or "")
    if factor is not None:
        return (
            f"up to about {factor:g} times as slowly on {arm} (measured without _substeps, "
            "_rigid and _kernel)"
        )
    low, high = min(SLOWDOWN.values()), max(SLOWDOWN.values())
    return (
        f"up to {low:g} to {high:g} times as slowly, depending on the arm (measured on the "
        "built-in ones without _substeps, _rigid and _kernel)"
    )


def not_built_message(arm: str | None = None, *, substeps_built: bool | None = None) -> str:
    """Why compiled extensions are missing here, what it costs on ``arm``, and what to do.

    Args:
        arm: The arm's name (``RobotSpec.name``), for its measured slowdown (:data:`SLOWDOWN`).
        substeps_built: As :func:`missing_extensions`.
    """
    here = Path(__file__).resolve().parent.parent
    missing = missing_extensions(substeps_built=substeps_built) or [EXTENSIONS[0][0]]
    names = ", ".join(missing) + (" is" if len(missing) == 1 else " are")
    roles = ", ".join(ROLES[name] for name in missing)
    runs = f"{roles} {'runs' if len(missing) == 1 else 'run'} in Python"
    cost = f"the same results, {_slowdown(arm)}"
    shadowed = shadowed_builds()
    if shadowed:
        # Count extensions, not files: several other copies (an install and a build folder) may
        # each hold one of the same extension.
        kinds = len({p.name.split(".", 1)[0] for p in shadowed})
        return (
            f"smcspo_gym was imported from {here}, where {names} not built; this copy shadows "
            f"the one at {shadowed[0].parents[1]}, which has {kinds} of them built, so "
            f"{runs}, with {cost}. This happens when a script is run from the repository's root "
            "after pip install . (the folder of the script comes first on sys.path). Run it "
            "from another folder, or install in editable mode (pip install -e .), which builds "
            "the extensions in the source tree"
        )
    return (
        f"{names} not built: {runs}, with {cost}; reinstall smcspo-gym where a C compiler is "
        "available to build them"
    )


def warn_not_built(
    arm: str | None = None, *, substeps_built: bool | None = None, stacklevel: int = 2
) -> None:
    """Warn (``RuntimeWarning``) with :func:`not_built_message`, once per message and process.

    ``stacklevel`` counts as :func:`warnings.warn`'s does from the caller of this function.
    """
    message = not_built_message(arm, substeps_built=substeps_built)
    if message not in _warned:
        _warned.add(message)
        warnings.warn(message, RuntimeWarning, stacklevel=stacklevel + 1)
