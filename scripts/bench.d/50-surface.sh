#!/usr/bin/env bash
# Surface section of docs/BENCHMARKS.md: table map + projectability, cache update, maximum-space
# layer for two objects (§8.1), and the interference numbers (§5.1.5).
# usage: 50-surface.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1
work=$2
docs=$3
bench="$build/bench/surface/surface_bench"
[ -x "$bench" ] || { echo "surface_bench not built ($bench)" >&2; exit 1; }
"$bench" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  --benchmark_out="$work/surface.json" --benchmark_out_format=json >/dev/null
"$bench" --interference "$work" >/dev/null
mkdir -p "$docs/img"
cp "$work/surface_interference.png" "$docs/img/surface_interference.png"
python3 - "$work/surface.json" "$work/interference.md" <<'PY'
import json, sys
med = {}
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    if b.get("aggregate_name") == "median":
        med[b["run_name"]] = (b["real_time"], b["cpu_time"])
def row(name, what, paper, target_ms):
    real, cpu = med.get(name, (float("nan"), float("nan")))
    met = "—" if target_ms is None else ("met" if cpu <= target_ms else "not met")
    target = "—" if target_ms is None else f"≤ {target_ms:g} ms"
    return f"| {what} | {paper} | {cpu:.2f} ms ({real:.2f} ms wall) | {target} | {met} |"
print("## Surface: projectability and the maximum-space layer (§5.1, §5.3, §8.1)")
print()
print("Simulated `cluttered_table`, frame 0: a 1.6 × 1.0 m table map of 2 mm cells (400 000 cells)")
print("from the 512 × 424 depth/colour/IR frame; one thread (OpenCV's pool set to 1). Medians of 5")
print("repetitions (Google Benchmark). The machine is shared by several jobs: the CPU time of the")
print("benchmark thread is the number compared with the target, wall time in brackets. The paper")
print("computed projectability and layout in the background, not per frame (§8.1).")
print()
print("| step | paper | ours (CPU) | target | |")
print("|---|---|---|---|---|")
print(row("BM_TableMap", "table map (resampling through the TableMapper's per-cell look-up table)", "—", None))
print(row("BM_Projectability", "projectability P = C + L + D + U", "—", None))
print(row("BM_TableMapAndProjectability", "table map + projectability", "—", 33))
print(row("BM_CacheUpdate", "projectability cache update (a third of the table projected)", "—", 33))
print(row("BM_MaxSpaceTwoObjects", "maximum-space layer, two objects (relief map, car)", "8.4 ms (σ 4.5)", 1))
print()
print("Interference (§5.1.5), in the simulator: a white table, a UI panel projected on it (the colour")
print("camera sees it; the IR image does not), then a printed A5 document put under the panel between")
print("two frames (two scenarios that differ only in the document). The document slid in under a projected")
print("element, with the layout moving it off, is in the Layout section (`layout_bench slide`).")
print()
print(open(sys.argv[2]).read())
print("![interference](img/surface_interference.png)")
print()
print("Pictures of the maps: [docs/SURFACE.md](SURFACE.md).")
PY
