#!/usr/bin/env bash
# Touch (§4.4, §8.3): Table 4, hover false touches, latency and time; then the randomised touch
# benchmark (docs/TOUCH.md "Random touch benchmark", a few minutes on 2 cores). Prints its
# Markdown sections.
#
# The random benchmark's depth noise: TOUCH_RANDOM_NOISE, a YAML map for the scenes'
# camera.noise (docs/SCENARIOS.md), e.g. TOUCH_RANDOM_NOISE='{preset: real_desk}' once the noise
# model has that preset; unset: the default Kinect v2 noise. TOUCH_RANDOM_SCENES (80) and
# TOUCH_RANDOM_THREADS (2) set its size and threads.
set -euo pipefail
build=$1 work=$2
"$build/bench/touch/touch_bench" "$work" >/dev/null
cat "$work/touch.md"
echo
"$build/bench/touch/touch_bench" "$work" random >/dev/null
cat "$work/touch_random.md"
