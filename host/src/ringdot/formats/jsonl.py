"""Strict JSON lines, shared by the JSONL contracts (detections, bearings, poses, ground truth).

Reading (:func:`iter_jsonl`) goes through :func:`ringdot.formats._text.iter_lines` (NUL bytes,
strict UTF-8, line length cap) and refuses, naming the line:

* ``NaN``, ``Infinity`` and ``-Infinity`` (not JSON; the contracts write ``null`` for "no value");
* numbers that overflow a float (``1e999``) and integers longer than :data:`MAX_INT_DIGITS` (64)
  digits;
* a key repeated within one object (JSON leaves that undefined; Python would keep the last);
* nesting deeper than :data:`MAX_DEPTH` (32) arrays/objects (checked before parsing, so the parser
  never recurses deeply).

Blank lines are skipped, so an empty file is a valid file of no records. Writing
(:class:`JsonlWriter`, :func:`write_jsonl`) goes to a temporary file renamed over the destination
only when complete; NaN and infinities are written as ``null``.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ringdot.errors import FormatError
from ringdot.fileio import commit, discard, temp_beside
from ringdot.formats._text import iter_lines
from ringdot.jsonable import jsonable

MAX_DEPTH = 32
MAX_INT_DIGITS = 64


class _Refused(ValueError):
    pass


def _parse_constant(name: str) -> Any:
    raise _Refused(f"expected a finite number or null, got {name}")


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, val in pairs:
        if key in out:
            raise _Refused(f"expected each key once in an object ({key!r} repeats)")
        out[key] = val
    return out


def _parse_int(text: str) -> int:
    if len(text) > MAX_INT_DIGITS:
        raise _Refused(f"expected an integer of at most {MAX_INT_DIGITS} digits")
    return int(text)


def _parse_float(text: str) -> float:
    val = float(text)
    if not math.isfinite(val):
        raise _Refused(f"expected a finite number, got {text[:20]}")
    return val


_BRACKETS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[{]|[\]}]')


def _depth(line: str) -> int:
    """Deepest bracket nesting outside strings (a cheap scan; unbalanced lines are left to json)."""
    if line.count("[") + line.count("{") <= MAX_DEPTH:
        return 0
    depth = deepest = 0
    for m in _BRACKETS.finditer(line):
        tok = m.group()
        if tok in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif tok in "]}":
            depth -= 1
    return deepest


def parse_json_line(text: str, source: str, lineno: int) -> Any:
    """One JSON value from one line, with the refusals described in the module doc."""
    if _depth(text) > MAX_DEPTH:
        raise FormatError(source, lineno, f"expected JSON nested at most {MAX_DEPTH} levels")
    try:
        return json.loads(
            text,
            object_pairs_hook=_object,
            parse_constant=_parse_constant,
            parse_int=_parse_int,
            parse_float=_parse_float,
        )
    except _Refused as exc:
        raise FormatError(source, lineno, str(exc)) from None
    except json.JSONDecodeError as exc:
        raise FormatError(
            source, lineno, f"expected one JSON object per line ({exc.msg}, column {exc.colno})"
        ) from None
    except RecursionError:
        raise FormatError(
            source, lineno, f"expected JSON nested at most {MAX_DEPTH} levels"
        ) from None


def iter_jsonl(path: str | os.PathLike) -> Iterator[tuple[int, Any]]:
    """(line number, parsed value) for every non-blank line of a JSON-lines file."""
    src = str(path)
    for lineno, text in iter_lines(path):
        if text.strip():
            yield lineno, parse_json_line(text, src, lineno)


def dumps(record: Any) -> str:
    """One compact JSON line (no newline); NaN and infinities become ``null``."""
    return json.dumps(jsonable(record), separators=(",", ":"), allow_nan=False)


class JsonlWriter:
    """Streams records to a temporary file beside ``path``; :meth:`close` renames it into place,
    :meth:`abort` (or leaving a ``with`` block by an exception) deletes it."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self._tmp = temp_beside(self.path)
        self._fh = open(self._tmp, "w", encoding="utf-8")

    def write(self, record: Any) -> None:
        self._fh.write(dumps(record) + "\n")

    def close(self) -> None:
        """Finish the file and give it its final name."""
        if self._fh.closed:
            return
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        commit(self._tmp, self.path)

    def abort(self) -> None:
        """Discard the partial file."""
        if not self._fh.closed:
            self._fh.close()
        discard(self._tmp)

    def __enter__(self) -> JsonlWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_jsonl(path: str | os.PathLike, records: Iterable[Any]) -> None:
    """Write every record as one line, atomically."""
    with JsonlWriter(path) as out:
        for rec in records:
            out.write(rec)
