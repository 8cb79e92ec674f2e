"""Untrusted model files: loading a model.zip never unpickles its ``data`` or runs its pickles.

SB3 stores some model attributes as base64 cloudpickle in the zip's ``data`` JSON and the
weights as torch files. A pickle can run code when loaded: each test below builds a model file
whose pickles would create a marker file when unpickled, and checks that loading it through
:func:`smcspo_gym.rl.policies.load_trained` (as ``smcspo-eval --agents residual:PATH`` does)
never creates the marker.
"""

from __future__ import annotations

import base64
import io
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402

import smcspo_gym  # noqa: E402, F401 - registers the envs
from smcspo_gym.rl.policies import load_trained, pickled_entries  # noqa: E402

pytestmark = pytest.mark.rl

SHORT = {"episode_seconds": 0.05}


class _Marker:
    """Unpickling this calls ``open(path, "w")``: the file appearing means the pickle ran."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.path, "w"))


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real pure-RL SAC model of PUMA560-v0 (short episodes) with its config.json."""
    from stable_baselines3 import SAC

    folder = tmp_path_factory.mktemp("model")
    env = gym.make("PUMA560-v0", **SHORT)
    try:
        SAC("MlpPolicy", env, buffer_size=10, device="cpu", seed=0).save(folder / "model.zip")
    finally:
        env.close()
    config = {"algo": "sac", "residual": None, "env_id": "PUMA560-v0", "env_kwargs": SHORT}
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def _rewrite(saved: Path, folder: Path, change: dict[str, bytes | None]) -> Path:
    """A copy of the saved run whose zip entries in ``change`` are replaced (None: as is)."""
    folder.mkdir()
    with zipfile.ZipFile(saved / "model.zip") as src:
        entries = {name: src.read(name) for name in src.namelist()}
    entries.update({k: v for k, v in change.items() if v is not None})
    with zipfile.ZipFile(folder / "model.zip", "w") as dst:
        for name, data in entries.items():
            dst.writestr(name, data)
    (folder / "config.json").write_bytes((saved / "config.json").read_bytes())
    return folder


def _poisoned_data(saved: Path, marker: Path, extra: str | None = None) -> bytes:
    """The ``data`` JSON with every pickled entry replaced by the marker pickle."""
    with zipfile.ZipFile(saved / "model.zip") as src:
        data = json.loads(src.read("data"))
    payload = base64.b64encode(pickle.dumps(_Marker(marker))).decode()
    for key, value in data.items():
        if isinstance(value, dict) and ":serialized:" in value:
            data[key] = {":type:": value.get(":type:", ""), ":serialized:": payload}
    if extra is not None:
        data[extra] = {":type:": "<class 'object'>", ":serialized:": payload}
    return json.dumps(data).encode()


def test_the_marker_pickle_really_runs_when_unpickled(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    pickle.loads(pickle.dumps(_Marker(marker)))  # noqa: S301 - the point of the test
    assert marker.exists()


def test_the_saved_model_holds_pickled_entries(saved: Path) -> None:
    pickled = pickled_entries(str(saved / "model.zip"))
    assert {"observation_space", "action_space", "policy_class", "lr_schedule"} <= set(pickled)


def test_a_model_whose_pickles_are_malicious_loads_without_running_them(
    saved: Path, tmp_path: Path
) -> None:
    marker = tmp_path / "ran"
    run = _rewrite(saved, tmp_path / "run", {"data": _poisoned_data(saved, marker)})
    env, model = load_trained(run, "PUMA560-v0", SHORT)
    try:
        assert not marker.exists()
        # and it is the same policy: the weights came from policy.pth
        _, intact = load_trained(saved, "PUMA560-v0", SHORT)
        obs, _ = env.reset(seed=0)
        np.testing.assert_array_equal(
            model.predict(obs, deterministic=True)[0], intact.predict(obs, deterministic=True)[0]
        )
    finally:
        env.close()
    # SB3's own loader, without our replacements, runs the file's pickle
    import contextlib

    from stable_baselines3 import SAC

    with contextlib.suppress(Exception):
        SAC.load(run / "model.zip", device="cpu")
    assert marker.exists()


def test_a_pickled_entry_with_no_replacement_is_refused_unrun(saved: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    data = _poisoned_data(saved, marker, extra="surprise")
    run = _rewrite(saved, tmp_path / "run", {"data": data})
    with pytest.raises(ValueError, match="surprise"):
        load_trained(run, "PUMA560-v0", SHORT)
    assert not marker.exists()


def test_malicious_weights_are_refused_unrun(saved: Path, tmp_path: Path) -> None:
    import torch

    marker = tmp_path / "ran"
    buffer = io.BytesIO()
    torch.save({"weights": _Marker(marker)}, buffer)
    run = _rewrite(saved, tmp_path / "run", {"policy.pth": buffer.getvalue()})
    with pytest.raises(ValueError, match="not plain tensors"):
        load_trained(run, "PUMA560-v0", SHORT)
    assert not marker.exists()
