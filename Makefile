# User-facing commands. `make test` runs every test suite; `make sim` runs the
# main job (a push maneuver) against the emulated arm. Both set themselves up.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
BUILD  := build/native
M3     := build/m3
ASAN   := build/asan
# the developer tools' imports (tools/bench.py, tools/virtual_due/) beyond the installed
# package: the rigs of tests_hil_sim/, tools/ and scripts/ (this tree's host_tools first)
DEVPATH := PYTHONPATH=$(CURDIR)/host_tools:$(CURDIR)/tools:$(CURDIR)/tests_hil_sim:$(CURDIR)/scripts

.PHONY: all deps native m3 due due-sim test test-native test-asan test-fuzz test-python check-deps sim bench bench-full mutants clean

all: native

deps: $(VENV)/.stamp
	@scripts/ensure_deps.sh

# the host tools go in editable (pyproject.toml): .venv/bin/perseus runs this tree
$(VENV)/.stamp: requirements.txt pyproject.toml
	@scripts/ensure_deps.sh
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	$(PY) -m pip install -q -e .
	@touch $@

$(BUILD)/build.ninja: CMakeLists.txt
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo

native: deps $(BUILD)/build.ninja
	cmake --build $(BUILD)

m3: deps
	scripts/m3_image.sh $(M3)
	scripts/due_typecheck.sh

# the Due image itself (ELF + BIN in build/due) against the Arduino SAM core, WiFi and SD
# sources found on the machine (docs/building.md section 10; exit 3 = sources absent)
due:
	$(PYTHON) scripts/due_build.py

# the push of `make sim` on the Due image in the virtual Due, over its WiFi, at 1 Mbps and
# 57 600 baud (docs/virtual-due.md; exit 3 = SAM sources absent)
due-sim: deps
	$(DEVPATH) $(PY) tools/virtual_due/due_sim.py

test-native: native
	ctest --test-dir $(BUILD) --output-on-failure -j2

# the same GoogleTest suites again under AddressSanitizer + UBSan, in their own
# build directory (the bounds tests rely on ASan to see an overrun)
$(ASAN)/build.ninja: CMakeLists.txt
	cmake -S . -B $(ASAN) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPERSEUS_SANITIZE=ON

test-asan: deps $(ASAN)/build.ninja
	cmake --build $(ASAN) --target unit_tests
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --test-dir $(ASAN) --output-on-failure -j2

test-python: native
	$(PY) -m pytest -q

# a few seconds of every fuzz target (make bench runs them for minutes)
test-fuzz: deps
	scripts/fuzz.sh 3

# every system file the builds above read comes from a package ensure_deps.sh
# installs, and every Python import from requirements.txt (runs last: it reads
# the native, M3 and fuzz builds)
check-deps: deps
	$(PY) scripts/check_deps.py --python $(PY)

test: test-native test-asan m3 test-fuzz test-python check-deps

sim: native
	$(PY) host_tools/sim_run.py --build $(BUILD)

# make bench [CAMPAIGN=N] [SOAK=N] [FUZZ=S] [BENCH_ARGS=...]; bench-full is the
# 200-run fault campaign, the 500-run soak and 120 s per fuzz target on top
# (docs/performance.md). Exit status 1 on any FAIL; BENCH_ARGS=--strict: on any MISS too.
CAMPAIGN ?= 20
SOAK     ?= 0
FUZZ     ?= 10
bench: native
	$(DEVPATH) $(PY) tools/bench.py --build $(BUILD) --campaign-runs $(CAMPAIGN) --soak $(SOAK) --fuzz-seconds $(FUZZ) $(BENCH_ARGS)

bench-full: native
	$(DEVPATH) $(PY) tools/bench.py --build $(BUILD) --campaign-runs 200 --soak 500 --fuzz-seconds 120 $(BENCH_ARGS)

# make mutants [LIB=firmware/lib/traj ...] [BASE=commit] [SEED=1] [N=150]: mutation
# testing of firmware/lib and host_tools/perseus (scripts/mutants.py, docs/testing.md);
# N mutants sampled per library (0: all), only lines changed since BASE if given.
# Not part of make test: 150 C++ mutants take about an hour on two shared cores.
SEED ?= 1
N    ?= 150
mutants: native
	nice -n 10 $(PY) scripts/mutants.py --seed $(SEED) -n $(N) $(if $(BASE),--base $(BASE)) \
	  $(foreach l,$(LIB),--lib $(l))

clean:
	rm -rf build
