"""What the command lines share: strict number types, the output-folder check, a closed stdout.

- :func:`non_negative_int` and :func:`non_negative_float` are argparse types that refuse what
  would get through ``int`` and ``float`` and fail later (a negative seed, a NaN or an infinite
  time), with an argparse-style error (exit status 2).
- :func:`prepare_out_folder` creates an output folder and proves it writable through
  :mod:`smcspo_gym.io` before any work; :func:`remove_folders` takes back the folders it made
  when the command then fails.
- :func:`emit` prints to stdout and survives a reader that went away (``smcspo-eval | head``):
  on ``BrokenPipeError`` stdout is pointed at ``os.devnull``, as the Python documentation
  recommends (the ``signal`` module's note on SIGPIPE), and the command carries on quietly, so
  that its files are still written.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import sys
from pathlib import Path
from typing import NoReturn

from smcspo_gym import io as writer


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE (see --help)`` and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def whole_number(text: str, minimum: int, what: str) -> int:
    """``text`` as an int ``>= minimum``, or an ``ArgumentTypeError`` saying ``expected WHAT``."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An argparse type: a whole number >= 0 (a seed)."""
    return whole_number(text, 0, "a non-negative integer")


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0 (a time, s); NaN and infinity are refused."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return value


def folder_name(text: str) -> str:
    """An argparse type: an output folder's name; an empty one (the current folder) is refused."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            f"expected a folder name, got {text!r} (it would write into the current folder; "
            "give --out . for that)"
        )
    return text


def folder_path(text: str) -> Path:
    """:func:`folder_name` as a :class:`~pathlib.Path`."""
    return Path(folder_name(text))


def prepare_out_folder(folder: Path, prog: str) -> list[Path]:
    """Create ``folder`` (and its missing parents) and write and remove a probe file in it.

    The probe goes through :func:`smcspo_gym.io.write_text`, so it needs what the real writes
    need: a folder that can be created, a temporary file in it, ``fsync`` and a rename.

    Args:
        folder: The output folder.
        prog: The program's name, for the probe file's name.

    Returns:
        The folders this call created, outermost first (for :func:`remove_folders`).

    Raises:
        OSError: If the folder cannot be created or written; nothing is left behind.
    """
    missing: list[Path] = []
    path = folder
    while not os.path.lexists(path) and path.parent != path:
        missing.append(path)
        path = path.parent
    missing.reverse()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = writer.write_text(folder / f".{prog}-write-probe-{os.getpid()}", "")
        probe.unlink()
    except BaseException:
        remove_folders(missing)
        raise
    return missing


def remove_folders(folders: list[Path]) -> None:
    """Remove ``folders`` (outermost first, as :func:`prepare_out_folder` returns) if empty."""
    for path in reversed(folders):
        with contextlib.suppress(OSError):
            path.rmdir()


def mute_stdout() -> None:
    """Point stdout at ``os.devnull``: what was buffered and every later print go nowhere."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, ValueError, io.UnsupportedOperation):
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (lives as long as the process)
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


def emit(text: str) -> bool:
    """Print ``text`` to stdout and flush; ``False`` (and stdout muted) if the reader is gone."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        mute_stdout()
        return False
    return True
