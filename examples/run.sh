#!/usr/bin/env bash
# The whole chain on the example room, in about 10 s: render a video of the example site, locate the
# camera from it, record the run for Foxglove, and decode one beacon's samples with the protocol tool.
#   bash examples/run.sh [OUT]      (OUT: a new folder, default examples-out)
# Uses the ringdot on the PATH, else the repository's .venv (`make setup` creates it).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-examples-out}"
if ! command -v ringdot >/dev/null; then
  PATH="$here/../.venv/bin:$PATH"
fi
mkdir -p "$out"

# 1. a 4 s video of the room seen by the upward-looking fisheye, with the true poses
ringdot sim render --site "$here/site.yaml" --camera "$here/camera.yaml" \
  --trajectory "$here/trajectory.csv" --encoders --duration 4 \
  --out "$out/video.mkv" --truth "$out/truth.jsonl"
video="$out/video.mkv"
[ -e "$video" ] || video="$out/video"   # a PNG folder where OpenCV has no FFV1 encoder

# 2. decode the beacon IDs and locate the camera: poses JSONL, errors against the truth, MCAP
ringdot run --video "$video" --camera-model "$here/camera.yaml" --site "$here/site.yaml" \
  --out "$out/poses.jsonl" --truth "$out/truth.jsonl" --mcap "$out/run.mcap"

# 3. per-track samples, and one of them decoded by the protocol tool alone
ringdot decode --video "$video" --camera-model "$here/camera.yaml" --site "$here/site.yaml" \
  --out "$out/detections.jsonl" --samples-out "$out/samples"
first="$(ls "$out/samples" | grep '^id-' | head -n 1)"
ringdot protocol decode --coding rupsook --bits 9 --samples "$out/samples/$first"
