"""The end-to-end demo (``ringdot demo``): the embedded scenario, its run and its report.

- :mod:`ringdot.demo.scenario`: the embedded default warehouse scenario as data: site, camera,
  AGV path, racks, a glossy wall, an occluded beacon, sensor noise.
- :mod:`ringdot.demo.run`: firmware traces (the native beacon simulator, one process per beacon),
  rendering in process, and :func:`ringdot.localization.run_video` on the rendered frames.
- :mod:`ringdot.demo.report`: the demo's summary and table, ``summary.json``, ``poses.jsonl``, the
  map with the scenario drawn in and the annotated frame.

The localisation pipeline itself and its evaluation live in :mod:`ringdot.localization`.
"""
