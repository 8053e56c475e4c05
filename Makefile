# Convenience front end to CMake. `make run` and `make test` install what is missing
# (Debian packages, through tools/install-deps.sh), configure and build first.
BUILD ?= build
SANBUILD ?= build-san-clang
# The release build uses the default compiler (gcc), the sanitized one clang: CI builds and
# tests with both, each with -Werror.
SANCC ?= clang
JOBS ?= $(shell nproc 2>/dev/null || echo 2)

FUZZBUILD ?= build-fuzz
SECONDS ?= 60

.PHONY: all deps build run test test-release test-sanitize test-fuzz fuzz fuzz-build verify docs \
	install clean

all: build

deps:
	@tools/install-deps.sh

build: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release >/dev/null
	@cmake --build $(BUILD) -j $(JOBS)

# The beating ventricle, then its pictures (pv_loop.png, curves.png, snapshots.png).
run: build
	@tools/install-deps.sh --verify
	$(BUILD)/bin/cardiosph run scenes/lv_beat.yaml
	/usr/bin/python3 tools/plot_beat.py out/lv_beat

# The whole suite: the release build (gcc), then the unit tests again built by clang under
# AddressSanitizer and UndefinedBehaviorSanitizer, then each fuzz target for 20 seconds.
test: test-release test-sanitize test-fuzz

test-release: build
	@tools/install-deps.sh --verify
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

test-sanitize: deps
	@cmake -S . -B $(SANBUILD) -DCMAKE_C_COMPILER=$(SANCC) -DCMAKE_BUILD_TYPE=Debug \
	  -DCSPH_SANITIZE=ON >/dev/null
	@cmake --build $(SANBUILD) -j $(JOBS)
	@# intercept_tls_get_addr=0: LeakSanitizer's tracer can crash at a test's exit ("Tracer
	@# caught signal 11") while it walks the dynamic TLS of OpenMP threads, a race of the
	@# sanitizer runtime (google/sanitizers issue 1322); seen twice in test_ep under load.
	ASAN_OPTIONS=detect_leaks=1:intercept_tls_get_addr=0 UBSAN_OPTIONS=print_stacktrace=1 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/tests/support/lsan.supp \
	  ctest --test-dir $(SANBUILD) --output-on-failure -j $(JOBS) -L unit

# The fuzz targets of tests/fuzz (libFuzzer, clang, ASan and UBSan): `make fuzz SECONDS=N` runs
# each for N seconds, after replaying its regression inputs, and fails on any finding (kept in
# $(FUZZBUILD)/fuzz/findings).
fuzz-build: deps
	@cmake -S . -B $(FUZZBUILD) -DCMAKE_C_COMPILER=clang -DCMAKE_BUILD_TYPE=Debug \
	  -DCSPH_SANITIZE=ON -DCSPH_FUZZ=ON -DCMAKE_C_FLAGS=-fsanitize=fuzzer-no-link >/dev/null
	@cmake --build $(FUZZBUILD) -j $(JOBS) --target csph_fuzz_targets

fuzz: fuzz-build
	tests/fuzz/run.sh $(FUZZBUILD) $(SECONDS)

test-fuzz: fuzz-build
	tests/fuzz/run.sh $(FUZZBUILD) 20

# The verification study (Land benchmark, EP, cardiac elastodynamics): regenerates docs/VERIFICATION.md and
# docs/verification/*.png (hours on 2 cores: docs/VERIFICATION.md gives each part's time). Every
# run's output is kept in $(BUILD)/verify-runs, so a study that stops goes on where it stopped.
verify: build
	@tools/install-deps.sh --verify
	/usr/bin/python3 tools/verify/verify.py --build $(BUILD) --threads 2 --runs $(BUILD)/verify-runs

docs: build
	$(BUILD)/bin/cardiosph plugins --markdown > docs/PLUGINS.md

install: build
	cmake --install $(BUILD)

clean:
	rm -rf $(BUILD) $(SANBUILD) $(FUZZBUILD) out
