# vc3d: `make demo` and `make test` each install what is missing, build build/ in Release, then run.
# `make demo` builds the libraries, tools and benchmarks; `make test` builds everything (tests too).
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: deps test-deps configure build tools demo-programs demo demo-quick test clean fuzz test-sanitize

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

# The demo runs the tools and the quick form of each benchmark (its report charts them).
DEMO_TARGETS = vc3d-tools vc3d-bench-render vc3d-bench-nerf vc3d-bench-points vc3d-bench-surface
demo-programs: deps configure
	cmake --build $(BUILD) -j $(JOBS) --target $(DEMO_TARGETS)

demo: demo-programs
	@bash scripts/demo.sh $(BUILD) outputs

demo-quick: demo-programs
	@VC3D_DEMO_QUICK=1 bash scripts/demo.sh $(BUILD) outputs-quick

test: test-deps build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# libFuzzer targets of the readers (tests/fuzz/) in their own clang-14 build folder: builds the
# libraries instrumented (ASan + UBSan + coverage), then runs each target for FUZZ_SECONDS or
# FUZZ_RUNS executions, whichever comes first (-1: no limit), on its seed corpus
# tests/fuzz/corpus/<target>/ plus the units found so far ($(FUZZ_BUILD)/tests/fuzz/corpus/<target>/)
# and prints its executions; crashes are saved as $(FUZZ_BUILD)/artifacts/<target>-crash-*.
# `make fuzz FUZZ_TARGETS="ply config" FUZZ_RUNS=1000000 FUZZ_SECONDS=100000` runs two targets
# to 10^6 executions each. Never part of `make test`.
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 60
FUZZ_RUNS ?= -1
FUZZ_TARGETS ?= ply points blender config checkpoint cube_meta npy
# EIGEN_MALLOC_ALREADY_ALIGNED=1: under ASan Eigen would switch to its own aligned allocator, whose
# frees do not match the allocations of the uninstrumented PCL (heap-buffer-overflow in
# GreedyProjectionTriangulation's destructor); glibc's malloc is 16-byte aligned, as Eigen assumes
# without ASan.
SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize=vptr -fno-sanitize-recover=undefined -fno-omit-frame-pointer \
  -DEIGEN_MALLOC_ALREADY_ALIGNED=1
SAN_ENV := ASAN_OPTIONS=detect_leaks=0:detect_container_overflow=0:abort_on_error=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$(CURDIR)/tests/sanitize/ubsan.supp
# The fuzz targets also look for leaks (libFuzzer runs LeakSanitizer after an input that allocated
# more than it freed); `make test-sanitize` runs without leak detection.
FUZZ_ENV := $(subst detect_leaks=0,detect_leaks=1,$(SAN_ENV))

$(FUZZ_BUILD)/CMakeCache.txt:
	@$(MAKE) --no-print-directory test-deps
	cmake -S . -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang-14 \
	  -DCMAKE_CXX_COMPILER=clang++-14 -DVC3D_FUZZ=ON -DVC3D_BUILD_TESTS=OFF -DVC3D_BUILD_BENCH=OFF \
	  -DVC3D_PYTHON=OFF -DCMAKE_C_FLAGS="-fsanitize=fuzzer-no-link $(SAN_FLAGS)" \
	  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link $(SAN_FLAGS)" \
	  -DCMAKE_EXE_LINKER_FLAGS="$(SAN_FLAGS)" -DCMAKE_SHARED_LINKER_FLAGS="$(SAN_FLAGS)"

fuzz: $(FUZZ_BUILD)/CMakeCache.txt
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target $(addprefix fuzz_,$(FUZZ_TARGETS))
	@mkdir -p $(FUZZ_BUILD)/artifacts; status=0; \
	for t in $(FUZZ_TARGETS); do \
	  mkdir -p $(FUZZ_BUILD)/tests/fuzz/corpus/$$t; start=$$(date +%s); \
	  $(FUZZ_ENV) $(FUZZ_BUILD)/bin/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -runs=$(FUZZ_RUNS) -timeout=10 \
	    -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix=$(FUZZ_BUILD)/artifacts/$$t- \
	    $(FUZZ_BUILD)/tests/fuzz/corpus/$$t tests/fuzz/corpus/$$t > $(FUZZ_BUILD)/fuzz-$$t.log 2>&1 || status=1; \
	  echo "fuzz_$$t: $$(grep -m1 -o 'number_of_executed_units: *[0-9]*' $(FUZZ_BUILD)/fuzz-$$t.log | grep -o '[0-9]*$$') executions in $$(( $$(date +%s) - start )) s, $$(ls $(FUZZ_BUILD)/artifacts | grep -c "^$$t-") findings (log: $(FUZZ_BUILD)/fuzz-$$t.log)"; \
	done; exit $$status

# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (gcc), in build-asan/,
# benchmarks included (the demo test runs their quick forms). The consumer project and the Python
# module are left out (they load an uninstrumented host).
SAN_BUILD ?= build-asan
test-sanitize: test-deps
	cmake -S . -B $(SAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVC3D_BUILD_BENCH=ON -DVC3D_PYTHON=OFF \
	  -DCMAKE_C_FLAGS="$(SAN_FLAGS)" -DCMAKE_CXX_FLAGS="$(SAN_FLAGS)" \
	  -DCMAKE_EXE_LINKER_FLAGS="$(SAN_FLAGS)" -DCMAKE_SHARED_LINKER_FLAGS="$(SAN_FLAGS)"
	cmake --build $(SAN_BUILD) -j $(JOBS)
	cd $(SAN_BUILD) && $(SAN_ENV) ctest --output-on-failure -j $(JOBS) -E 'vc3d_consumer|python'

clean:
	rm -rf $(BUILD)
