# Everything bootstraps its own virtual environment in .venv from a machine that has only
# Python 3.11+, pip and make.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

# One set of FMUs for everything make runs: build-fmus writes them here and the CLI (demo),
# the tests and wheel-check read them from here (the CLI's default folder is this variable).
export PNEUMAROLL_FMU_DIR ?= $(CURDIR)/build/fmus

# The editable install is "strict": a tree of links in build/__editable__.* on a static
# sys.path entry, so the package is a regular package that a folder named pneumaroll in the
# current directory cannot shadow.  A link tree holds the files that existed when it was made,
# so the install is redone when the set of source files changes (not when a file is edited).
SOURCE_LIST := build/source-files.txt
$(shell mkdir -p build && find src fmus orchestrator -type f ! -path '*/__pycache__/*' \
    ! -name '*.pyc' | LC_ALL=C sort > $(SOURCE_LIST).new \
    && (cmp -s $(SOURCE_LIST).new $(SOURCE_LIST) || mv $(SOURCE_LIST).new $(SOURCE_LIST)); \
    rm -f $(SOURCE_LIST).new)

.PHONY: venv fmus test test-slow test-all fuzz wheel-check wine test-wine demo bench clean

$(STAMP): pyproject.toml setup.py $(SOURCE_LIST)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	@echo "installing pneumaroll and its dependencies into $(VENV) (a few minutes the first time)"
	$(BIN)/python -m pip install --progress-bar on -e ".[test]" --config-settings editable_mode=strict
	touch $(STAMP)

venv: $(STAMP)

fmus: $(STAMP)
	$(BIN)/pneumaroll build-fmus --fmi-version all

# The default suite (about 15 min on two shared cores); the slow sets (long fuzzing, fresh
# environments, other FMI tools' installs) are marked slow and run by test-slow / test-all.
test: fmus
	$(BIN)/python -m pytest -q -m "not slow"

test-slow: fmus
	$(BIN)/python -m pytest -q -m slow

test-all: fmus
	$(BIN)/python -m pytest -q

# The file readers fuzzed at length (tests/test_fuzz.py; make test runs 3000 cases).
# FUZZ_SEED picks other cases: a failure names the case, and the seed reproduces it.
FUZZ_CASES ?= 50000
FUZZ_SEED ?= 20
fuzz: $(STAMP)
	FUZZ_CASES=$(FUZZ_CASES) FUZZ_SEED=$(FUZZ_SEED) $(BIN)/python -m pytest -q tests/test_fuzz.py

# The wheel in a fresh virtual environment, run from outside the checkout (.ci/wheel-check);
# its FMUs are compared with those of $(PNEUMAROLL_FMU_DIR).
wheel-check: fmus
	PYTHON=$(PYTHON) .ci/wheel-check

# Wine, to run the FMUs' win64 binaries (tests/test_wine.py): Debian's wine64 when no wine is
# on the machine (root; docs/native.md "Windows"), nothing when one is.
wine:
	@if command -v wine64 >/dev/null 2>&1 || command -v wine >/dev/null 2>&1 \
	    || test -x /usr/lib/wine/wine64; then echo "wine: already installed"; else \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
	    apt-get install -y -qq --no-install-recommends wine64; fi

# The Windows check alone: the win64 binaries stepped under Wine against linux64's.
test-wine: wine fmus
	$(BIN)/python -m pytest -q tests/test_wine.py tests/test_native_binary.py -k wine

demo: fmus
	$(BIN)/pneumaroll compare cornering s-turn bump airspring-bench valve-bench --out results

bench: fmus
	$(BIN)/pneumaroll bench

clean:
	rm -rf $(VENV) build results
