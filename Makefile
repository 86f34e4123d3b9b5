# Everything bootstraps its own virtual environment in .venv from a machine that has only
# Python 3.11+, pip and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
FMUDIR := build/fmus

.PHONY: venv fmus test fuzz wheel-check demo bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

venv: $(STAMP)

fmus: $(STAMP)
	$(BIN)/pneumaroll build-fmus --out $(FMUDIR)

test: fmus
	$(BIN)/python -m pytest -q

# The file readers fuzzed at length (tests/test_fuzz.py; make test runs 3000 cases).
# FUZZ_SEED picks other cases: a failure names the case, and the seed reproduces it.
FUZZ_CASES ?= 50000
FUZZ_SEED ?= 20
fuzz: $(STAMP)
	FUZZ_CASES=$(FUZZ_CASES) FUZZ_SEED=$(FUZZ_SEED) $(BIN)/python -m pytest -q tests/test_fuzz.py

# The wheel in a fresh virtual environment, run from outside the checkout (.ci/wheel-check);
# its FMUs are compared with those of build/fmus.
wheel-check: fmus
	PYTHON=$(PYTHON) .ci/wheel-check

demo: fmus
	$(BIN)/pneumaroll compare cornering s-turn bump airspring-bench valve-bench --out results

bench: fmus
	$(BIN)/pneumaroll bench

clean:
	rm -rf $(VENV) build results
