# footscan: the two commands of the README and a few more for developers.
#   make demo    install missing Debian packages, configure, build, run the main job (simulated rig)
#   make test    install, build, prepare the test environment, run every test
# Others: make build | deps | asan | tsan | fuzz | bench | format | clean
#   make asan    every test under AddressSanitizer + UndefinedBehaviorSanitizer (build/asan, clang)
#   make tsan    the capture tests under ThreadSanitizer (build/tsan; TSAN_LABEL='capture|pipeline' adds the batch executor's)
#   make fuzz    builds the libFuzzer targets (build/asan) and runs each for FUZZ_SECONDS
# CI (.ci/run) calls make test, then ci-asan-shard (core|drivers|capture plus a rotating group of
# the other labels), ci-fuzz and ci-tsan, and in one rotating slot ci-tsan-batch: the same jobs
# building only the targets they run. docs/reliability.md describes them.
# Build tree: build/release (Ninja, Release, -Werror). JOBS defaults to the number of cores.

JOBS ?= $(shell nproc)
BUILD_DIR ?= build/release
CMAKE_FLAGS ?=

.PHONY: all deps configure build test demo asan tsan fuzz ci-asan ci-asan-shard ci-tsan ci-fuzz ci-tsan-batch bench format clean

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

# The sanitizer builds compile with clang (asan, which also builds the fuzz targets) and gcc
# (tsan) without -Werror: warnings are the release build's job.
asan: deps
	cmake --preset asan
	cmake --build build/asan -j$(JOBS)
	tools/setup-test-env.sh
	$(ASAN_ENV) ctest --test-dir build/asan -j$(JOBS) --output-on-failure --timeout 1800

tsan: deps
	cmake --preset tsan
	cmake --build build/tsan -j$(JOBS)
	tools/setup-test-env.sh
	$(TSAN_ENV) ctest --test-dir build/tsan -L '$(TSAN_LABEL)' -E '$(TSAN_EXCLUDE)' --output-on-failure --timeout 1800

FUZZ_SECONDS ?= 20
# The fuzz preset is the asan build (build/asan): after `make asan` only the run is left.
fuzz: deps
	cmake --preset fuzz
	cmake --build build/asan -j$(JOBS) --target fuzzers
	FUZZ_SECONDS=$(FUZZ_SECONDS) tools/ci/run-fuzzers.sh build/asan

# CI variants: build only what runs. The test executables of a label are the ctest names
# with '/' replaced by '_' (cmake/FootscanHelpers.cmake).
# ThreadSanitizer: the recorder's tests (label capture). TSAN_LABEL='capture|pipeline' adds the
# batch executor's (not the Slurm test: its tasks run as Slurm jobs, outside the test process);
# that needs the whole project under TSan and core/parallel.h's TSan annotations for oneTBB,
# whose uninstrumented scheduler makes every parallel loop a false race
# (docs/reliability-tsan-fuzz.md). Suppressions name third-party internals only
# (tools/ci/tsan-suppressions.txt); FOOTSCAN_TEST_TIME_SCALE divides the simulated rigs' rates
# and multiplies the tests' deadlines (core/test_time_scale.h), the pass criteria stay.
# Left out, measured here at load average 22-27: the in-process fake GigE cameras (Aravis,
# recorder_aravis_test and the two fake-camera cases of recorder_faults_test) do not answer
# GVCP commands within Aravis' retries (2.5-5 s) at TSan speed, so the driver declares a live
# camera lost: a timing failure of the emulation, not a race. They run in make test and ASan.
TSAN_LABEL ?= capture
TSAN_EXCLUDE ?= ^(pipeline/batch_slurm_test|capture/recorder_aravis_test)$$
TSAN_GTEST_FILTER ?= -RecorderFaultsTest.AFakeGigECamera*:RecorderFaultsTest.LostPackets*
TSAN_TIME_SCALE ?= 10
TSAN_ENV = G_SLICE=always-malloc FOOTSCAN_TEST_TIME_SCALE=$(TSAN_TIME_SCALE) \
    GTEST_FILTER='$(TSAN_GTEST_FILTER)' \
    TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tools/ci/tsan-suppressions.txt"
# ASan+UBSan (build/asan, clang): the whole suite but the labels browser (node and chromium
# drive the viewer's page; the C++ behind it runs in the viewer tests) and slurm (its tasks run
# as Slurm jobs outside the test; the same batch code runs in pipeline/batch_local_test): both
# run in make test. LeakSanitizer is on. UBSan aborts at its first report (-fno-sanitize-recover
# in CMakeLists.txt). docs/reliability-asan.md: findings, timings, why these options.
ASAN_LABELS ?= .
ASAN_EXCLUDE_LABELS ?= ^(browser|slurm)$$
# The command and the models, which the tools and scenario tests run (the whole project);
# empty for a label set that does not need them (CI's core|drivers|capture job).
ASAN_EXTRA_TARGETS ?= footscan foot_models
# malloc_context_size and quarantine_size_mb: shorter allocation stacks in reports, freed memory
# poisoned for the last 32 MiB of frees (default 256): calib/calibrate_images_test 14.4 -> 11.2 s CPU.
ASAN_ENV = ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:abort_on_error=0:malloc_context_size=8:quarantine_size_mb=32" \
    UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Rotating shard (CI): a run takes ASAN_BASE_LABELS plus one of the ASAN_SHARDS label groups
# (space-separated). ASAN_SHARD=auto picks group (number of commits of HEAD) mod (number of
# groups) (tools/ci/rotation-slot.sh), so the CI runs of consecutive commits cycle through
# every group and N runs cover the whole suite; ASAN_SHARD=<k> picks group k (0-based). The
# footscan command and the models are built only for a group whose tests run them
# (ASAN_COMMAND_LABELS). `make asan` and a plain
# `make ci-asan` run everything. docs/reliability-asan.md: the groups' measured costs.
ASAN_BASE_LABELS ?= core|drivers|capture
ASAN_SHARDS ?= calib|recon fitting|sim pipeline|report|viewer|tools|tests
ASAN_COMMAND_LABELS ?= pipeline|tools|tests
ASAN_SHARD ?= auto
ci-asan-shard:
	@set -e; groups="$$(echo '$(ASAN_SHARDS)')"; set -- $$groups; n=$$#; k='$(ASAN_SHARD)'; \
	if [ "$$k" = auto ]; then k=$$(tools/ci/rotation-slot.sh $$n); fi; \
	[ "$$k" -ge 0 ] 2>/dev/null && [ "$$k" -lt $$n ] || { echo "ci-asan-shard: ASAN_SHARD=$$k: expected auto or 0..$$((n - 1))"; exit 1; }; \
	shift $$k; group="$$1"; extra=; \
	if echo "|$$group|" | grep -Eq '\|($(ASAN_COMMAND_LABELS))\|'; then extra='footscan foot_models'; fi; \
	echo "ci-asan-shard: group $$k of $$n: $(ASAN_BASE_LABELS)|$$group (extra targets: $${extra:-none})"; \
	$(MAKE) ci-asan ASAN_LABELS="^($(ASAN_BASE_LABELS)|$$group)\$$" ASAN_EXTRA_TARGETS="$$extra"

ci-asan: deps
	cmake --preset asan
	cmake --build build/asan -j$(JOBS) --target $(ASAN_EXTRA_TARGETS) \
	    $$(ctest --test-dir build/asan -L '$(ASAN_LABELS)' -LE '$(ASAN_EXCLUDE_LABELS)' -N | sed -n 's|^ *Test *#[0-9]*: *\([a-z0-9_]*\)/\([a-z0-9_]*\)$$|\1_\2|p')
	tools/setup-test-env.sh
	$(ASAN_ENV) ctest --test-dir build/asan -L '$(ASAN_LABELS)' -LE '$(ASAN_EXCLUDE_LABELS)' -j$(JOBS) --output-on-failure --timeout 1800

ci-tsan: deps
	cmake --preset tsan
	cmake --build build/tsan -j$(JOBS) --target \
	    $$(ctest --test-dir build/tsan -L '$(TSAN_LABEL)' -E '$(TSAN_EXCLUDE)' -N | sed -n 's|^ *Test *#[0-9]*: *\([a-z0-9_]*\)/\([a-z0-9_]*\)$$|\1_\2|p')
	tools/setup-test-env.sh
	$(TSAN_ENV) ctest --test-dir build/tsan -L '$(TSAN_LABEL)' -E '$(TSAN_EXCLUDE)' --output-on-failure --timeout 1800

# ThreadSanitizer of the batch executor on top of the release build (make build or make test):
# pipeline/ and its three tests instrumented, the rest the release objects, which carry
# core/parallel.h's oneTBB hand-over marks (tools/ci/tsan-batch.sh, docs/reliability-tsan-fuzz.md).
ci-tsan-batch: build
	tools/setup-test-env.sh
	TSAN_TIME_SCALE=$(TSAN_TIME_SCALE) tools/ci/tsan-batch.sh $(BUILD_DIR) build/tsan-batch

# CI's fuzz run: every target whose reader needs no more than core, drivers, capture and the
# few calib/fitting sources compiled into the fuzz helpers (the asan build of ci-asan has
# them), FUZZ_CI_SECONDS each. batch_plan_fuzz, sim_scene_fuzz and rig_fuzz need the pipeline,
# sim and calib libraries built under ASan (about the whole project again), so they run in
# `make fuzz` only (docs/reliability.md, "CI jobs").
FUZZ_CI_SECONDS ?= 10
FUZZ_CI_TARGETS ?= frame_record_fuzz segment_fuzz session_index_fuzz session_json_fuzz \
    capture_config_fuzz board_fuzz detection_cache_fuzz npy_fuzz npz_fuzz supr_model_fuzz \
    deformer_network_fuzz deformer_dataset_fuzz mesh_ply_fuzz mesh_obj_fuzz mesh_stl_fuzz \
    trigger_protocol_fuzz json_fuzz
ci-fuzz: deps
	cmake --preset fuzz
	cmake --build build/asan -j$(JOBS) --target $(FUZZ_CI_TARGETS)
	FUZZ_SECONDS=$(FUZZ_CI_SECONDS) tools/ci/run-fuzzers.sh build/asan $(FUZZ_CI_TARGETS)

bench: build
	tools/run-benchmarks.sh $(BUILD_DIR)

format:
	git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	rm -rf build
