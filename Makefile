# The two commands of the README: `make demo` (set up, then fly the paper's scenario) and
# `make test` (every test). Both create the virtual environment and build the package first.

VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
STAMP := $(VENV)/.ubnav-installed
SOURCES := $(shell find crates python scenarios -type f -not -name '*.pyc' 2>/dev/null) Cargo.toml Cargo.lock pyproject.toml

.PHONY: demo test install clean

demo: $(STAMP)
	$(BIN)/ubnav demo

test: $(STAMP)
	cargo test --workspace --release
	$(BIN)/python -m pytest

install: $(STAMP)

# `pip install .` builds the Rust core and its binding with maturin, as a user would.
$(STAMP): $(SOURCES)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet ".[test]"
	touch $@

clean:
	rm -rf $(VENV) target
