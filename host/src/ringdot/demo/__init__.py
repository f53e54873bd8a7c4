"""The end-to-end demo (``ringdot demo``) and the shared localisation pipeline (``ringdot run``).

- :mod:`ringdot.demo.scenario`: the embedded default warehouse scenario as data: site, camera,
  AGV path, racks, a glossy wall, an occluded beacon, sensor noise.
- :mod:`ringdot.demo.localizer`: frames -> detections -> bearings -> RBL -> pose filter, one
  implementation for the demo and for ``ringdot run`` on real video.
- :mod:`ringdot.demo.run`: firmware traces (the native beacon simulator, one process per beacon),
  rendering in process, the localiser, and the collected results.
- :mod:`ringdot.demo.report`: errors against the ground truth, identification latency, wrong IDs,
  the summary table, ``summary.json``, ``poses.jsonl``, the map plot and the annotated frame.
"""
