"""Generators for files derived from a single source (registers.yaml, board.yaml).

Every module here defines ``outputs(root: Path) -> list[tuple[Path, str]]``: the files it generates
and their exact content. ``python -m ringdot.codegen`` writes them; ``--check`` fails when one
is stale. A module with ``BASELINE = True`` (the shared test vectors) holds reference data other
implementations are tested against: it is rewritten only with ``--vectors``, never as a side effect
of regenerating the rest.

This package is a build tool: runtime code reads the generated modules (``ringdot.registers``,
``ringdot.board``) and never imports it.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path


def repo_root() -> Path:
    """The repository root (this package is installed in editable mode from host/src)."""
    root = Path(__file__).resolve().parents[4]
    if not (root / "protocol").is_dir():
        raise RuntimeError(f"cannot find the repository root above {__file__}")
    return root


def all_outputs(
    root: Path | None = None, *, baselines: bool = True, derived: bool = True
) -> list[tuple[Path, str]]:
    """(path, content) of every generated file: ``derived`` files and/or ``baselines`` (vectors)."""
    root = root or repo_root()
    out: list[tuple[Path, str]] = []
    for mod in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if mod.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{mod.name}")
        if baselines if getattr(module, "BASELINE", False) else derived:
            out += module.outputs(root)
    return out


def stale(root: Path | None = None, *, baselines: bool = True, derived: bool = True) -> list[Path]:
    """Generated files whose content on disk differs from what the generators produce now."""
    return [
        p
        for p, text in all_outputs(root, baselines=baselines, derived=derived)
        if not p.exists() or p.read_text() != text
    ]
