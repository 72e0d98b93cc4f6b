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

# The most complete job that exists so far: streamlines through the tornado.
demo: build
	mkdir -p out/demo
	$(BUILD_DIR)/tracevol trace --field builtin:tornado:64 \
	  --seed 0.5,0.5,0.1 --seed 0.3,0.5,0.5 --seed 0.7,0.5,0.5 --seed 0.5,0.3,0.8 \
	  --seed 0.5,0.7,0.3 --seed 0.2,0.2,0.2 --seed 0.8,0.8,0.6 --seed 0.5,0.5,0.9 \
	  --out out/demo/lines.vtk
	@echo "demo: streamlines written to out/demo/lines.vtk (VTK legacy POLYDATA; open in ParaView)"

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) $(CTEST_ARGS)

bench: build
	$(BUILD_DIR)/tracevol bench trace --csv out/bench/trace.csv

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD_DIR) out
