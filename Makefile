# FlowPut: the two set-up commands are `make demo` and `make test`. Each installs the Debian
# packages that are missing, configures (CMake + Ninja preset), builds, and runs.
PRESET ?= $(if $(CI),ci,default)
BUILD  := build
OUT    := out
FLOWPUT := $(BUILD)/src/cli/flowput

.PHONY: all deps configure build demo test bench clean

all: build

deps:
	@scripts/install-deps

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build --preset $(PRESET)

# The demo: the relief-map scenario simulated and previewed, then the projector at work on the
# simulated table (render_demo: the relief map slides at 25 cm/s, tracked by perception from the
# depth frames, textured with its map, a context layer clipped around it, a label on a leader line,
# a touch dot), drawn for the moment it is shown and seen from a seated user's eyes.
RENDER_ARGS := render_demo --track --texture relief=docs/img/render_texture_map.png \
	--label relief=docs/img/render_texture_label.png --halo relief --texture box=docs/img/render_texture_label.png
demo: build
	@mkdir -p $(OUT)
	@rm -rf $(OUT)/relief_map
	$(FLOWPUT) sim relief_map --out $(OUT)/relief_map --frames 90 --seed 1
	$(FLOWPUT) preview $(OUT)/relief_map --out $(OUT)/relief_map_preview.png --video $(OUT)/relief_map.mp4
	$(FLOWPUT) render $(RENDER_ARGS) --out $(OUT)/render_demo.mp4
	$(FLOWPUT) render $(RENDER_ARGS) --frame 40 --out $(OUT)/render_demo.png
	@echo "demo: wrote $(OUT)/relief_map/ (BOP scene), $(OUT)/relief_map_preview.png, $(OUT)/relief_map.mp4,"
	@echo "      $(OUT)/render_demo.mp4 and $(OUT)/render_demo.png (projector frame | user's view)"

test: build
	@ctest --preset $(PRESET)

# Benchmarks write docs/BENCHMARKS.md from the numbers measured in this run.
bench: build
	@scripts/run-bench $(BUILD) docs/BENCHMARKS.md

clean:
	rm -rf $(BUILD) $(OUT)
