# A thin layer over scripts/install_deps.sh and CMake. The README's two commands:
#   make demo   installs what is missing, builds, and runs the main job on the bundled sample
#   make test   installs what is missing, builds, and runs every test; then the sanitizer configuration
#               (make sanitize) runs the C++ tests and every fuzz target briefly (ends with its summary)
# The hardening configurations (docs/hardening.md), a second build folder built with clang:
#   make sanitize  the C++ tests under ASan + UBSan + LSan, then every fuzz target briefly (ctest -L fuzz)
#   make fuzz      every fuzz target for FUZZ_SECONDS each (default 600), its corpus kept between runs
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

SANITIZE_BUILD ?= build-sanitize
FUZZ_SECONDS ?= 600
# Reports abort with a stack; leaks are checked at exit; only third-party code is suppressed
# (tests/sanitizers/*.supp, each line with its reason).
SANITIZER_ENV = ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1 \
                UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1:suppressions=$(CURDIR)/tests/sanitizers/ubsan.supp \
                LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp:print_suppressions=0

.PHONY: all deps configure build demo test bench format clean sanitize-build sanitize fuzz

all: build

deps:
	@bash scripts/install_deps.sh

configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release --log-level=WARNING $(CMAKE_FLAGS)

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

# The main job needs the CLI, the library its Python binding loads and the Blender add-on's zip: build only
# those, so a fresh machine runs it without first compiling every test and benchmark. Its renders use
# Debian's Blender, so the bpy wheels the tests need (scripts/install_blender_wheels.sh) wait for `make test`.
demo:
	@bash scripts/install_deps.sh --no-blender-wheels
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release --log-level=WARNING $(CMAKE_FLAGS)
	@cmake --build $(BUILD) -j $(JOBS) --target perfuse_cli perfuse blender_addon_zip
	@/usr/bin/python3 scripts/main_job.py --build $(BUILD)

test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 900
	@$(MAKE) --no-print-directory sanitize

bench: build
	@bash scripts/install_deps.sh --bench
	@/usr/bin/python3 bench/run_peers.py --build $(BUILD)

# clang, ASan + UBSan, libFuzzer coverage; no benchmarks or host packages (they test nothing C++ adds). Only the
# C++ test executables and the fuzz targets are built. Its objects carry line tables (debug information), for
# which ccache by default keys on the folder: CCACHE_NOHASHDIR lets every clone share them (a cached object's
# line tables then name the folder that first compiled it; the reports' file:line stay right).
sanitize-build: deps
	@CC=clang CXX=clang++ cmake -S . -B $(SANITIZE_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo --log-level=WARNING \
	  -DPERFUSE_FUZZ=ON -DPERFUSE_BUILD_BENCH=OFF -DPERFUSE_BUILD_BLENDER_ADDON=OFF \
	  -DPERFUSE_BUILD_MAYA_PLUGIN=OFF -DPERFUSE_BUILD_HOUDINI_HDA=OFF $(CMAKE_FLAGS)
	@CCACHE_NOHASHDIR=1 $(SANITIZER_ENV) cmake --build $(SANITIZE_BUILD) -j $(JOBS) --target perfuse_cpp_tests perfuse_fuzz_targets

sanitize: sanitize-build
	@cd $(SANITIZE_BUILD) && $(SANITIZER_ENV) ctest --output-on-failure -j $(JOBS) --timeout 1800 -L 'cpp|fuzz'

fuzz: sanitize-build
	@$(SANITIZER_ENV) bash scripts/run_fuzzers.sh --seconds $(FUZZ_SECONDS) --bin $(SANITIZE_BUILD)/fuzz

format:
	@git ls-files -- '*.h' '*.cpp' | xargs clang-format -i --style=file

clean:
	@rm -rf $(BUILD)
