"""The one atomic writer: every guarantee, for every kind of file the package writes."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from smcspo_gym import io


def usual_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@pytest.mark.parametrize(
    ("write", "payload", "read"),
    [
        (io.write_text, "first", Path.read_text),
        (io.write_bytes, b"\x00first", Path.read_bytes),
        (io.write_json, {"a": [1, 2.5]}, lambda p: json.loads(p.read_text())),
        (
            lambda p, rows: io.write_csv(p, rows, ["a", "b"]),
            [{"a": 1, "b": "x"}],
            Path.read_text,
        ),
    ],
)
def test_each_writer_makes_its_folder_and_gives_the_usual_mode(
    tmp_path: Path, write: Any, payload: Any, read: Any
) -> None:
    target = tmp_path / "sub" / "out"
    write(target, payload)
    expected = "a,b\n1,x\n" if isinstance(payload, list) else payload
    assert read(target) == expected
    assert target.stat().st_mode & 0o777 == usual_mode()  # not mkstemp's 0600
    assert [p.name for p in target.parent.iterdir()] == ["out"]


def test_a_failed_fsync_leaves_the_old_file_and_no_temporary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.json"
    io.write_json(target, {"old": 1})

    def broken_fsync(_: int) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(io.os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="disk full"):
        io.write_json(target, {"new": 2})
    with pytest.raises(OSError, match="disk full"):
        io.write_text(target, "new")
    assert json.loads(target.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


def test_an_interrupt_midway_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out.txt"
    io.write_text(target, "old")
    real_replace = os.replace

    def interrupted(*_: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(io.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        io.write_text(target, "new")
    monkeypatch.setattr(io.os, "replace", real_replace)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_json_refuses_non_finite_numbers_naming_file_and_place(tmp_path: Path, bad: float) -> None:
    target = tmp_path / "results.json"
    with pytest.raises(ValueError, match=r"results\.json.*\['runs'\]\[1\]\['rms'\]"):
        io.write_json(target, {"runs": [{"rms": 1.0}, {"rms": bad}]})
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_for_writers_that_want_a_file_name(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), io.atomic_path(target, suffix=".zip") as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("the writer failed")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["model.zip"]

    with io.atomic_path(target, suffix=".zip") as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".zip")
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    assert target.stat().st_mode & 0o777 == usual_mode()
    assert [p.name for p in tmp_path.iterdir()] == ["model.zip"]


def test_append_line_adds_whole_lines_and_refuses_line_breaks(tmp_path: Path) -> None:
    target = tmp_path / "rows.csv"
    io.append_line(target, "a,b")
    io.append_line(target, "1,2\n")
    assert target.read_text() == "a,b\n1,2\n"
    assert target.stat().st_mode & 0o777 == usual_mode()
    with pytest.raises(ValueError, match="line break"):
        io.append_line(target, "3,4\n5,6")
    assert target.read_text() == "a,b\n1,2\n"


def test_write_block_replaces_only_what_lies_between_the_two_lines(tmp_path) -> None:
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n<!-- B -->\nold\nlines\n<!-- E -->\n\nafter\n", encoding="utf-8")
    io.write_block(page, "<!-- B -->", "<!-- E -->", "new\n\n")
    assert page.read_text(encoding="utf-8") == "# Title\n\n<!-- B -->\nnew\n<!-- E -->\n\nafter\n"
    with pytest.raises(ValueError, match=r"page\.md: no generated block .*<!-- X -->"):
        io.write_block(page, "<!-- X -->", "<!-- E -->", "new")
    assert "new" in page.read_text(encoding="utf-8")  # a refused block writes nothing
