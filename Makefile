# Everything bootstraps its own virtual environment in .venv from a machine that has only
# Python 3.11+, pip and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
FMUDIR := build/fmus

.PHONY: venv fmus test wheel-check demo bench clean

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
