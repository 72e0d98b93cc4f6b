# Thin wrapper: install what is missing, build (Release, all cores), then run.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
CTEST_ARGS ?=
# The sanitizer build (docs/testing.md): clang 14, its own folder, holding both the test suites
# and the fuzz targets. FUZZ_JOBS fuzzers run at a time, one core each.
CLANG_CXX ?= clang++-14
SANITIZE_DIR ?= build-asan
FUZZ_SECONDS ?= 30
FUZZ_LONG_SECONDS ?= 600
FUZZ_JOBS ?= $(JOBS)
FUZZ_ONLY ?=

.PHONY: deps build demo test sanitize-build test-sanitize fuzz-smoke fuzz bench clean format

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

# Every library under AddressSanitizer + UndefinedBehaviorSanitizer with libFuzzer's coverage
# hooks, then the test suites and the fuzz targets on top: one build serves both.
sanitize-build: deps
	cmake -S . -B $(SANITIZE_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo \
		-DCMAKE_CXX_COMPILER=$(CLANG_CXX) -DTRACEVOL_SANITIZE=ON -DTRACEVOL_FUZZ=ON
	cmake --build $(SANITIZE_DIR) -j $(JOBS)

# The labels unit, e2e, render and server under the sanitizers (LeakSanitizer too, with
# tests/sanitize/lsan.supp); then no process, spawned ones included, may have left a report. A
# failed test runs once more (a timing-dependent test on a loaded machine); check_reports.sh
# tells LeakSanitizer's own crash at exit apart from a report (docs/testing.md).
test-sanitize: sanitize-build
	cd $(SANITIZE_DIR) && ctest --output-on-failure -j $(JOBS) -L 'unit|e2e|render|server' \
		--repeat until-pass:2 \
		$(CTEST_ARGS); rc=$$?; bash $(CURDIR)/tests/sanitize/check_reports.sh . || rc=1; exit $$rc

# Each fuzz target on its corpus, then FUZZ_SECONDS (30) of mutations, as CI runs them; `make
# fuzz` gives each FUZZ_LONG_SECONDS (10 min), building on what earlier runs found.
# FUZZ_ONLY=vti,nrrd picks some.
FUZZ_ARGS = --jobs $(FUZZ_JOBS) $(if $(FUZZ_ONLY),--only $(FUZZ_ONLY))
fuzz-smoke: sanitize-build
	bash tests/fuzz/run_fuzzers.sh --seconds $(FUZZ_SECONDS) $(FUZZ_ARGS) $(SANITIZE_DIR)

fuzz: sanitize-build
	bash tests/fuzz/run_fuzzers.sh --seconds $(FUZZ_LONG_SECONDS) $(FUZZ_ARGS) $(SANITIZE_DIR)

bench: build
	$(BUILD_DIR)/tracevol bench trace --csv out/bench/trace.csv
	$(BUILD_DIR)/tracevol bench seeding --csv out/bench/seeding.csv
	$(BUILD_DIR)/tracevol bench render --csv out/bench/render.csv
	$(BUILD_DIR)/tracevol bench serve --csv out/bench/serve.csv

format:
	clang-format -i $$(git ls-files '*.cpp' '*.h')

clean:
	rm -rf $(BUILD_DIR) $(SANITIZE_DIR) out
