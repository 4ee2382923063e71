# Set-up on a fresh machine needs only python3: both targets create .venv when missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.rmp-installed
# One BLAS thread per process: results and timings do not depend on BLAS threading.
export OMP_NUM_THREADS := 1
export OPENBLAS_NUM_THREADS := 1
export MKL_NUM_THREADS := 1
export MPLBACKEND := Agg
# Python keeps the bytecode it compiles: the set-up installs without compiling (below), so a
# Python told not to write bytecode (PYTHONDONTWRITEBYTECODE, set on some machines) would
# compile every module again in every process (about 1 s more per command and per worker).
unexport PYTHONDONTWRITEBYTECODE

.PHONY: setup lint test test-slow reproduce docs bench clean

setup: $(STAMP)

# --no-compile: Python compiles a module when it is first imported (and keeps it), not every
# module of every package at install: 29 s of set-up instead of 53 s (CHANGELOG.md).
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -c constraints.txt -e '.[test]'
	touch $(STAMP)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check rmp tests benchmarks

# The suite in two parts: `test` (under 10 minutes on 2 cores) and the end-to-end runs marked
# slow (reproduce, the README's commands, oracles, faults, tuning), which CI runs after it.
test: lint
	$(BIN)/python -m pytest -n 2 -q -m 'not slow'

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m slow

reproduce: $(STAMP)
	$(BIN)/rmp reproduce

docs: $(STAMP)
	$(BIN)/python docs/build_reference.py

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build dist .pytest_cache
	find rmp tests benchmarks -name __pycache__ -type d -prune -exec rm -rf {} +
