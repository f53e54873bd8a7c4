"""The package's one output layer: destinations checked first, complete files only (with the mode a
plain open() gives), special files written through, and a command's outputs all or nothing."""

from __future__ import annotations

import os
import socket
import stat
import threading
from pathlib import Path

import pytest
from ringdot.errors import ConfigError
from ringdot.fileio import (
    OutputSet,
    atomic_output,
    check_output,
    commit,
    temp_beside,
    write_text,
)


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


# ---- destinations, checked before any work ------------------------------------------------


@pytest.mark.parametrize(
    "make, needle",
    [
        (lambda d: d / "nodir" / "out.jsonl", "folder"),
        (
            lambda d: (d / "file.txt").write_text("x") and d / "file.txt" / "out.jsonl",
            "not a folder",
        ),
        (lambda d: d, "is a folder"),
        (lambda d: Path("/proc/ringdot-out.jsonl"), "cannot create a file in /proc"),
        (lambda d: "", "empty path"),
    ],
    ids=["missing-folder", "file-as-folder", "folder-as-file", "unwritable-folder", "empty"],
)
def test_unwritable_destinations_are_refused_with_the_option_named(tmp_path, make, needle):
    with pytest.raises(ConfigError, match=needle) as err:
        check_output(make(tmp_path), "--out")
    assert str(err.value).startswith("--out")
    assert "\n" not in str(err.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(ConfigError, match="cannot create a file"):
        check_output(ro / "out.jsonl", "--out")


def test_socket_is_refused_not_replaced(tmp_path):
    path = tmp_path / "s.sock"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(path))
    try:
        with pytest.raises(ConfigError, match="refusing to replace"):
            check_output(path, "--out")
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
    finally:
        sock.close()


def test_stdout_and_devices_are_streams():
    assert check_output("-").stream and check_output("-").final is None
    null = check_output("/dev/null")
    assert null.stream and null.final == Path("/dev/null")
    with pytest.raises(ConfigError, match="folder"):
        check_output("-", "--out", folder=True)


def test_folder_output_needs_a_new_or_empty_folder(tmp_path):
    assert not check_output(tmp_path / "frames", folder=True).stream
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(ConfigError, match="new or empty folder"):
        check_output(tmp_path / "full", "--out", folder=True)
    with pytest.raises(ConfigError, match="not a folder"):
        check_output(tmp_path / "full" / "x", "--out", folder=True)


# ---- writing through special files ----------------------------------------------------------


def test_symlink_stays_a_link_and_its_target_is_replaced(tmp_path):
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "poses.jsonl"
    target.write_text("old\n")
    link = tmp_path / "link.jsonl"
    link.symlink_to(target)
    write_text(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new\n"
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["poses.jsonl"]


def test_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.jsonl"
    link.symlink_to(tmp_path / "made.jsonl")
    write_text(link, "x\n")
    assert link.is_symlink() and (tmp_path / "made.jsonl").read_text() == "x\n"


def test_fifo_receives_the_bytes_and_stays_a_fifo(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    write_text(fifo, "through the pipe\n")
    reader.join(timeout=10)
    assert got == [b"through the pipe\n"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert list(tmp_path.iterdir()) == [fifo]


def test_dev_null_is_written_not_replaced():
    before = os.lstat("/dev/null")
    write_text("/dev/null", "discarded\n")
    after = os.lstat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev


def test_dash_streams_to_stdout(capfdbinary):
    write_text("-", "on stdout\n")
    assert capfdbinary.readouterr().out == b"on stdout\n"


# ---- output sets: all or nothing ------------------------------------------------------------


def test_set_installs_all_outputs_only_at_the_end(tmp_path):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.png"
    with OutputSet({"--out": a, "--plot": b, "--unused": None}):
        write_text(a, "a\n")
        assert not a.exists()  # held back until the command succeeds
        with atomic_output(b, ".png") as tmp:
            tmp.write_bytes(b"png")
    assert a.read_text() == "a\n" and b.read_bytes() == b"png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.jsonl", "b.png"]


@pytest.mark.parametrize("failure", [RuntimeError, KeyboardInterrupt])
def test_failing_command_leaves_no_output_at_all(tmp_path, failure):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    b.write_text("old\n")
    with pytest.raises(failure), OutputSet({"--out": a, "--plot": b}):
        write_text(a, "a\n")
        write_text(b, "b\n")
        tmp = temp_beside(a)  # a writer still busy when the command fails
        tmp.write_text("half")
        raise failure()
    assert not a.exists() and b.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.jsonl"]


def test_set_checks_every_destination_before_any_work(tmp_path):
    with pytest.raises(ConfigError, match="--plot .*folder"):
        OutputSet({"--out": tmp_path / "p.jsonl", "--plot": tmp_path / "nodir" / "map.png"})
    assert list(tmp_path.iterdir()) == []


def test_set_refuses_one_file_for_two_options(tmp_path):
    with pytest.raises(ConfigError, match="--plot .*same destination as --out"):
        OutputSet({"--out": tmp_path / "x", "--plot": str(tmp_path) + "/./x"})
    with pytest.raises(ConfigError, match="same destination"):
        OutputSet({"--out": "-", "--plot": "-"})
    OutputSet({"--out": "/dev/null", "--plot": "/dev/null"})  # a sink can take both


def test_set_writing_to_stdout_sends_messages_to_stderr(capfdbinary, tmp_path):
    with OutputSet({"--out": "-"}):
        print("wrote it")
        write_text("-", "data\n")
    cap = capfdbinary.readouterr()
    assert cap.out == b"data\n" and cap.err == b"wrote it\n"
