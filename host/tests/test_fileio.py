"""The package's one atomic writer: complete files only, with the mode a plain open() gives."""

from __future__ import annotations

import os
import stat

import pytest
from ringdot.fileio import atomic_output, commit, temp_beside, write_text


def _mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


def _default_mode(kind: int) -> int:
    mask = os.umask(0)
    os.umask(mask)
    return kind & ~mask


def test_written_file_has_the_default_mode_not_mkstemps(tmp_path):
    target = tmp_path / "out.txt"
    write_text(target, "hello\n")
    assert target.read_text() == "hello\n"
    assert _mode(target) == _default_mode(0o666)
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_failure_inside_the_block_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "poses.jsonl"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), atomic_output(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash while writing")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["poses.jsonl"]


def test_suffix_is_kept_for_writers_that_choose_the_format_by_name(tmp_path):
    tmp = temp_beside(tmp_path / "map.png", ".png")
    assert tmp.suffix == ".png" and tmp.parent == tmp_path
    tmp.unlink()


def test_committed_folder_gets_the_default_directory_mode(tmp_path):
    import tempfile

    folder = tempfile.mkdtemp(dir=tmp_path)  # 0700, like the PNG-frame writer's staging folder
    commit(folder, tmp_path / "frames")
    assert _mode(tmp_path / "frames") == _default_mode(0o777)
