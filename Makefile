# User-facing targets:
#   make test   install what a fresh Debian machine lacks, cargo test, then the Python tests;
#               the soaks run short (≤ 10 min warm on 2 cores)
#   make soak   only the soaks, at full size: valgrind natively and through FMPy, load/unload,
#               10^6-step long runs (release), the fuzzer's 60 s budget (CI runs test, then soak)
#   make demo   build the FMU, simulate it with FMPy and the presets, a sweep and the EN check
#               with vbi, plot into out/
# Helpers: make fmu | vbi | venv | system-deps | cargo-test | pytest | clean-venv
#
# Soak sizes: environment variables that the tests read, set here for each target
# (value in `make test` / `make soak`; override with e.g. `make soak SOAK_FUZZ_SECONDS=600`).
# `CI` never changes a size: under CI a missing valgrind or xmllint fails instead of skipping.
#   VBI_VALGRIND_CYCLES  instantiate/simulate/free cycles under valgrind memcheck, cycle i on
#                        model i % 4, natively (tests/hardening_valgrind.rs)
#                        and through FMPy (scripts/tests/test_valgrind_fmpy.py): 120 (30 per model) / 500
#   VBI_VALGRIND_CYCLES3 FMI 3.0 cycles besides those, in both (the same instance code through the FMI 3.0
#                        layer, each about 1.5 FMI 2.0 cycles' time under valgrind): 40 / 125
#                        (sized so that .ci/run stays well inside 90 min on this 2-core machine
#                        even when it runs 2-3x slower than usual: make test 10.5 to 29 min fresh)
#   VBI_VALGRIND_LOADS   loads/unloads of the library under valgrind, each instantiating every
#                        model (tests/hardening_valgrind.rs): 2 / 10
#   VBI_LONG_STEPS       communication steps per long run (tests/hardening_long_run.rs):
#                        100000 in the debug build / 1000000 in release
#   VBI_FUZZ_SECONDS     each fuzzer's time budget (tests/fuzz_api.rs, FMI 3.0: tests/fuzz_fmi3.rs): 5 / 60
#   VBI_FUZZ_MIN_CASES   cases each fuzzer runs even past its budget, so that a short run always
#                        covers the same prefix (deterministic with VBI_FUZZ_SEED): 900 / 0
# Seeds are not set here: .ci/run passes VBI_FUZZ_SEED and PROPTEST_RNG_SEED (fixed) to both.
SHELL := /bin/bash

PYTHON  ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
REQ     := scripts/requirements.txt
CARGO   ?= cargo
PYTEST_ARGS ?=

TEST_VALGRIND_CYCLES ?= 120
TEST_VALGRIND_CYCLES3 ?= 40
TEST_VALGRIND_LOADS  ?= 2
TEST_LONG_STEPS      ?= 100000
TEST_FUZZ_SECONDS    ?= 5
TEST_FUZZ_MIN_CASES  ?= 900
SOAK_VALGRIND_CYCLES ?= 500
SOAK_VALGRIND_CYCLES3 ?= 125
SOAK_VALGRIND_LOADS  ?= 10
SOAK_LONG_STEPS      ?= 1000000
SOAK_FUZZ_SECONDS    ?= 60
SOAK_FUZZ_MIN_CASES  ?= 0
TEST_ENV := env VBI_VALGRIND_CYCLES=$(TEST_VALGRIND_CYCLES) VBI_VALGRIND_CYCLES3=$(TEST_VALGRIND_CYCLES3) VBI_VALGRIND_LOADS=$(TEST_VALGRIND_LOADS) \
    VBI_LONG_STEPS=$(TEST_LONG_STEPS) VBI_FUZZ_SECONDS=$(TEST_FUZZ_SECONDS) VBI_FUZZ_MIN_CASES=$(TEST_FUZZ_MIN_CASES)
SOAK_ENV := env VBI_VALGRIND_CYCLES=$(SOAK_VALGRIND_CYCLES) VBI_VALGRIND_CYCLES3=$(SOAK_VALGRIND_CYCLES3) VBI_VALGRIND_LOADS=$(SOAK_VALGRIND_LOADS) \
    VBI_LONG_STEPS=$(SOAK_LONG_STEPS) VBI_FUZZ_SECONDS=$(SOAK_FUZZ_SECONDS) VBI_FUZZ_MIN_CASES=$(SOAK_FUZZ_MIN_CASES)

.PHONY: test soak demo fmu vbi venv system-deps cargo-test pytest clean-venv

test: system-deps
	$(MAKE) cargo-test
	$(MAKE) fmu vbi venv
	$(MAKE) pytest

# Only the soaks, each once at full size (their short versions ran in `make test`); --nocapture
# so that the log shows the sizes run and their times.
soak: system-deps
	$(MAKE) fmu venv
	$(SOAK_ENV) $(CARGO) test --test hardening_valgrind -- --nocapture
	$(SOAK_ENV) $(CARGO) test --release --test hardening_long_run -- --nocapture
	$(SOAK_ENV) $(CARGO) test --test fuzz_api -- --exact random_call_sequences_keep_every_invariant --nocapture
	$(SOAK_ENV) $(CARGO) test --test fuzz_fmi3 -- --exact random_fmi3_call_sequences_keep_every_invariant --nocapture
	$(SOAK_ENV) $(VPY) -m pytest -v -rA $(PYTEST_ARGS) \
	    scripts/tests/test_valgrind_fmpy.py::test_fmpy_cycles_under_valgrind

demo: fmu vbi venv
	$(VPY) scripts/demo.py --skip-build

# cargo decides itself whether anything is stale, so these are always "run".
fmu:
	$(CARGO) run --release -p fmu-build

vbi:
	$(CARGO) build --release --bin vbi

cargo-test: system-deps
	$(TEST_ENV) $(CARGO) test --workspace

pytest: venv
	$(TEST_ENV) $(VPY) -m pytest scripts/tests -v -rA $(PYTEST_ARGS)

venv: $(VENV)/.stamp

$(VENV)/.stamp: $(REQ)
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV) || { scripts/install_system_deps.sh && $(PYTHON) -m venv $(VENV); }
	$(VPY) -m pip install --quiet --disable-pip-version-check -r $(REQ)
	touch $@

system-deps:
	scripts/install_system_deps.sh

clean-venv:
	rm -rf $(VENV)
