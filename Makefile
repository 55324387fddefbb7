# Two entry points (see README): `make demo` and `make test`. Both set everything up on a fresh
# machine: a virtualenv in .venv with the native module built by maturin (release profile) and
# the Python dependencies from pyproject.toml (`make demo` only the runtime ones, `make test`
# also the test tools). `make test-quick` is a developer's loop of a few minutes.

VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin

.PHONY: setup setup-runtime demo test test-quick test-rust test-python lint docs bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip 'maturin>=1.9.4,<2'

# The native module is built for this machine's CPU (AVX2/FMA/AVX-512 where present). The
# SIMD batch kernels (every model's lanes, the simulator's step) choose their instruction set at
# run time in every build (`flexarm.build_info()["simd_level"]`), so a portable build runs them
# with AVX2/AVX-512 too (idle: every lane model at the native speed at the default level,
# docs/performance.md); the rest of the engine (the scalar paths) is compiled for
# the build target only, which is why the default stays native. `make setup PORTABLE=1` builds
# for any x86-64 (e.g. before copying the build to other machines); to measure both builds side
# by side, install the portable one as a wheel in a second virtualenv (docs/performance.md,
# "Measuring"). The SIMD lanes give the same bits in both builds.
PORTABLE ?=
CPU_FLAGS := $(if $(PORTABLE),,-C target-cpu=native)

# maturin develop rebuilds incrementally (cargo's cache), so repeated runs are quick; the first
# build compiles the Rust engine and its dependencies, which takes a few minutes: one line says
# so, as `-q` and PIP_QUIET keep maturin's, pip's and cargo's output for errors only.
BUILD_NOTE = @echo "flexarm: compiling the Rust engine (release; the first build takes 3-10 minutes, later ones seconds)..."
MATURIN = PIP_QUIET=1 RUSTFLAGS="$$RUSTFLAGS $(CPU_FLAGS)" VIRTUAL_ENV=$(abspath $(VENV)) \
	$(BIN)/maturin develop --release -q

setup: $(BIN)/python
	$(BUILD_NOTE)
	$(MATURIN) --extras test

# The demo needs only the runtime dependencies (numpy, scipy, python-control, matplotlib, ...).
setup-runtime: $(BIN)/python
	$(BUILD_NOTE)
	$(MATURIN)

demo: setup-runtime
	$(BIN)/flexarm demo

test: setup test-rust test-python

test-rust:
	cargo test --workspace

# A developer's loop (a few minutes on 2 cores): the Rust core's unit tests and the Python tests
# of models, rollouts, controllers, results files and the command line, without the long
# studies and example scripts. `make test` stays the whole suite (CI runs it).
QUICK_TESTS = tests/test_models.py tests/test_rollout.py tests/test_rollout_outputs.py \
	tests/test_controllers.py tests/test_schema.py tests/test_results.py tests/cli/test_spec.py \
	tests/cli/test_errors.py
test-quick: setup
	cargo test -p flexcore --lib -q
	OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q -x -m "not slow" $(QUICK_TESTS)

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
