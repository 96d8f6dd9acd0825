#!/usr/bin/env python3
"""The Markdown table of bench/pipeline_bench's BM_PerceptionFramePerturbed runs (the table pose
exact, off by ±2 mm / 0.3°, or not handed in; on the kinect_v2 and real_desk presets).
usage: pipeline_perturbed_md.py PIPELINE_JSON (Google Benchmark's JSON; medians of repetitions
when there are aggregates, else the single runs)."""
import json
import sys

runs = json.load(open(sys.argv[1]))["benchmarks"]
have_aggregates = any(b.get("run_type") == "aggregate" for b in runs)
rows = []
for b in runs:
    if have_aggregates and b.get("aggregate_name") != "median":
        continue
    name = b.get("run_name", b["name"])
    if not name.startswith("BM_PerceptionFramePerturbed/"):
        continue
    a = {k: int(v) for k, v in (kv.split(":") for kv in name.split("/")[1:]) if k != "min_time"}
    rows.append((a.get("desk", 0), a.get("found", 0), a["model"], a["dz_um"], a["tilt_mdeg"], b))
if not rows:
    sys.exit(0)


def pose(found, dz, tilt):
    if found:
        return "none (found in the frames)"
    if dz == 0 and tilt == 0:
        return "exact"
    return ", ".join(p for p in ((f"{dz / 1000:+.1f} mm" if dz else ""), (f"{tilt / 1000:.1f}° tilt" if tilt else "")) if p)


def num(b, key, fmt):
    v = b.get(key)
    return format(v, fmt) if isinstance(v, (int, float)) else "–"


print("`bench/pipeline_bench`, `BM_PerceptionFramePerturbed`: `cluttered_table` (three tangibles, keyboard, mug, pen, "
      "printed matter, two hands), the table pose handed to the pipeline exact, off (too high or low by dz, tilted about "
      "the table's x axis) or not handed in (the pipeline fits the table on frame 0 and learns its table model); with the "
      "per-pixel table model or height above the given plane alone; on the `kinect_v2` preset (white noise on a flat "
      "table) and on `real_desk` (the systematic errors of `sim/desk_errors.hpp`). Timing: medians over the timed frames "
      "(1–39, repeated), wall clock inside `Perception::process`; CPU / frame: the process's CPU time per timed frame (Google "
      "Benchmark's, the loop included), which a loaded machine inflates less. Accuracy: one untimed pass over frames 0–39 with a fresh pipeline, scored against the simulator's "
      "truth in its table frame, the physical table top the pipeline's poses are meant to be in (`track_eval.hpp`: 3 mm "
      "per axis and 5°, modulo symmetry): a camera's own errors since calibration (real_desk: depth drifted 1.7 mm deeper, "
      "the mount tilted 0.1°) count against the poses, as they do for a user.")
print()
print("| preset | table pose handed in | table | recognised in frame 0 | tracked within 3 mm / 5° | object-frames within | "
      "worst [mm / °] | median [ms] | p99 [ms] | CPU / frame [ms] | deferred / frame | turned away / frame |")
print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for desk, found, model, dz, tilt, b in sorted(rows, key=lambda r: (r[0], -r[2], r[1], abs(r[3]) + abs(r[4]), -r[3], r[4])):
    print(f"| {'real_desk' if desk else 'kinect_v2'} | {pose(found, dz, tilt)} | {'model' if model else 'plane'} | "
          f"{num(b, 'recognised_first', '.0f')} of 3 | {num(b, 'tracked_ok', '.0f')} of 3 | "
          f"{100 * b.get('within_share', float('nan')):.0f} % | {num(b, 'worst_mm', '.1f')} / {num(b, 'worst_deg', '.1f')} | "
          f"{num(b, 'total_ms', '.2f')} | {num(b, 'total_p99_ms', '.2f')} | {num(b, 'cpu_time', '.2f')} | {num(b, 'deferred', '.2f')} | "
          f"{num(b, 'turned_away', '.2f')} |")
