#!/usr/bin/env bash
# Section of docs/BENCHMARKS.md: Perception per frame (§8.1), bench/pipeline_bench on
# cluttered_table (three repetitions), with the table pose handed in exact, off, or not at all
# (scripts/pipeline_perturbed_md.py). usage: 12-pipeline.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1 work=$2
"$build/bench/pipeline_bench" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_out="$work/pipeline.json" --benchmark_out_format=json >/dev/null
python3 - "$work/pipeline.json" "$(dirname "$0")/../pipeline_perturbed_md.py" <<'PY'
import json, subprocess, sys
pipe_json, perturbed_py = sys.argv[1:3]
pipe = None
for b in json.load(open(pipe_json))["benchmarks"]:
    # run_name carries the options after a slash ("BM_PerceptionFrame/min_time:2.000").
    if b.get("aggregate_name") == "median" and b["run_name"].split("/")[0] == "BM_PerceptionFrame":
        pipe = b
if pipe is None or "total_ms" not in pipe:
    sys.exit(f"no median of BM_PerceptionFrame with its counters in {pipe_json} (did the benchmark skip with an error?)")
perturbed = subprocess.run(["python3", perturbed_py, pipe_json], capture_output=True, text=True, check=True).stdout.rstrip("\n")
met = lambda v, t: "met" if v <= t else "NOT met yet"
print("\n".join([
    "## Perception per frame (§8.1)",
    "",
    "`bench/pipeline_bench`: `Perception::process` on `cluttered_table` (three tracked tangibles, keyboard, "
    "mug and pen as unknown objects, printed matter, two hands), one core; medians over the frames of the run.",
    "",
    "| stage | paper [ms] | FlowPut [ms] | target |",
    "|---|---:|---:|---|",
    f"| preprocessing (height, table removal, isolated points, clusters) | 15.6 | {pipe['preprocess_ms']:.2f} | |",
    f"| recognition | 1.2 | {pipe['recognition_ms']:.2f} | |",
    f"| tracking (three objects) | 4.3 | {pipe['tracking_ms']:.2f} | |",
    f"| whole frame | 19.9 | {pipe['total_ms']:.2f} | ≤ 3 ms: {met(pipe['total_ms'], 3)} |",
    f"| whole frame, 99th percentile | | {pipe['total_p99_ms']:.2f} | ≤ 8 ms: {met(pipe['total_p99_ms'], 8)} |",
    "",
    *([perturbed, ""] if perturbed else []),
    "Recognition is near zero in the steady state because tracked objects claim their clusters and rejected "
    "clusters (the distractors) are retried only every 0.5 s.",
]))
PY
