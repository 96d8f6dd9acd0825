#!/usr/bin/env bash
# Section of docs/BENCHMARKS.md: the server's event delivery (bench/server/server_bench.cpp).
# usage: 90-server.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1
if [ ! -x "$build/bench/server/server_bench" ]; then
  echo "## Server: event delivery over gRPC"
  echo
  echo "Not measured: server_bench is not built (the server needs libgrpc++-dev)."
  exit 0
fi
"$build/bench/server/server_bench" 2>"$2/server_bench.log"
