# User-facing targets:
#   make test   install what a fresh Debian machine lacks, cargo test, then the Python tests
#   make demo   build the FMU, simulate it with FMPy and the presets with vbi, plot into out/
# Helpers: make fmu | vbi | venv | system-deps | cargo-test | pytest | clean-venv
SHELL := /bin/bash

PYTHON  ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
REQ     := scripts/requirements.txt
CARGO   ?= cargo
PYTEST_ARGS ?=

.PHONY: test demo fmu vbi venv system-deps cargo-test pytest clean-venv

test: system-deps
	$(MAKE) cargo-test
	$(MAKE) fmu vbi venv
	$(MAKE) pytest

demo: fmu vbi venv
	$(VPY) scripts/demo.py --skip-build

# cargo decides itself whether anything is stale, so these are always "run".
fmu:
	$(CARGO) run --release -p fmu-build

vbi:
	$(CARGO) build --release --bin vbi

cargo-test: system-deps
	$(CARGO) test --workspace
	# 10^6 communication steps: in release (the debug build runs 10^5).
	$(CARGO) test --release --test hardening_long_run

pytest: venv
	$(VPY) -m pytest scripts/tests -v -rA $(PYTEST_ARGS)

venv: $(VENV)/.stamp

$(VENV)/.stamp: $(REQ)
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV) || { scripts/install_system_deps.sh && $(PYTHON) -m venv $(VENV); }
	$(VPY) -m pip install --quiet --disable-pip-version-check -r $(REQ)
	touch $@

system-deps:
	scripts/install_system_deps.sh

clean-venv:
	rm -rf $(VENV)
