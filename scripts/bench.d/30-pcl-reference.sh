#!/usr/bin/env bash
# Section: the paper's pipeline in PCL against FlowPut's Perception, same frames, same run
# (bench/pcl_reference/pcl_reference_bench). args: BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1 work=$2
exe="$build/bench/pcl_reference/pcl_reference_bench"
echo "## The paper's pipeline in PCL vs FlowPut (same frames, same run)"
echo
if [ ! -x "$exe" ]; then
  echo "Not run: $exe was not built (it needs PCL's filters, segmentation, registration and search libraries)."
  exit 0
fi
frames=60
"$exe" cluttered_table "$frames" "$work/pcl_reference.md" 2>"$work/pcl_reference.log"
# The PCL version this run linked against (the Debian package's), not a typed one.
pcl=$(pkg-config --list-all 2>/dev/null | awk '/^pcl_common/ && !found {print $1; found = 1}')  # awk reads to the end: an early exit would SIGPIPE pkg-config and fail the pipe
pcl_version=$( [ -n "$pcl" ] && pkg-config --modversion "$pcl" 2>/dev/null || echo "(version unknown)")
echo "What §7 says the paper used, written with PCL $pcl_version as a careful user would, run in the same"
echo "process on the same $frames simulated \`cluttered_table\` frames (Kinect v2 noise, three tangibles,"
cat <<'TXT'
keyboard, mug, pen, two hands) as FlowPut's `Perception`, alternating which runs first:
**preprocessing** = depth → cloud in the table frame, `PassThrough` on height (0.25 cm),
`RadiusOutlierRemoval` (5 neighbours in 0.75 cm) on what passed, `EuclideanClusterExtraction`
(2 cm, 30 points, one k-d tree per frame), border clusters = bodies; **tracking** = `CropBox`
(model box + 2 cm at the last pose), `VoxelGrid` 3 mm, `IterativeClosestPoint` (2.5 cm cut-off,
§4.3) onto the 2 mm model cloud whose k-d tree is built once and reused; **recognition** = `PCA`
of each unclaimed cluster vs the model (yaw, yaw + π), ICP from both, mean distance ≤ 2 mm
(§4.2), with the same size gate, claim rule and retry delay as FlowPut. Single thread each;
medians over the frames; the machine was shared with other jobs, so absolute times are noisy,
the ratio less so. Accuracy is against the simulator's ground truth (for the square piece,
rotations by 90° count as equal).
*Recognition from scratch* runs frame 0 on fresh pipelines (three runs; on both sides the models'
search structures, PCL's k-d trees and FlowPut's distance grids, are built before the first
frame). *Per cluster attempt* gives the same clusters (FlowPut's preprocessing of frame 0, those
off the border) to each side's recognition of one cluster: like with like, whatever each
pipeline's clustering and claim rules would have attempted; the steady-state *recognition* row is
mostly bookkeeping (claim tests; FlowPut's also holds the search for objects carried in a hand).

TXT
cat "$work/pcl_reference.md"

echo
echo "### The real mOSD scenes (preprocessing only)"
echo
if "$exe" --mosd "$work/pcl_reference_mosd.md" 2>>"$work/pcl_reference.log"; then
  cat <<'TXT'
On the seven labelled Kinect v1 scenes there is nothing to track and no model, so only the
preprocessing stage compares: PCL's PassThrough + RadiusOutlierRemoval + EuclideanClusterExtraction
against FlowPut's preprocess, both with the same noise-scaled thresholds (see the mOSD section),
scored per object against the labels; medians of 3 runs.

TXT
  cat "$work/pcl_reference_mosd.md"
else
  echo "Not run (needs the PCD reader and shared/data): $(tail -n 1 "$work/pcl_reference.log")"
fi
