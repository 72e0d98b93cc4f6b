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

# The most complete job that exists so far: automatic seeding of the built-in tornado.
demo: build
	$(BUILD_DIR)/tracevol seed --field builtin:tornado:128 --theta-deg 40 --out out/demo
	@echo "demo: out/demo/lines.vtk (streamlines), out/demo/coherence.vti (coherence volume),"
	@echo "      out/demo/seeding.json (per-iteration report); open the first two in ParaView"

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

bench: build
	$(BUILD_DIR)/tracevol bench trace --csv out/bench/trace.csv
	$(BUILD_DIR)/tracevol bench seeding --csv out/bench/seeding.csv

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD_DIR) out
