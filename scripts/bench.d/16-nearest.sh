#!/usr/bin/env bash
# Section: the nearest model sample, k-d tree vs the precomputed closest-point grid (issue 3:
# "a k-d tree (nanoflann) or a precomputed distance field around the model; measure which is
# faster"), bench/nearest_bench.
# args: BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1 work=$2
exe="$build/bench/nearest_bench"
echo "## Nearest model sample: k-d tree vs closest-point grid"
echo
if [ ! -x "$exe" ]; then
  echo "Not run: $exe was not built."
  exit 0
fi
reps=${NEAREST_REPETITIONS:-5}
"$exe" --benchmark_repetitions="$reps" --benchmark_format=json >"$work/nearest.json" 2>"$work/nearest.log"
python3 - "$work/nearest.json" "$reps" <<'PY'
import json, statistics, sys
runs = json.load(open(sys.argv[1]))["benchmarks"]
reps = sys.argv[2]
per = {}
for r in runs:
    if r.get("run_type") != "iteration":
        continue
    per.setdefault(r["run_name"].split("/")[0], []).append(r)
def med(name, key):
    v = [r[key] for r in per.get(name, []) if key in r]
    m = statistics.median(v) if v else float("nan")
    return m * 1e9 if key == "ns_per_query" else m  # the counter is a rate inverted: seconds a query
print("`bench/nearest_bench`: the nearest tracking sample (2 mm cloud) of 4000 query points per model on "
      "`cluttered_table`'s three tangibles, as ICP sees them (on the surface with 1.5 mm of noise along the "
      f"normal, a fifth 3–10 mm off); one core, medians of {reps} repetitions. *Residual difference*: the "
      "point-to-plane residual to the sample found minus the residual to the exact nearest sample.")
print()
print("| look-up | ns per query | vs k-d tree | residual difference mean / p99 [mm] | used by |")
print("|---|---:|---:|---|---|")
kd = med("BM_KdTree", "ns_per_query")
rows = [("k-d tree (nanoflann, exact)", "BM_KdTree", "recognition's exact queries, scan"),
        ("grid + walk to the nearest (`nearest_fast`)", "BM_GridWalk", "tracking's ICP, recognition's ICP"),
        ("grid cell's sample alone (`grid_sample`)", "BM_GridSample", "`IcpConfig::grid_correspondences` (off)")]
for label, name, used in rows:
    ns = med(name, "ns_per_query")
    acc = "exact" if name == "BM_KdTree" else f"{med(name, 'residual_diff_mean_mm'):.3f} / {med(name, 'residual_diff_p99_mm'):.2f}"
    print(f"| {label} | {ns:.0f} | {kd / ns:.1f}× | {acc} | {used} |")
print()
print(f"The grids of the three models take {med('BM_GridSample', 'grids_MB_all_models'):.1f} MB (2 mm cells, 12 mm margin, "
      "and 8 neighbours a sample for the walk). The grid with the walk is what tracking uses: as exact as the tree "
      "for ICP's residuals at a fraction of its time. The cell's sample alone is faster still, but near edges it "
      "can be another face's sample; with it on, accuracy tests of held and carried objects miss their "
      "bounds (docs/PERCEPTION.md, \"Tracking (ICP)\"), so it stays off.")
PY
