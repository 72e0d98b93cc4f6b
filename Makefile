# Thin wrapper: install what is missing, build (Release, all cores), then run.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=

.PHONY: deps build demo test bench clean format

deps:
	bash docker/install-deps.sh

build: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release
	cmake --build $(BUILD_DIR) -j $(JOBS)

# The main job: render the built-in example spec (tornado, automatic seeding, lit gray strips,
# a short orbit).
demo: build
	$(BUILD_DIR)/tracevol render docs/examples/tornado_lit_orbit.json --out out/demo
	@echo "demo: frames in out/demo/frames/ (frame_0000.png ...), report in out/demo/report.json"

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

bench: build
	$(BUILD_DIR)/tracevol bench trace --csv out/bench/trace.csv
	$(BUILD_DIR)/tracevol bench seeding --csv out/bench/seeding.csv
	$(BUILD_DIR)/tracevol bench render --csv out/bench/render.csv
	$(BUILD_DIR)/tracevol bench serve --csv out/bench/serve.csv

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD_DIR) out
