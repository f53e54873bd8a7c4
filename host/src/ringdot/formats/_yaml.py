"""A hardened YAML reader for the YAML contracts (``site.yaml``, ``camera.yaml``).

PyYAML's ``safe_load`` alone accepts inputs that hurt: a few hundred bytes of nested aliases expand
to gigabytes ("billion laughs"), a repeated key silently replaces the first, deep nesting hits
Python's recursion limit, and a 5000-digit integer raises a bare ``ValueError``. This loader:

* refuses aliases (``*name``) outright: no contract needs them, so nothing is ever expanded or
  shared;
* refuses a key that appears twice in one mapping, naming both lines;
* refuses nesting deeper than :data:`MAX_DEPTH` (32) collections;
* refuses integers longer than :data:`MAX_INT_DIGITS` (64) digits;
* reads through :func:`ringdot.formats._text.read_text`: at most :data:`MAX_BYTES` (512 KiB,
  about 8000 beacons, parsed well within a second), no NUL bytes, strict UTF-8.

Mappings and lists come back as :class:`YamlMap` / :class:`YamlList` (plain ``dict``/``list``
subclasses) that remember the line of each key and item, so validators can report
``file:line: field: expected ...`` via :func:`line_of`.
"""

from __future__ import annotations

import os
import re
from typing import Any

import yaml

from ringdot.errors import FormatError
from ringdot.formats._text import MiB, read_text, show

MAX_BYTES = MiB // 2
MAX_DEPTH = 32
MAX_INT_DIGITS = 64


class YamlMap(dict):
    """A YAML mapping; ``line`` is where it starts, ``key_line[k]`` where key ``k`` is (1-based)."""

    line: int = 0
    key_line: dict[Any, int]


class YamlList(list):
    """A YAML sequence; ``line`` is where it starts, ``item_line[i]`` where item ``i`` is."""

    line: int = 0
    item_line: list[int]


class YamlSyntaxError(FormatError):
    """The text is not YAML at all (as opposed to YAML this reader refuses)."""


# libyaml's parser when PyYAML has it (5x faster than the pure-Python one; it also caps nesting
# at its own limit); the constructors below are Python either way.
_Base: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_Base):
    def __init__(self, stream: str, source: str) -> None:
        super().__init__(stream)
        self.source = source
        self._depth = 0

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        if node in self.constructed_objects or node in self.recursive_objects:
            # a node reached twice is an alias (*name) of an anchored node (&name)
            raise FormatError(
                self.source,
                _line(node),
                "expected no YAML aliases (the anchored node here is referred to again)",
            )
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise FormatError(
                    self.source, _line(node), f"expected at most {MAX_DEPTH} nested levels"
                )
            return super().construct_object(node, deep)
        finally:
            self._depth -= 1


def _line(node: yaml.Node) -> int:
    return node.start_mark.line + 1


def _construct_map(loader: _Loader, node: yaml.MappingNode) -> YamlMap:
    loader.flatten_mapping(node)
    out = YamlMap()
    out.line = _line(node)
    out.key_line = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise FormatError(
                loader.source, _line(key_node), f"expected a plain key, got {show(key)}"
            ) from None
        if key in out:
            raise FormatError(
                loader.source,
                _line(key_node),
                f"expected each key once ({show(key)} is also on line {out.key_line[key]})",
            )
        if value_node in loader.constructed_objects:
            raise FormatError(
                loader.source,
                _line(key_node),
                f"expected no YAML aliases ({show(key)} refers back to an anchor)",
            )
        out[key] = loader.construct_object(value_node, deep=True)
        out.key_line[key] = _line(key_node)
    return out


def _construct_list(loader: _Loader, node: yaml.SequenceNode) -> YamlList:
    for child in node.value:
        if child in loader.constructed_objects:
            raise FormatError(
                loader.source,
                _line(node),
                "expected no YAML aliases (an item of this list refers back to an anchor)",
            )
    out = YamlList(loader.construct_object(child, deep=True) for child in node.value)
    out.line = _line(node)
    out.item_line = [_line(child) for child in node.value]
    return out


def _construct_int(loader: _Loader, node: yaml.ScalarNode) -> int:
    digits = sum(c.isdigit() for c in node.value)
    if digits > MAX_INT_DIGITS:
        raise FormatError(
            loader.source,
            _line(node),
            f"expected a number of at most {MAX_INT_DIGITS} digits, got {digits}",
        )
    return yaml.SafeLoader.construct_yaml_int(loader, node)


_Loader.add_constructor("tag:yaml.org,2002:map", _construct_map)
_Loader.add_constructor("tag:yaml.org,2002:seq", _construct_list)
_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


def parse_yaml(text: str, source: str) -> Any:
    """The one document in ``text``; any problem raises :class:`FormatError` with a line."""
    loader = None
    try:
        loader = _Loader(text, source)
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = mark.line + 1 if mark is not None else None
        raise YamlSyntaxError(
            source, where, f"expected valid YAML ({exc.problem or exc})"
        ) from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        raise YamlSyntaxError(
            source, line, f"expected printable text, found character U+{exc.character:04X}"
        ) from None
    except yaml.YAMLError as exc:
        raise YamlSyntaxError(source, None, f"expected valid YAML ({exc})") from None
    except RecursionError:  # the pure-Python composer, before the constructors can count
        raise FormatError(source, None, f"expected at most {MAX_DEPTH} nested levels") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path: str | os.PathLike, max_bytes: int = MAX_BYTES) -> Any:
    """Read and parse a YAML file (see the module doc for what is refused)."""
    return parse_yaml(read_text(path, max_bytes), str(path))


_PATH_TOKEN = re.compile(r"\[(\d+)\]|([^.\[\]]+)")


def line_of(doc: Any, where: str) -> int | None:
    """The line of the deepest part of field path ``where`` (``beacons[2].position[1]``) in a
    document from :func:`parse_yaml`; None when not even the root has a line."""
    node = doc
    line = getattr(doc, "line", None) or None
    for index, key in _PATH_TOKEN.findall(where):
        if index and isinstance(node, YamlList) and int(index) < len(node):
            line, node = node.item_line[int(index)], node[int(index)]
        elif key and isinstance(node, YamlMap) and key in node:
            line, node = node.key_line[key], node[key]
        else:
            break
    return line
