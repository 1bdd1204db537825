"""Atomic file output: an error leaves the old file (or none) and no temporary behind."""

from __future__ import annotations

import pytest

from rotorbal.atomic import atomic_path, write_text_atomic


def test_write_replaces_whole_file(tmp_path):
    f = tmp_path / "sub" / "a.csv"
    write_text_atomic(f, "one\n")
    write_text_atomic(f, "two\n")
    assert f.read_text() == "two\n"
    assert [p.name for p in f.parent.iterdir()] == ["a.csv"]


def test_error_keeps_the_old_file_and_no_temporary(tmp_path):
    f = tmp_path / "a.npz"
    f.write_text("old")
    with pytest.raises(RuntimeError, match="writer failed"):
        with atomic_path(f, suffix=".npz") as tmp:
            tmp.write_text("half")
            raise RuntimeError("writer failed")
    assert f.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.npz"]
