"""Output files for every writer in the package: checked before the work, complete or absent after.

Destinations (:func:`check_output`). A destination is checked before any work starts: its folder
must exist, be a folder and accept a new file (probed by creating one, because ``os.access`` says
yes to root even on a read-only mount), and the path must not be a folder. Existing special files
are written *through*, never replaced by a regular file:

* ``-`` is standard output;
* a FIFO or a character device (``/dev/null``, ``/dev/stdout``, a terminal) is opened and the
  finished bytes are streamed into it;
* a symlink is followed: its target is replaced atomically in the target's folder and the link
  stays a link.

Sockets and block devices are refused.

Atomicity. A writer writes to a temporary file (:func:`temp_beside`) and :func:`commit` s it; for a
regular file that is a rename over the destination, so no half-written file is ever visible. The
result gets the mode a plain ``open()`` would have given (0666 minus the umask), not ``mkstemp``'s
0600.

Transactions (:class:`OutputSet`). A command opens one set with all its destinations; while it is
open, :func:`commit` only records the finished temporary file. When the command succeeds every
output is installed, in the order the writers finished; when it fails (an error, Ctrl-C) every
temporary file is removed, so a failing command leaves no output at all. While a set writes to
standard output, the command's own messages go to stderr, so stdout carries only the file.
"""

from __future__ import annotations

import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from ringdot.errors import ConfigError

STDOUT = "-"


@dataclass(frozen=True)
class OutputTarget:
    """A checked destination: where the bytes end and how they get there."""

    given: str  # as the user wrote it
    final: Path | None  # the file that receives the bytes (symlinks followed); None: stdout
    stream: bool  # an existing FIFO, device or stdout: bytes are copied in, nothing is renamed
    label: str  # "--out p.jsonl", for messages

    @property
    def temp_dir(self) -> Path:
        """Where the temporary file goes: beside the file (same file system, so the rename is
        atomic), or the system temp folder for a stream (never create files in /dev)."""
        if self.stream or self.final is None:
            return Path(tempfile.gettempdir())
        return self.final.parent


def _key(path: str | os.PathLike) -> str:
    return os.fspath(Path(path))


def check_output(
    path: str | os.PathLike, option: str | None = None, *, folder: bool = False
) -> OutputTarget:
    """Check that ``path`` can receive a new file (or, with ``folder``, a new folder).

    Raises :class:`ConfigError` naming ``option`` and the path when it cannot.
    """
    text = os.fspath(path)
    label = f"{option} {text}" if option else text

    def fail(why: str) -> ConfigError:
        return ConfigError(f"{label}: {why}")

    if text == "":
        raise ConfigError(f"{option or 'output'}: empty path")
    if text == STDOUT:
        if folder:
            raise fail("standard output cannot take a folder of files")
        return OutputTarget(text, None, True, label)
    given = Path(text)
    try:
        st: os.stat_result | None = os.stat(given)  # follows symlinks
    except (FileNotFoundError, NotADirectoryError):
        # new, or a dangling symlink (its target gets created); the folder is checked below
        st = None
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    if st is not None and given.is_symlink() and _is_stdout(st):  # /dev/stdout, /dev/fd/1
        if folder:
            raise fail("standard output cannot take a folder of files")
        return OutputTarget(text, None, True, label)
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            if not folder:
                raise fail("is a folder")
            if any(os.scandir(given)):
                raise fail("expected a new or empty folder")
        elif stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode):
            if folder:
                raise fail("a FIFO or device cannot take a folder of files")
            if not os.access(given, os.W_OK):
                raise fail("permission denied")
            # opened through the link when written: /proc magic links have no real path
            return OutputTarget(text, given, True, label)
        elif not stat.S_ISREG(st.st_mode):
            raise fail("not a regular file, FIFO or character device; refusing to replace it")
        elif folder:
            raise fail("exists and is not a folder")
    # a symlink stays: its target is what gets replaced, in the target's folder
    final = Path(os.path.realpath(given)) if given.is_symlink() else given
    parent = final.parent
    if not parent.exists():
        raise fail(f"folder {parent} does not exist")
    if not parent.is_dir():
        raise fail(f"{parent} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".ringdot-probe-", dir=parent)
    except OSError as exc:
        raise fail(f"cannot create a file in {parent}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(probe)
    return OutputTarget(text, final, False, label)


def _is_stdout(st: os.stat_result) -> bool:
    try:
        out = os.fstat(sys.stdout.fileno())
    except (OSError, ValueError):  # stdout replaced by an object without a descriptor
        return False
    return (st.st_dev, st.st_ino) == (out.st_dev, out.st_ino)


class OutputSet:
    """All outputs of one command, checked when the set is made, installed together on success.

    ``destinations`` maps option names to paths (``None``: option not given); the options named in
    ``folders`` take a new folder instead of a file. Use as a context manager around the work.
    """

    def __init__(
        self,
        destinations: Mapping[str, str | os.PathLike | None],
        folders: tuple[str, ...] = (),
    ) -> None:
        self.targets: dict[str, OutputTarget] = {}
        seen: dict[str, str] = {}
        for option, path in destinations.items():
            if path is None:
                continue
            target = check_output(path, option, folder=option in folders)
            same = STDOUT if target.final is None else os.path.realpath(target.final)
            if same in seen and not (target.stream and target.final is not None):
                raise ConfigError(f"{target.label}: same destination as {seen[same]}")
            seen[same] = option
            self.targets[_key(path)] = target
        self._temps: list[Path] = []
        self._pending: list[tuple[Path, OutputTarget]] = []
        self._stdout: IO[str] | None = None

    @property
    def uses_stdout(self) -> bool:
        return any(t.final is None for t in self.targets.values())

    def target(self, path: str | os.PathLike, folder: bool = False) -> OutputTarget:
        return self.targets.get(_key(path)) or check_output(path, folder=folder)

    def __enter__(self) -> OutputSet:
        _active.append(self)
        if self.uses_stdout:
            self._stdout, sys.stdout = sys.stdout, sys.stderr
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool:
        _active.remove(self)
        if self._stdout is not None:
            sys.stdout, self._stdout = self._stdout, None
        if exc_type is not None:
            for tmp in self._temps:
                discard(tmp)
            return False
        outer = _active[-1] if _active else None
        if outer is not None:  # a nested set hands its outputs on to the enclosing one
            outer._temps += self._temps
            outer._pending += self._pending
            return False
        pending, self._pending = self._pending, []
        try:
            while pending:
                tmp, target = pending.pop(0)
                _install(tmp, target)
        finally:
            for tmp, _ in pending:
                discard(tmp)
        return False


_active: list[OutputSet] = []  # a plain list, not a ContextVar: writers in worker threads join in


def _target(path: str | os.PathLike, folder: bool = False) -> OutputTarget:
    return _active[-1].target(path, folder) if _active else check_output(path, folder=folder)


def temp_beside(path: str | os.PathLike, suffix: str = ".tmp") -> Path:
    """Create an empty temporary file for the output ``path`` (checked first, see module doc)."""
    target = _target(path)
    name = "stdout" if target.final is None else target.final.name
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=suffix, dir=target.temp_dir)
    os.close(fd)
    if _active:
        _active[-1]._temps.append(Path(tmp))
    return Path(tmp)


def commit(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Put the finished ``tmp`` (a file or a folder) at ``path``; inside an :class:`OutputSet`
    this happens when the set closes without an error."""
    tmp = Path(tmp)
    target = _target(path, folder=tmp.is_dir())
    if _active:
        if tmp not in _active[-1]._temps:
            _active[-1]._temps.append(tmp)
        _active[-1]._pending.append((tmp, target))
        return
    _install(tmp, target)


def _install(tmp: Path, target: OutputTarget) -> None:
    if not target.stream:
        assert target.final is not None
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, (0o777 if tmp.is_dir() else 0o666) & ~mask)
        os.replace(tmp, target.final)
        return
    try:
        with open(tmp, "rb") as src:
            if target.final is None:
                sys.stdout.flush()
                out = sys.stdout.buffer
                shutil.copyfileobj(src, out)
                out.flush()
            else:
                # no O_CREAT: if the FIFO or device went away, fail instead of creating a file
                with os.fdopen(os.open(target.final, os.O_WRONLY), "wb") as out:
                    shutil.copyfileobj(src, out)
    finally:
        discard(tmp)


def discard(tmp: str | os.PathLike) -> None:
    """Remove a temporary file or folder that will not be committed."""
    if os.path.isdir(tmp) and not os.path.islink(tmp):
        shutil.rmtree(tmp, ignore_errors=True)
    else:
        Path(tmp).unlink(missing_ok=True)


@contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path to write; it replaces ``path`` if the block succeeds, else it goes.

    ``suffix`` matters to writers that pick the format from the name (``.png``, ``.mkv``).
    """
    tmp = temp_beside(path, suffix)
    try:
        yield tmp
        commit(tmp, path)
    except BaseException:
        discard(tmp)
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_output(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def save_figure(fig: Any, path: str | os.PathLike, dpi: int = 120) -> None:
    """Save a matplotlib figure as PNG atomically."""
    with atomic_output(path, ".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
