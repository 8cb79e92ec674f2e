"""The one atomic writer of the package: text, bytes, JSON and CSV files, and files made by others.

Every file the package writes (``smcspo-eval``'s results and figures, ``smcspo-bench``'s JSON,
``smcspo-train``'s run folder) goes through here, with one set of guarantees:

- **Atomic.** The data goes to a temporary file in the target's folder, is flushed and
  ``fsync``-ed, and is then renamed over the target with :func:`os.replace`. A reader sees the old
  file or the new one, never half of one; a failure or an interrupt (also ``KeyboardInterrupt``)
  leaves the old file as it was and no temporary file behind.
- **The usual mode.** A new file gets ``0666 & ~umask`` (0644 under the common umask 022), not the
  0600 of :func:`tempfile.mkstemp`.
- **No NaN in JSON.** ``NaN`` and ``inf`` are not JSON; :func:`write_json` refuses them with a
  ``ValueError`` that names the file and the place of the first one, instead of writing a file
  that strict readers reject.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "append_line",
    "csv_text",
    "json_text",
    "atomic_path",
    "file_mode",
    "write_bytes",
    "write_csv",
    "write_block",
    "write_json",
    "write_text",
]


def file_mode() -> int:
    """The mode a new file gets under the current umask: ``0o666 & ~umask``."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that wants a file name; renamed on success.

    For writers that cannot take a file object (SB3's ``model.save``, matplotlib): they write to
    the yielded path, which is then fsync-ed, given the usual mode and renamed over ``path``. On
    an exception the temporary file is removed and ``path`` is left as it was.

    Args:
        path: The target file. Its folder is created if missing.
        suffix: The temporary file's ending (SB3 appends ``.zip`` to a name without it, so pass
            ``".zip"`` there).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, file_mode())
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see the module docstring). Returns the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, file_mode())
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically. Returns the path."""
    return write_bytes(path, text.encode("utf-8"))


def write_block(path: str | os.PathLike[str], begin: str, end: str, content: str) -> Path:
    """Put ``content`` between a page's ``begin`` and ``end`` lines (a generated block), atomically.

    The rest of the page is kept as it is: ``begin``, a newline, ``content`` without its
    trailing whitespace, a newline, ``end``.

    Raises:
        ValueError: If the page lacks either line (the message names the page and both).
    """
    target = Path(path)
    text = target.read_text(encoding="utf-8")
    if begin not in text or end not in text:
        raise ValueError(f"{target}: no generated block (add the lines {begin!r} and {end!r})")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    return write_text(target, f"{head}{begin}\n{content.rstrip()}\n{end}{tail}")


def _first_non_finite(value: Any, where: str = "") -> str | None:
    """The JSON path of the first NaN or infinity in ``value``, or ``None``."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (where or "the top level")
    if isinstance(value, Mapping):
        for key, item in value.items():
            found = _first_non_finite(item, f"{where}[{key!r}]")
            if found is not None:
                return found
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            found = _first_non_finite(item, f"{where}[{i}]")
            if found is not None:
                return found
    return None


def json_text(data: Any, *, path: str | os.PathLike[str] = "<json>") -> str:
    """``data`` as indented JSON text with a final newline; NaN and infinity refused.

    Raises:
        ValueError: For a NaN or an infinity, naming ``path`` and where in ``data`` it is.
    """
    try:
        return json.dumps(data, indent=2, allow_nan=False) + "\n"
    except ValueError:
        where = _first_non_finite(data)
        raise ValueError(
            f"refusing to write {os.fspath(path)}: JSON has no NaN or infinity, and "
            f"{where or 'a value'} is not finite"
        ) from None


def write_json(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically, refusing NaN and infinity.

    Raises:
        ValueError: For a NaN or an infinity anywhere in ``data``; nothing is written.
        TypeError: For a value JSON cannot hold.
    """
    return write_text(path, json_text(data, path=path))


def csv_text(rows: Iterable[Mapping[str, Any]], fieldnames: Sequence[str]) -> str:
    """Rows as CSV text with a header line, lines ending in a newline."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(fieldnames), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def write_csv(
    path: str | os.PathLike[str], rows: Iterable[Mapping[str, Any]], fieldnames: Sequence[str]
) -> Path:
    """Write rows as CSV (a header, then one line a row) to ``path`` atomically."""
    return write_text(path, csv_text(rows, fieldnames))


def append_line(path: str | os.PathLike[str], line: str) -> None:
    """Append one line to ``path`` with a single ``write`` on an ``O_APPEND`` descriptor, fsync-ed.

    One ``write`` of a line to a local file opened for appending lands whole, after what is there,
    also with several writers; the fsync makes it durable before this returns. A new file gets
    the usual mode. For logs of records that must survive a kill (a sweep's rows).

    Raises:
        ValueError: If ``line`` holds a newline other than at its end.
    """
    text = line if line.endswith("\n") else line + "\n"
    if "\n" in text[:-1]:
        raise ValueError("append_line takes one line; the text holds a line break")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(target, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        os.write(fd, text.encode("utf-8"))
        os.fsync(fd)
    finally:
        os.close(fd)
