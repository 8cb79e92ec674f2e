"""An entry folder: ``manifest.json`` and ``episodes.jsonl``, validated against shipped schemas.

- ``manifest.json`` (``schemas/manifest.schema.json``): the protocol version, the package's
  version and git commit, the agent spec and its hyperparameters, the information it declares
  (:func:`information_class`), the arms it covers, its training seed and budget (learned
  agents), the machine, and the wall and CPU time. Written atomically (:mod:`smcspo_gym.io`).
- ``episodes.jsonl`` (``schemas/episode.schema.json``): one line per episode, appended whole and
  fsync-ed (:func:`smcspo_gym.io.append_line`) as each episode finishes. A last line without
  its newline (the writer was killed mid-write) is dropped when the folder is read for a
  resume; a broken line anywhere else is refused.

A file that does not validate is refused with a ``ValueError`` that names the file, the line
and the field.
"""

from __future__ import annotations

import json
import subprocess
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from smcspo_gym import io

__all__ = [
    "EPISODES_NAME",
    "INFORMATION_CLASSES",
    "MANIFEST_NAME",
    "git_commit",
    "information_class",
    "read_entry",
    "read_episodes",
    "read_manifest",
    "append_row",
    "trained_details",
    "validate",
    "write_manifest",
]

MANIFEST_NAME = "manifest.json"
EPISODES_NAME = "episodes.jsonl"
#: What an entry may use: only ``position-only`` entries are ranked.
INFORMATION_CLASSES = ("position-only", "velocity", "oracle")


@cache
def _validator(kind: str) -> Any:
    import jsonschema

    text = resources.files("smcspo_gym.benchmark").joinpath(f"schemas/{kind}.schema.json")
    schema = json.loads(text.read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(schema)


def validate(kind: str, doc: Any, where: str) -> None:
    """Validate ``doc`` against the ``manifest`` or ``episode`` schema.

    Raises:
        ValueError: Naming ``where`` and the first field that does not validate.
    """
    errors = sorted(_validator(kind).iter_errors(doc), key=lambda e: list(e.absolute_path))
    if not errors:
        return
    error = errors[0]
    field = ".".join(str(p) for p in error.absolute_path) or "(the document)"
    if error.validator == "required":
        missing = error.message.split("'")[1] if "'" in error.message else error.message
        field = f"{field}.{missing}" if error.absolute_path else missing
    raise ValueError(f"{where}: field {field!r} does not validate: {error.message}")


def read_manifest(folder: Path) -> dict[str, Any]:
    """The validated manifest of an entry folder.

    Raises:
        ValueError: If it is missing, not JSON, or does not validate.
    """
    path = Path(folder) / MANIFEST_NAME
    if not path.is_file():
        raise ValueError(f"{folder} is no entry folder: it has no {MANIFEST_NAME}")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None
    validate("manifest", doc, str(path))
    return doc


def read_episodes(folder: Path, drop_torn: bool = False) -> list[dict[str, Any]]:
    """The validated rows of ``episodes.jsonl`` (none if it does not exist).

    Args:
        folder: The entry folder.
        drop_torn: Drop a last line without its newline (and truncate the file to the whole
            lines before it), as a resume does; otherwise such a line is refused.

    Raises:
        ValueError: For a line that is not JSON or does not validate, or a repeated episode.
    """
    path = Path(folder) / EPISODES_NAME
    if not path.exists():
        return []
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        if not drop_torn:
            raise ValueError(f"{path}: the last line is torn (no newline): resume the run")
        whole = data[: data.rfind(b"\n") + 1]
        with open(path, "r+b") as handle:  # drop the torn tail in place, durably
            handle.truncate(len(whole))
            handle.flush()
        data = whole
    rows, seen = [], set()
    for number, line in enumerate(data.decode("utf-8").splitlines(), 1):
        where = f"{path}: line {number}"
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: not JSON ({exc})") from None
        validate("episode", row, where)
        if row["key"] in seen:
            raise ValueError(f"{where}: field 'key' repeats episode {row['key']!r}")
        seen.add(row["key"])
        rows.append(row)
    return rows


def read_entry(folder: Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``(manifest, rows)`` of an entry folder, both validated."""
    return read_manifest(folder), read_episodes(folder)


def append_row(folder: Path, row: dict[str, Any]) -> None:
    """Validate ``row`` and append it to ``episodes.jsonl`` as one whole, fsync-ed line."""
    validate("episode", row, f"episode {row.get('key')!r}")
    line = json.dumps(row, allow_nan=False, separators=(",", ":"))
    io.append_line(Path(folder) / EPISODES_NAME, line)


def write_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    """Validate and write ``manifest.json`` atomically."""
    validate("manifest", manifest, f"{folder}/{MANIFEST_NAME}")
    io.write_json(Path(folder) / MANIFEST_NAME, manifest)


def git_commit() -> str:
    """The package checkout's git commit (``+dirty`` if it has changes), or ``unknown``."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def information_class(spec: str, declared: str | None = None) -> str:
    """What an agent uses, by the agent-name registry: ``position-only``, ``velocity``, ``oracle``.

    - ``smcspo-ff-oracle`` is an oracle (the plant's true friction);
    - an agent whose env gets the tachometer (``smc``, ``ctm``; a factory with
      ``velocity_sensor = True``) uses velocity;
    - a ``MODULE:FACTORY`` declares itself with an ``information`` attribute on its factory
      (one of :data:`INFORMATION_CLASSES`, default ``position-only``), or ``declared``
      (``smcspo-score run --information``);
    - a trained policy is its run's: an oracle or tachometer base, or a tachometer env, makes it
      so;
    - everything else (SMCSPO, the laws on an observer, ``pd-fd``, ``smcspo-ff``) is
      position-only.

    Raises:
        ValueError: For ``declared`` outside the classes, or for an agent that is no factory.
    """
    from smcspo_gym.agent_names import FACTORY_KIND, lookup, needs_velocity

    entry, arg = lookup(spec)
    if declared is not None and declared not in INFORMATION_CLASSES:
        raise ValueError(f"--information must be one of {INFORMATION_CLASSES}, got {declared!r}")
    if declared is not None and entry.kind != FACTORY_KIND:
        raise ValueError("--information is for MODULE:FACTORY agents; the others' is derived")
    if entry.name == "smcspo-ff-oracle":
        return "oracle"
    if entry.kind == FACTORY_KIND:
        from smcspo_gym.factories import resolve_factory

        own = getattr(resolve_factory(str(arg)), "information", None)
        chosen = declared or own or ("velocity" if needs_velocity(spec) else "position-only")
        if chosen not in INFORMATION_CLASSES:
            raise ValueError(f"the factory's information must be one of {INFORMATION_CLASSES}")
        return "velocity" if chosen == "position-only" and needs_velocity(spec) else chosen
    if entry.kind == "trained":
        return _trained_information(str(arg))
    return "velocity" if needs_velocity(spec) else "position-only"


def _trained_information(path: str) -> str:
    """A trained policy's class, from its run's ``config.json`` (base and env options)."""
    from smcspo_gym.agent_names import needs_velocity
    from smcspo_gym.rl.run_dir import read_config, resolve_model_path

    config = read_config(resolve_model_path(path)[1])
    base = (config.get("residual") or {}).get("base") or config.get("base")
    env_kwargs = {**config.get("env_kwargs", {}), **config.get("train_env_kwargs", {})}
    if base == "smcspo-ff-oracle":
        return "oracle"
    if env_kwargs.get("velocity_sensor") or (base and needs_velocity(base)):
        return "velocity"
    return "position-only"


def trained_details(path: str) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """``(hyperparameters, training, env id)`` of a trained policy, from its ``config.json``.

    The training record holds the seed, the protocol it trained on (``None``: the randomised
    eq. (57) references) and the budget: timesteps and parallel envs from ``config.json``, and,
    where the run folder has a ``budget.json`` (:mod:`smcspo_gym.rl.budget`), the steps trained,
    the wall and CPU time summed over its sessions and the machine of its last session.
    """
    from smcspo_gym.rl.budget import read_budget
    from smcspo_gym.rl.run_dir import read_config, resolve_model_path

    config_path = resolve_model_path(path)[1]
    config = read_config(config_path)
    residual = config.get("residual") or {}
    hyper = {
        "algo": config.get("algo"),
        "base": residual.get("base") or config.get("base"),
        "residual": {k: v for k, v in residual.items() if k != "base_kwargs"},
        "train_env_kwargs": config.get("train_env_kwargs", {}),
    }
    if config.get("base_lambda_scale", 1.0) != 1.0:
        hyper["base_lambda_scale"] = config["base_lambda_scale"]
    budget: dict[str, Any] = {"timesteps": config.get("timesteps"), "n_envs": config.get("n_envs")}
    spent = read_budget(Path(config_path).parent)
    if spent is not None:
        budget |= {
            "timesteps_trained": spent["timesteps"],
            "wall_seconds": spent["wall_s"],
            "cpu_seconds": spent["cpu_s"],
            "sessions": len(spent["sessions"]),
            "machine": spent["sessions"][-1]["machine"] if spent["sessions"] else None,
        }
    training = {"seed": config.get("seed"), "protocol": config.get("protocol"), "budget": budget}
    return hyper, training, config.get("env_id")
