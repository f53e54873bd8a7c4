"""The host package has no import cycles, lazy (function-level) imports included (issue 10).

Every module of ``ringdot`` is parsed with :mod:`ast`; every ``import`` / ``from … import`` anywhere
in it (module level, inside functions and classes, inside ``try``) is an edge. Imports under
``if TYPE_CHECKING:`` are left out: they never run. The implicit import of a module's parent
packages (``import ringdot.a.b`` first runs ``ringdot/a/__init__.py``) is not an edge either,
otherwise every package ``__init__`` that re-exports its submodules would be a cycle by
construction; an explicit ``from ringdot.a import b`` is an edge to ``ringdot.a.b`` when ``b`` is a
submodule, and to ``ringdot.a`` otherwise.
"""

from __future__ import annotations

import ast
from pathlib import Path

import ringdot

ROOT = Path(ringdot.__file__).resolve().parent
PACKAGE = "ringdot"


def module_names() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST, module: str, is_package: bool, known: set[str]):
    """Yield the ringdot modules ``module`` imports, skipping ``if TYPE_CHECKING:`` bodies."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == PACKAGE:
                    yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != PACKAGE:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield sub if sub in known else target
        stack.extend(ast.iter_child_nodes(node))


def import_graph() -> dict[str, set[str]]:
    mods = module_names()
    known = set(mods)
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_package = path.name == "__init__.py"
        graph[name] = {
            t for t in _imports(tree, name, is_package, known) if t in known and t != name
        }
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle as a path [a, b, …, a], or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for start in sorted(graph):
        if state.get(start):
            continue
        path = [start]
        iters = [iter(sorted(graph[start]))]
        state[start] = 1
        while iters:
            nxt = next(iters[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                iters.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            elif not state.get(nxt):
                state[nxt] = 1
                path.append(nxt)
                iters.append(iter(sorted(graph[nxt])))
    return None


def test_graph_sees_lazy_imports():
    # protocol.packet and friends are imported at module level by many modules; the walk must also
    # see imports inside function bodies, e.g. the CLI's command modules import their work lazily
    graph = import_graph()
    assert "ringdot.cli.main" in graph
    assert sum(len(v) for v in graph.values()) > 100


def test_find_cycle_reports_path():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycles():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)
