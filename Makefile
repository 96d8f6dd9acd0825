# FlowPut: the two set-up commands are `make demo` and `make test`. Each installs the Debian
# packages that are missing, configures (CMake + Ninja preset), builds, and runs.
PRESET ?= $(if $(CI),ci,default)
BUILD  := build
OUT    := out
FLOWPUT := $(BUILD)/src/cli/flowput

.PHONY: all deps configure build demo demo-docs test bench bench-section fuzz sanitize clean

all: build

deps:
	@scripts/install-deps

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build --preset $(PRESET)

# The demo (docs/DEMO.md): the whole system at work on the simulated cluttered table, closed loop —
# the sensors lit by the last projector frame, perception, touch, the app, projectability, the
# maximum-space layer, layout, the projector renderer. `make demo`: §6.1's relief-map photo browser
# (the relief recognised and textured, its context map, three landmarks touched and their photos
# laid out off the clutter, one pinned, the relief moved); `make demo CAR=1`: §6.2's car
# configurator. Writes out/demo_<name>/: an MP4 of the seated user's view with panels, a contact
# sheet, a frame and the events (JSON and text). About 3 minutes on 2 cores after the build.
DEMO := $(if $(CAR),car,relief)
demo: build
	@mkdir -p $(OUT)
	@rm -rf $(OUT)/demo_$(DEMO)
	$(FLOWPUT) demo $(DEMO) --out $(OUT)/demo_$(DEMO)
	@echo "demo: wrote $(OUT)/demo_$(DEMO)/demo_$(DEMO).mp4 (user's view | depth, projectability, layout, projector),"
	@echo "      contact_sheet.png, frame.png, events.json, events.txt and story.md"

# docs/DEMO.md's story tables and pictures (docs/img/demo_*.png) from one full run of each demo,
# checked against its story (the same check as tests/apps); fails when a story does not hold.
demo-docs: build
	FLOWPUT=$(FLOWPUT) scripts/demo-docs

# Then scripts/test-summary: the tests per module and how many real-data tests (../shared/data) ran.
test: build
	@ctest --preset $(PRESET) --output-junit ctest-junit.xml; status=$$?; scripts/test-summary $(BUILD); exit $$status

# Benchmarks write docs/BENCHMARKS.md from the numbers measured in this run.
# make bench OCCLUSION=full: the whole occlusion x speed grid of Fig. 8, five seeds (~45 min the first time).
bench: build
	@OCCLUSION=$(OCCLUSION) scripts/run-bench $(BUILD) docs/BENCHMARKS.md

# make bench-section SECTIONS="60-layout 93-web": those scripts/bench.d sections alone, each put in
# place of its old text in docs/BENCHMARKS.md and marked with the commit it ran at.
bench-section: build
	@scripts/bench-section $(BUILD) docs/BENCHMARKS.md $(SECTIONS)

# The libFuzzer targets of fuzz/ (docs/TRUST.md), built with clang, AddressSanitizer and UBSan in
# build-asan/ (the asan preset), FUZZ_S seconds each from their seed corpora fuzz/corpus/<target>/.
# Every target, the two that link the whole server (state_file, grpc) included.
FUZZ_S ?= 60
fuzz: deps
	@cmake --preset asan -DFLOWPUT_FUZZ_SERVER=ON >/dev/null
	@cmake --build --preset asan --target fuzzers
	@fuzz/run-fuzz build-asan $(FUZZ_S)

# The test suite under AddressSanitizer + UBSan (build-asan/, docs/TRUST.md says which part CI
# runs and why; SANITIZE_SERVER=1: the server's tests and fuzz targets too; SANITIZE_ALL=1: every
# test), then each fuzz target on its corpus and a few seconds.
sanitize: deps
	@SANITIZE_ALL=$(SANITIZE_ALL) SANITIZE_SERVER=$(SANITIZE_SERVER) scripts/sanitize

clean:
	rm -rf $(BUILD) build-asan $(OUT)
