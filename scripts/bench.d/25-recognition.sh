#!/usr/bin/env bash
# Section: issue 3 numbers 4 and 5 — the smallest box and blob still recognised and tracked
# (§9.1), and recognition over random placements of every shipped tangible among distractors.
# Both from bench/recognition_sweep_bench (whole pipeline on simulated Kinect v2 frames, scored
# against the simulator's ground truth). About 70 s of CPU on one core.
# args: BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1
exe="$build/bench/recognition_sweep_bench"
echo "## Recognition: minimum size and random placements"
echo
if [ ! -x "$exe" ]; then
  echo "Not run: $exe is not built."
  exit 0
fi
"$exe" size --trials 4
"$exe" placements --trials 30
