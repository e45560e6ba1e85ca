# vc3d: `make demo` and `make test` each install what is missing, build build/ in Release, then run.
# `make demo` builds the libraries and tools; `make test` builds everything (tests, benchmarks).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: deps test-deps configure build tools demo demo-quick test clean

deps:
	@bash scripts/install-deps.sh

test-deps:
	@bash scripts/install-deps.sh --test

$(BUILD)/CMakeCache.txt:
	@$(MAKE) --no-print-directory deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD) -j $(JOBS)

# The libraries and tools only: the demo needs no tests or benchmarks.
tools: deps configure
	cmake --build $(BUILD) -j $(JOBS) --target vc3d-tools

demo: tools
	@bash scripts/demo.sh $(BUILD) outputs

demo-quick: tools
	@VC3D_DEMO_QUICK=1 bash scripts/demo.sh $(BUILD) outputs-quick

test: test-deps build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

clean:
	rm -rf $(BUILD)
