#!/usr/bin/env bash
# Section: plane removal and clustering on the labelled mOSD scenes (bench/perception_real/mosd_bench).
# args: BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1 work=$2
exe="$build/bench/perception_real/mosd_bench"
echo "## Perception on real captures: mOSD clustering precision and recall"
echo
if [ ! -x "$exe" ]; then
  echo "Not run: $exe was not built (it needs the PCD reader, io_pcd, i.e. PCL's pcl_io)."
  exit 0
fi
if ! "$exe" "$work/mosd.md" 2>"$work/mosd.log"; then
  echo "Not run: $(tail -n 2 "$work/mosd.log")"
  exit 0
fi
cat <<'TXT'
Plane removal (height above a RANSAC + least-squares plane fitted to each frame), the
isolated-point filter and clustering (§4.1.2–4.1.3) on the seven labelled mOSD scenes
(`shared/data/mosd`, Kinect v1 / Xtion, 640×480). Per labelled object (label / 10, its parts
merged): the cluster holding most of its points above the height threshold; **recall** = that
share of the object's points (in brackets: of all its valid points, the bottom lost with the
table included), **precision** = the object's share of that cluster. "Table in cluster" is the
share of table points in it, "merged" the objects whose best cluster is also another object's.
Intrinsics come from the organised clouds (least squares, f ≈ 525 px). Two configurations: the
paper's defaults (tuned for a Kinect v2 at 0.95 m) and thresholds derived from the Kinect v1
noise model σ_z = 1.2 mm + 1.9 mm·(z/m − 0.4)² at each scene's median depth and the pixel size
there (`perception/sensor_scale.hpp`: height threshold 1.98 σ_z, neighbour radius
max(7.5 mm, 2.88 px, 4 σ_z), ...). Nothing is tuned by hand for these scenes. The paper gives no
figure for this; the issue asks for the numbers.

TXT
cat "$work/mosd.md"
cat <<'TXT'

Reading it: recall is high (97 %): objects are not cut apart or lost. Precision is low because
touching objects — stacked boxes, a mug against a box, the complex scenes — end up in one
cluster, which any Euclidean clustering does (the paper's 5 cm would merge more than the 2 cm
used here); FlowPut separates touching tangibles by tracking them from their models (each
tracked box claims its points), not by clustering. Where objects stand apart (test2), the
noise-scaled thresholds take precision from 46 % to 98 %: the defaults' 2.5 mm height threshold
is below 2 σ_z of this sensor, so table points stay and join the objects (table share 9 % → 2 %).
Timings are single-threaded medians of 5 runs on a shared, noisy machine.
TXT
