# grsph developer commands: a thin wrapper around pip, meson and pytest.
#   make demo    build, set up and run the default scene (a small tidal disruption), write demo/tde.png
#   make test    build and run the test suite (slow cases excluded; make test-all for all)
#   make debug   build with -fcheck=all and FP traps in .venv-debug and run the tests there
#                (all of make test's but the release_only ones, whose code runs there in shorter tests)
#   make bench   speed against error, written to docs/benchmarks.md
#   make bench-phantom PHANTOM_DIR=...   the same-machine comparisons with PHANTOM (sections 18-21)
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
DEBUG_VENV := .venv-debug
DEPS := meson-python meson ninja numpy scipy h5py f90nml matplotlib tqdm pytest ruff fortitude-lint==0.10.0 findent==4.3.6 sarracen scikit-learn
FORTRAN := $(shell find src/fortran -name '*.f90')
export OMP_NUM_THREADS ?= 2

.PHONY: all install test test-all demo debug bench bench-phantom lint format clean gfortran
all: install

gfortran:
	@command -v gfortran >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing gfortran (apt-get)"; apt-get update -qq && apt-get install -y -qq gfortran >/dev/null; \
	  else echo "gfortran is missing; install it with: sudo apt-get install gfortran" >&2; exit 1; fi; }

%/.deps-ok: pyproject.toml Makefile
	$(PYTHON) -m venv $*
	$*/bin/python -m pip install -q --upgrade pip
	$*/bin/python -m pip install -q $(DEPS)
	touch $@

# the venv's bin/ must be on PATH so meson-python finds the venv's meson and ninja (docs/building.md)
install: gfortran $(VENV)/.deps-ok
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/python -m pip install -q --no-build-isolation -e . -Cbuild-dir=build
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/python -c "import grsph.core"

test: install
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/python -m pytest -m "not slow"

test-all: install
	PATH=$(abspath $(VENV))/bin:$$PATH $(VENV)/bin/python -m pytest

# a small tidal disruption: a 1e4-particle star relaxed on the fly, through pericentre and a little after
demo: install
	rm -rf demo && mkdir demo
	cd demo && PATH=$(abspath $(VENV))/bin:$$PATH grsph-setup tde --set npart=10000 --set tmax=1300 --set ndumps=13 && \
	  PATH=$(abspath $(VENV))/bin:$$PATH grsph-run tde.in && \
	  PATH=$(abspath $(VENV))/bin:$$PATH grsph-plot tde -o tde.png
	@echo "demo picture: demo/tde.png"

debug: gfortran $(DEBUG_VENV)/.deps-ok
	PATH=$(abspath $(DEBUG_VENV))/bin:$$PATH $(DEBUG_VENV)/bin/python -m pip install -q --no-build-isolation -e . \
	  -Cbuild-dir=build-debug -Csetup-args=-Dchecks=true -Csetup-args=-Dbuildtype=debug
	PATH=$(abspath $(DEBUG_VENV))/bin:$$PATH $(DEBUG_VENV)/bin/python -c "import grsph.core as c; assert c.DEBUG_BUILD"
	PATH=$(abspath $(DEBUG_VENV))/bin:$$PATH $(DEBUG_VENV)/bin/python -X faulthandler -m pytest -m "not slow and not release_only"

bench: install
	PATH=$(abspath $(VENV))/bin:$$PATH grsph-bench -o docs/benchmarks.md

# the side-by-side comparisons alone (sections 18-21): PHANTOM_DIR=/path/to/phantom/checkout
bench-phantom: install
	@test -n "$(PHANTOM_DIR)" || { echo "make bench-phantom: set PHANTOM_DIR to a PHANTOM source checkout" >&2; exit 1; }
	PATH=$(abspath $(VENV))/bin:$$PATH PHANTOM_DIR=$(abspath $(PHANTOM_DIR)) grsph-bench -o docs/benchmarks.md --only phantom,phantom_michel,phantom_disc,phantom_tde

# Python: ruff; Fortran: fortitude (rules in fortitude.toml) and findent's layout (docs/building.md)
lint: $(VENV)/.deps-ok
	$(VENV)/bin/ruff check src setups tests && $(VENV)/bin/ruff format --check src setups tests
	$(VENV)/bin/fortitude check src/fortran
	@scripts/findent-layout $(FORTRAN)

format: $(VENV)/.deps-ok
	$(VENV)/bin/ruff format src setups tests && $(VENV)/bin/ruff check --fix src setups tests
	scripts/findent-layout --fix $(FORTRAN)

clean:
	rm -rf build build-debug demo .pytest_cache
