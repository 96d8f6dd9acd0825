#!/usr/bin/env bash
# Touch (§4.4, §8.3): Table 4, hover false touches, latency and time. Prints its Markdown section.
set -euo pipefail
build=$1 work=$2
"$build/bench/touch/touch_bench" "$work" >/dev/null
cat "$work/touch.md"
