#!/usr/bin/env bash
# Section of docs/BENCHMARKS.md: the web endpoint in a browser (bench/web/web_bench.cpp).
# usage: 93-web.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
build=$1
if [ ! -x "$build/bench/web/web_bench" ]; then
  echo "## Web: the socket in a browser"
  echo
  echo "Not measured: web_bench is not built (the web endpoint needs libboost-dev)."
  exit 0
fi
"$build/bench/web/web_bench" 2>"$2/web_bench.log"
