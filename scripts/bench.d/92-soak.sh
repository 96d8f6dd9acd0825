#!/usr/bin/env bash
# bench: wall-clock
# Section of docs/BENCHMARKS.md: the soak of `flowput serve` (bench/server/soak_bench.cpp,
# docs/TRUST.md): SOAK_S seconds (default 1800) on sim: with churning clients, a slow reader,
# models, elements and touches; the server's RSS, threads and event delivery per window.
# usage: 92-soak.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1
if [ ! -x "$build/bench/server/soak_bench" ] || [ ! -x "$build/src/cli/flowput" ]; then
  echo "## Server soak"
  echo
  echo "Not measured: soak_bench or flowput is not built (the server needs libgrpc++-dev)."
  exit 0
fi
mkdir -p "$2/soak"
"$build/bench/server/soak_bench" "$build/src/cli/flowput" "$2/soak" 2>"$2/soak/soak_bench.log"
