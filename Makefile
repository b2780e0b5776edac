# A thin layer over scripts/install_deps.sh and CMake. The README's two commands:
#   make demo   installs what is missing, builds, and runs the main job on the bundled sample
#   make test   installs what is missing, builds, and runs every test (ends with ctest's summary)
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all deps configure build demo test bench format clean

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

bench: build
	@bash scripts/install_deps.sh --bench
	@/usr/bin/python3 bench/run_peers.py --build $(BUILD)

format:
	@git ls-files -- '*.h' '*.cpp' | xargs clang-format -i --style=file

clean:
	@rm -rf $(BUILD)
