"""The install ships every package of the source tree (an editable install would hide a gap)."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
