"""``camera.yaml`` (docs/formats.md): the YAML document of a camera model. Building the model from
it (fields, defaults, calibration files) is :mod:`ringdot.camera.loader`'s job.

Reader rules: at most :data:`MAX_BYTES` (512 KiB), UTF-8 without NUL bytes; the YAML rules of
:mod:`ringdot.formats._yaml` (no aliases, no duplicate keys, bounded depth and integers). A file
that is not YAML, or YAML that is not a mapping, is another calibration format (an OCamCalib
``calib_results.txt``), for which :func:`read_camera_doc` returns None — unless it has a
``model:`` line, in which case it was meant as camera.yaml and its YAML error is reported. An
OpenCV FileStorage file (``%YAML`` or ``<?xml`` first) also gives None.
"""

from __future__ import annotations

import os
import re
from typing import Any

import yaml

from ringdot.fileio import write_text
from ringdot.formats._text import read_text
from ringdot.formats._yaml import MAX_BYTES as YAML_MAX_BYTES
from ringdot.formats._yaml import YamlMap, YamlSyntaxError, parse_yaml

MAX_BYTES = YAML_MAX_BYTES
_MODEL_LINE = re.compile(r"^model\s*:", re.MULTILINE)


def read_camera_doc(path: str | os.PathLike) -> YamlMap | None:
    """The camera.yaml mapping, or None for the other calibration formats (see the module doc)."""
    src = str(path)
    text = read_text(path, MAX_BYTES)
    head = text.lstrip()
    if head.startswith("%YAML") or head.startswith("<?xml"):
        return None
    try:
        doc = parse_yaml(text, src)
    except YamlSyntaxError:
        if _MODEL_LINE.search(text):
            raise
        return None
    return doc if isinstance(doc, dict) else None


def write_camera(camera: Any, path: str | os.PathLike) -> None:
    """Write a camera model (anything with ``to_dict()``) as an inline camera.yaml, atomically."""
    write_text(path, yaml.safe_dump(camera.to_dict(), sort_keys=False))
