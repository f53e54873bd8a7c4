"""ringdot.formats: the file contracts of docs/formats.md, one module per contract, each with its
reader and its writer — the only place each format is parsed.

- ``site``: ``site.yaml`` — ``read_site`` / ``write_site`` (``site_from_dict`` for parsed dicts)
- ``camera``: the ``camera.yaml`` document — ``read_camera_doc`` / ``write_camera``
- ``trace``: edge trace (SPEC §5) — ``read_trace`` / ``write_trace``
- ``samples``: samples file — ``read_samples`` / ``write_samples``
- ``detections``: detections JSONL — ``iter_detections``, ``read_detections`` /
  ``DetectionsWriter``, ``write_detections``
- ``bearings``: bearings JSONL — ``iter_bearings``, ``read_bearings`` / ``write_bearings``
- ``poses``: poses JSONL — ``read_poses`` / ``write_poses``
- ``truth``: ground-truth JSONL — ``read_truth`` / ``TruthWriter``
- ``trajectory``: trajectory CSV — ``read_trajectory`` / ``write_trajectory``
- ``frame_times``: an image folder's ``timestamps.txt`` / ``frames.csv`` — ``read_frame_times``
- ``jsonl``: JSON lines in general — ``iter_jsonl`` / ``JsonlWriter``, ``write_jsonl``

Shared, hardened building blocks: :mod:`._text` (size and line caps, NUL bytes, strict UTF-8),
:mod:`._yaml` (no aliases, no duplicate keys, bounded depth and integer size, line numbers for
fields), :mod:`.jsonl` (no NaN/Infinity, no overflowing numbers, bounded depth; atomic writer).
Every refusal is a :class:`ringdot.errors.FormatError` reading ``file:line: expected ...``.

A new contract (e.g. an IMU CSV) gets its own module here: a reader built on ``_text.iter_lines``
(or ``jsonl.iter_jsonl`` / ``_yaml.load_yaml``) that validates every field with the line, a
writer through :mod:`ringdot.fileio`, the rules in its docstring, and rows in
``host/tests/test_formats_bad_input.py``.

Import the submodules directly (``from ringdot.formats.site import read_site``); this package
imports none of them, so reading one format never imports the others' dependencies.
"""
