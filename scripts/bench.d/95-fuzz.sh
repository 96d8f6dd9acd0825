#!/usr/bin/env bash
# bench: wall-clock
# Section of docs/BENCHMARKS.md: every libFuzzer target (fuzz/, docs/TRUST.md) for FUZZ_BENCH_S
# seconds (default 600, the issue's 10 minutes a target; 12 targets: two hours), with its
# executions and the crashes, leaks, time-outs and out-of-memory inputs found (target: none).
# The targets are built in build-asan (the asan preset, clang), not in BUILD_DIR.
# usage: 95-fuzz.sh BUILD_DIR WORK_DIR DOCS_DIR
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
work=$2
seconds=${FUZZ_BENCH_S:-600}
echo "## Fuzzing"
echo
if ! command -v clang++-14 >/dev/null; then
  echo "Not measured: clang++-14 is not installed (scripts/install-deps installs clang-14 and libclang-rt-14-dev)."
  exit 0
fi
(cd "$root" && cmake --preset asan -DFLOWPUT_FUZZ_SERVER=ON >"$work/fuzz-configure.log" 2>&1 && cmake --build --preset asan --target fuzzers >"$work/fuzz-build.log" 2>&1) || {
  echo "Not measured: the fuzz targets did not build (cmake --preset asan; cmake --build --preset asan --target fuzzers):"
  echo; echo '```'; tail -n 8 "$work/fuzz-build.log" "$work/fuzz-configure.log" 2>/dev/null; echo '```'
  exit 0
}
n=$(ls "$root"/build-asan/fuzz/fuzz_* | wc -l)
echo "Each of the $n libFuzzer targets (fuzz/, docs/TRUST.md; clang 14, AddressSanitizer + UBSan + LeakSanitizer) for ${seconds} s"
echo "on one core, from its seed corpus fuzz/corpus/<target>/, one after the other (\`fuzz/run-fuzz build-asan ${seconds}\`;"
echo "FUZZ_BENCH_S sets the seconds). A finding is kept with its input and the target goes on until its time is up."
echo
set +e
FUZZ_MD=1 FUZZ_ARTIFACTS="$work/fuzz-artifacts" "$root/fuzz/run-fuzz" "$root/build-asan" "$seconds" 2>"$work/fuzz-run.log"
rc=$?
set -e
echo
if [ $rc -eq 0 ]; then
  echo "No crash, leak, time-out (10 s an input) or out-of-memory input (3 GB) in this run."
else
  echo "Findings in this run (inputs in the bench's work folder, fuzz-artifacts/):"
  echo; echo '```'; tail -n 5 "$work/fuzz-run.log"; echo '```'
fi
echo
