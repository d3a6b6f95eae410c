# footscan: the two commands of the README and a few more for developers.
#   make demo    install missing Debian packages, configure, build, run the main job (simulated rig)
#   make test    install, build, prepare the test environment, run every test
# Others: make build | deps | asan | tsan | bench | format | clean
# Build tree: build/release (Ninja, Release, -Werror). JOBS defaults to the number of cores.

JOBS ?= $(shell nproc)
BUILD_DIR ?= build/release
CMAKE_FLAGS ?=

.PHONY: all deps configure build test demo asan tsan bench format clean

all: build

deps:
	tools/install-deps.sh

$(BUILD_DIR)/build.ninja:
	cmake --preset release -DFOOTSCAN_WERROR=ON $(CMAKE_FLAGS)

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j$(JOBS)

test: build
	tools/setup-test-env.sh
	ctest --test-dir $(BUILD_DIR) -j$(JOBS) --output-on-failure --timeout 900

demo: build
	tools/demo.sh $(BUILD_DIR)

asan: deps
	cmake --preset asan -DFOOTSCAN_WERROR=ON
	cmake --build build/asan -j$(JOBS)
	tools/setup-test-env.sh
	ctest --test-dir build/asan -j$(JOBS) --output-on-failure --timeout 1800

tsan: deps
	cmake --preset tsan -DFOOTSCAN_WERROR=ON
	cmake --build build/tsan -j$(JOBS)
	tools/setup-test-env.sh
	ctest --test-dir build/tsan -L 'capture' --output-on-failure --timeout 1800

bench: build
	tools/run-benchmarks.sh $(BUILD_DIR)

format:
	git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	rm -rf build
