"""The install ships every package of the source tree (an editable install would hide a gap)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Folders of data only (no Python), listed as packages so that their files ship in the wheel.
DATA_PACKAGES = {"smcspo_gym.assets", "smcspo_gym.benchmark.schemas"}


def test_every_package_folder_is_listed_in_pyproject() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for top in ("smcspo_gym", "agents")
        for init in (ROOT / top).rglob("__init__.py")
    }
    assert found, "no package found: the test would pass vacuously"
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"
    assert "smcspo_gym.assets" in listed and config["package-dir"]["smcspo_gym.assets"] == "assets"


def test_every_listed_package_is_a_folder_of_the_source_tree() -> None:
    """No stale entry: a package listed in pyproject.toml but moved or deleted breaks the build."""
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    stale = sorted(
        name
        for name in listed - DATA_PACKAGES
        if not (ROOT.joinpath(*name.split(".")) / "__init__.py").is_file()
    )
    assert stale == []
    schemas = ROOT / "smcspo_gym" / "benchmark" / "schemas"
    assert sorted(schemas.glob("*.schema.json")), "the entry schemas are data of the wheel"
    # the split modules are packages now, and the deprecated paths no files (one alias table)
    assert {"smcspo_gym.bench", "smcspo_gym.evaluation.observers"} <= listed
    assert not (ROOT / "smcspo_gym" / "bench.py").exists()
    assert not (ROOT / "smcspo_gym" / "evaluation" / "observers.py").exists()


def test_every_c_extension_is_listed_optional_and_without_fused_multiply_add() -> None:
    """The five extensions and their C twins' contract: -ffp-contract=off where bits matter.

    ``_substeps.c`` and ``agents/_kernel.c`` share ``agents/smallmat.h``: both find it through
    their include dirs, and the wheel and the sdist carry it (the ``agents`` package data).
    """
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    modules = {m["name"]: m for m in config["ext-modules"]}
    assert set(modules) == {
        "smcspo_gym.sim._substeps",
        "smcspo_gym.sim._rigid",
        "agents._kernel",
        "agents._laws",
        "agents.observers._steps",
    }
    for module in modules.values():
        assert module["optional"] is True
        for source in module["sources"]:
            assert (ROOT / source).is_file()
    # every twin of a Python loop (all but _rigid, which is checked to 1e-12, not bit for bit)
    for name in set(modules) - {"smcspo_gym.sim._rigid"}:
        assert "-ffp-contract=off" in modules[name]["extra-compile-args"], name
    for name in ("smcspo_gym.sim._substeps", "agents._kernel"):
        assert "agents" in modules[name]["include-dirs"]
        assert "agents/smallmat.h" in modules[name]["depends"]
    for source in ("smcspo_gym/sim/_substeps.c", "agents/_kernel.c"):
        assert '#include "smallmat.h"' in (ROOT / source).read_text()
    assert "smallmat.h" in config["package-data"]["agents"]
    # One reader of Python sequences for the agents' three extensions: agents/pyseq.h.
    for name, source in (
        ("agents._kernel", "agents/_kernel.c"),
        ("agents._laws", "agents/_laws.c"),
        ("agents.observers._steps", "agents/observers/_steps.c"),
    ):
        assert '#include "pyseq.h"' in (ROOT / source).read_text()
        assert "agents/pyseq.h" in modules[name]["depends"]
    assert "pyseq.h" in config["package-data"]["agents"]
