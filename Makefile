# Thin wrapper: install what is missing, build (Release, all cores), then run.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=
# The sanitizer and fuzzer builds (docs/testing.md): clang 14, its own build folder each.
CLANG_CXX ?= clang++-14
SANITIZE_DIR ?= build-asan
FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 30
FUZZ_LONG_SECONDS ?= 600
FUZZ_ONLY ?=

.PHONY: deps build demo test test-sanitize fuzz-build fuzz-smoke fuzz bench clean format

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

# Every CTest label under AddressSanitizer + UndefinedBehaviorSanitizer (and LeakSanitizer, with
# tests/sanitize/lsan.supp), built with clang; then no process may have left a report.
test-sanitize: deps
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
		-DCMAKE_CXX_COMPILER=$(CLANG_CXX) -DTRACEVOL_SANITIZE=ON
	cmake --build $(SANITIZE_DIR) -j $(JOBS)
	cd $(SANITIZE_DIR) && ctest --output-on-failure -j $(JOBS) -L 'unit|e2e|render|server' \
		$(CTEST_ARGS); rc=$$?; bash $(CURDIR)/tests/sanitize/check_reports.sh . || rc=1; exit $$rc

# The libFuzzer targets of tests/fuzz (and only the libraries they need).
fuzz-build: deps
	cmake -S . -B $(FUZZ_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
		-DCMAKE_CXX_COMPILER=$(CLANG_CXX) -DTRACEVOL_FUZZ=ON -DTRACEVOL_BUILD_TESTS=OFF
	cmake --build $(FUZZ_DIR) -j $(JOBS) --target fuzzers

# Each fuzzer FUZZ_SECONDS (30) on its corpus, as CI runs them; `make fuzz` runs each
# FUZZ_LONG_SECONDS (10 min), building on what earlier runs found. FUZZ_ONLY=vti,nrrd picks some.
fuzz-smoke: fuzz-build
	bash tests/fuzz/run_fuzzers.sh --seconds $(FUZZ_SECONDS) $(if $(FUZZ_ONLY),--only $(FUZZ_ONLY)) $(FUZZ_DIR)

fuzz: fuzz-build
	bash tests/fuzz/run_fuzzers.sh --seconds $(FUZZ_LONG_SECONDS) $(if $(FUZZ_ONLY),--only $(FUZZ_ONLY)) $(FUZZ_DIR)

bench: build
	$(BUILD_DIR)/tracevol bench trace --csv out/bench/trace.csv
	$(BUILD_DIR)/tracevol bench seeding --csv out/bench/seeding.csv
	$(BUILD_DIR)/tracevol bench render --csv out/bench/render.csv
	$(BUILD_DIR)/tracevol bench serve --csv out/bench/serve.csv

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD_DIR) $(SANITIZE_DIR) $(FUZZ_DIR) out
