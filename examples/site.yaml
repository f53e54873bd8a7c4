# A 10 m x 8 m room with six ring/dot beacons on a 3 m ceiling (keys: docs/formats.md, "site.yaml").
# World frame: metres, x along the long wall, y along the short wall, z up from the floor.
protocol:
  coding: rupsook      # the beacons' coding (ringdot protocol codings lists them)
  bits: 9              # ID length: IDs 0..511
  header: long
  fps_nominal: 30      # camera frame rate the symbol clock is designed for
  led_keys: ring_dot   # which LED carries which symbol level
geometry:              # default beacon fixture (metres); normal: the direction the LEDs face
  dot_diameter: 0.06
  ring_inner: 0.12
  ring_outer: 0.18
  normal: [0, 0, -1]
beacons:
- {id: 23,  position: [1.5, 1.5, 3.0], address: 1}
- {id: 57,  position: [5.0, 1.2, 3.0], address: 2}
- {id: 88,  position: [8.5, 1.5, 3.0], address: 3}
- {id: 121, position: [1.5, 6.5, 3.0], address: 4}
- {id: 150, position: [5.0, 6.8, 3.0], address: 5}
- {id: 199, position: [8.5, 6.5, 3.0], address: 6}
