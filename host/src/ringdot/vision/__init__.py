"""Vision pipeline: frame sources -> preprocess + blobs -> tracker -> identifier -> detections.

Public entry points:

- :class:`ringdot.vision.detector.Detector` / :func:`ringdot.vision.detector.full_frame_blobs`
- :class:`ringdot.vision.tracker.Tracker`
- :class:`ringdot.vision.identifier.Identifier`
- :class:`ringdot.vision.pipeline.Pipeline` (``process(index, t, image)``, ``run(source)``)
- :mod:`ringdot.vision.sources` (``open_source(...)``), :mod:`ringdot.vision.detections` (JSONL I/O)
"""
