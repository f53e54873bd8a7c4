# An upward-looking 185 deg fisheye (keys: docs/formats.md, "camera.yaml").
# Camera frame: +z along the optical axis (up), +x toward increasing column u, +y toward increasing row v.
model: kannala_brandt  # theta -> r = fx * (theta + k1 theta^3 + k2 theta^5 + ...), pixels
fx: 160.0
fy: 160.0
cx: 319.5              # principal point, pixels ((0, 0) is the centre of the top-left pixel)
cy: 239.5
k1: 0.0
k2: 0.0
k3: 0.0
k4: 0.0
fov_deg: 185.0         # rays beyond fov_deg / 2 off axis are not imaged
width: 640
height: 480
fps: 30.0
exposure_s: 0.0001
