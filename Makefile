# Two entry points (see README): `make demo` and `make test`. Both set everything up on a fresh
# machine: a virtualenv in .venv with the native module built by maturin (release profile) and
# the Python dependencies from pyproject.toml.

VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin

.PHONY: setup demo test test-rust test-python lint docs bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip 'maturin>=1.9.4,<2'

# The native module is built for this machine's CPU (AVX2/FMA/AVX-512 where present): the
# SIMD batch path runs about twice as fast as with the portable x86-64 baseline. `make setup
# PORTABLE=1` builds for any x86-64 (e.g. before copying the build to other machines).
# Results are bit-identical for any thread count within one build, not across CPU targets.
PORTABLE ?=
CPU_FLAGS := $(if $(PORTABLE),,-C target-cpu=native)

# maturin develop rebuilds incrementally (cargo's cache), so repeated runs are quick.
setup: $(BIN)/python
	RUSTFLAGS="$$RUSTFLAGS $(CPU_FLAGS)" VIRTUAL_ENV=$(abspath $(VENV)) \
		$(BIN)/maturin develop --release --extras test -q

demo: setup
	$(BIN)/flexarm demo

test: setup test-rust test-python

test-rust:
	cargo test --workspace

# One BLAS thread: the tests' small dense problems gain nothing from BLAS threads, and on a
# shared 2-core machine they oversubscribe the cores (the suite ran 7x slower).
test-python: setup
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest

lint: setup
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets -- -D warnings
	$(BIN)/ruff check python tests benchmarks examples
	$(BIN)/ruff format --check python tests benchmarks examples
	$(BIN)/python -m mypy.stubtest flexarm._flexpy --allowlist .ci/stubtest-allowlist.txt

# The documentation site, built strictly (any warning fails) into site/ (git-ignored).
# `setup` has just installed flexarm with the current pyproject.toml, so pip finds the `docs`
# extra in its metadata and only adds those packages. The banners that MkDocs' plugins print
# about MkDocs 2 are switched off: they are not warnings. No `-q`: it hides the warnings from
# the strict check, which then passes anything.
docs: setup
	$(BIN)/python -m pip install -q 'flexarm[docs]'
	NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict

bench: setup
	$(BIN)/python benchmarks/rollout_acrobot.py

clean:
	rm -rf $(VENV) target
