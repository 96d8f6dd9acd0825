#!/usr/bin/env bash
# Scanning a tangible (§3): Chamfer distance of the scanned toy car to its mesh, each view's pose
# against the ground truth, time; the same with the global re-alignment on; the roof variant
# (scan_toy_car_underside: deferred, retried, left out). Three scans, ≈ 20 s on an idle core.
# Prints its Markdown section; the picture goes to DOCS_DIR/img/.
set -euo pipefail
build=$1 work=$2 docs=$3
mkdir -p "$docs/img"
"$build/bench/scan/scan_bench" "$work" "$docs/img" >/dev/null
cat "$work/scan.md"
