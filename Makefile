# Front door. `make demo` runs the main job on the built-in default; `make test` runs the tests.
# Each installs missing Debian packages (scripts/install_deps.sh) and builds what is missing.
BUILD      ?= build
BUILD_SAN  ?= build-san
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=

.PHONY: all deps configure build test test-asan test-openvins demo bench results clean

all: build

deps:
	@./scripts/install_deps.sh

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

configure: $(BUILD)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS) -LE openvins

# Opt-in: builds the OpenVINS runner from a checkout (estimators/openvins/build.sh) and runs the
# CTest entries `openvins` and `openvins.rigs` (docs/estimators.md). Not part of `make test`:
# CI cannot fetch OpenVINS.
test-openvins: build
	@test -n "$(OPENVINS_DIR)" || { echo "make test-openvins: set OPENVINS_DIR to an OpenVINS checkout" >&2; exit 2; }
	OPENVINS_DIR="$(OPENVINS_DIR)" ./estimators/openvins/build.sh
	cmake -S . -B $(BUILD) -DVIFAULT_OPENVINS_TEST=ON
	ctest --test-dir $(BUILD) --output-on-failure -L openvins

# The same tests under AddressSanitizer + UndefinedBehaviorSanitizer (clang, -O1, folder
# build-san, shared with scripts/fuzz.sh; the long "slow:" accuracy cases are skipped).
test-asan: deps
	SAN_BUILD=$(CURDIR)/$(BUILD_SAN) SAN_JOBS=$(JOBS) ./scripts/sanitize.sh test

DEMO_OUT ?= out/demo
demo: build
	./scripts/demo.sh $(BUILD) $(DEMO_OUT)

# Stage timings (table + JSON with machine, compiler, build type, commit) and the scaling figure.
bench: build
	./$(BUILD)/bench/bench_pipeline --out $(BUILD)/bench.json
	/usr/bin/python3 scripts/bench_figure.py $(BUILD)/bench.json $(BUILD)/bench_scaling.png

# docs/results.md from the benchmarks, the acceptance protocols and the paper campaign
# (scripts/results.sh; RESULTS_IMAGES=1 adds the campaign on rendered images).
results: build
	./scripts/results.sh $(BUILD) out/results

clean:
	rm -rf $(BUILD) $(BUILD_SAN)
