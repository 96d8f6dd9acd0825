#!/usr/bin/env bash
# Calibration accuracy over seeds and its time (bench/calibration). args: BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1 work=$2 docs=$3
echo "bench: camera-projector calibration (5 seeds)" >&2
if "$build/bench/calibration/calibration_bench" "$work" 5 2>"$work/calibration.log"; then
  mkdir -p "$docs/img"
  cp "$work/calibration_residuals.png" "$docs/img/calibration_residuals.png"
  sed 's#`calibration_residuals.png`#[`img/calibration_residuals.png`](img/calibration_residuals.png)#' "$work/calibration.md"
else
  echo "## Camera-projector calibration (simulator)"
  echo
  echo "The calibration bench did not run: $(tail -n 3 "$work/calibration.log")"
fi
