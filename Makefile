# The two commands of the README: `make demo` (set up, then fly the paper's scenario) and
# `make test` (every test). Both create the virtual environment and build the package first.

SHELL := /bin/bash
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
# The optional extras installed with the package: CI adds ray (`make test EXTRAS=test,ray`), so
# that the Ray tests run there; without it they skip.
EXTRAS ?= test
comma := ,
STAMP := $(VENV)/.ubnav-installed-$(subst $(comma),-,$(EXTRAS))
SOURCES := $(shell find crates python scenarios -type f -not -name '*.pyc' 2>/dev/null) Cargo.toml Cargo.lock pyproject.toml

.PHONY: demo test install clean

demo: $(STAMP)
	$(BIN)/ubnav demo

test: $(STAMP)
	cargo test --workspace --release
	$(BIN)/python -m pytest

install: $(STAMP)

# `pip install .` builds the Rust core and its binding with maturin, as a user would. The build
# takes minutes the first time: cargo's "Compiling …" lines show how far it is (pip's own
# chatter is filtered out; pipefail keeps pip's exit status).
$(STAMP): $(SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@echo "ubnav: installing the Python dependencies and building the Rust core (a few minutes the first time)"
	$(BIN)/python -m pip install --quiet --upgrade pip
	set -o pipefail; $(BIN)/python -m pip install --verbose ".[$(EXTRAS)]" 2>&1 | { grep --line-buffered -E "^ *(Compiling|Finished|Downloading|Successfully installed)|[Ee]rror" || true; }
	touch $@

clean:
	rm -rf $(VENV) target
