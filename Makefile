# slidercrank: the two commands of the README.
#
#   make demo   set everything up (.venv, release build of the extension) and run the main job:
#               the paper's reproduction (figures 4-7, metrics.csv/md, targets) into results/
#   make test   set everything up and run every check (Rust and Python); .ci/run calls this
#   make docs   the API references: Rust (cargo doc, target/doc) and Python (pdoc, docs/api)
#
# Needs only the toolchains: cargo (Rust >= 1.80) and python3 (>= 3.11) with pip and venv.
# Network: crates.io and PyPI only (cargo fetches crates, pip fetches a current pip, numpy,
# matplotlib, maturin, pytest, ruff, mypy, pdoc and the optional extras the tests use:
# dask[distributed], control, pandas). Everything Python goes into .venv; nothing is
# installed system-wide.

SHELL := /bin/bash
.SHELLFLAGS := -euo pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:

PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
# Written by the editable install (maturin builds in release mode for pip). Its time stamp
# tells make whether the Rust sources changed since the last build.
EXT := python/slidercrank/_native.abi3.so
# (Only what goes into the extension: the crates' src/ folders and manifests, not their tests.)
RUST_SOURCES := Cargo.toml Cargo.lock pyproject.toml \
	$(shell find crates -path '*/src/*.rs' -o -name Cargo.toml 2>/dev/null)
PIP := $(VPY) -m pip --disable-pip-version-check
# The optional extras the tests use: dask (the LocalCluster sweep test), control (interop),
# pandas (the sweep table).
EXTRAS := dev,cluster,control,sweep

.PHONY: help setup demo test rust-test rust-doc embedded-check firmware ffi python-check python-doc docs clean

help:
	@echo "make demo   set up .venv and reproduce the paper's example (writes results/)"
	@echo "make test   set up .venv and run all checks (cargo fmt/clippy/test, no_std build, ruff, mypy, stubtest, pytest)"
	@echo "make docs   build the API references (target/doc for Rust, docs/api for Python)"
	@echo "make clean  remove .venv, build outputs and results/"

# A virtual environment with the package installed (editable: Python files are used in place,
# the extension is rebuilt when a Rust source changes).
$(VPY):
	$(PYTHON) -m venv $(VENV)

# pip is upgraded first: a venv gets the pip its Python shipped with, which may be older than
# what maturin's editable installs and the dependencies' wheels need.
$(EXT): $(VPY) $(RUST_SOURCES)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet --editable '.[$(EXTRAS)]'
	@test -f $@ || { echo "expected the extension at $@ after the install" >&2; exit 1; }
	@touch $@

setup: $(EXT)

demo: setup
	$(VENV)/bin/slidercrank reproduce --preset both --out results

# Everything CI checks. The Rust checks come first (they need no Python environment).
test: rust-test embedded-check firmware ffi python-check docs

# The API references, built with every warning an error (a broken link or an undocumented
# item fails `make test`).
docs: rust-doc python-doc

rust-doc:
	RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps

# pdoc renders the NumPy-style docstrings, the extension's included. Every
# public module is named: pdoc would otherwise show only the submodules in __all__ (and
# warn once for those named twice, which is harmless).
PY_MODULES := slidercrank $(subst /,.,$(patsubst python/%.py,%,$(filter-out %/__init__.py \
	%/__main__.py,$(wildcard python/slidercrank/*.py))))
python-doc: setup
	rm -rf docs/api
	$(VPY) -W error -W "ignore:The module specification:UserWarning" -W "ignore:Error parsing type annotation ForwardRef(:UserWarning" -m pdoc --docformat numpy --output-directory docs/api $(PY_MODULES)
	@test -f docs/api/slidercrank.html

rust-test:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test --workspace

# The control crate linked into a #![no_std] #![no_main] binary without an allocator
# (fails if std or alloc sneaks in; the script also proves it would fail).
embedded-check:
	bash tests/embedded/check.sh

# Cortex-M4F and M0 firmware under QEMU (installs its Debian packages if missing): panic-never
# links, forces bit-identical to the host, no software double in f32, instructions per step.
firmware:
	bash firmware/check.sh

# The C ABI: the cbindgen header up to date, the C example equal to the Rust API on the host,
# and linked for the Cortex-M4F (after `firmware`, which installs the ARM tools).
ffi:
	bash crates/slidercrank-ffi/check.sh

python-check: setup
	$(VPY) -m ruff check python tests examples
	$(VPY) -m mypy python/slidercrank
	$(VPY) -m mypy.stubtest slidercrank._native
	$(VPY) -m pytest
	# The examples in the docstrings (__main__ would run the command line on import).
	$(VPY) -m pytest --doctest-modules python/slidercrank --ignore=python/slidercrank/__main__.py

# The fuzz targets (fuzz/: a controller step, re-acquisition after a burst of bad readings,
# the SRWNN blob loader) built with libFuzzer and run 10 s each where a nightly toolchain is
# present (skipped otherwise; their proptest versions run in cargo test every time). Not yet
# a prerequisite of `test`: see fuzz/smoke.sh.
.PHONY: fuzz-smoke
fuzz-smoke:
	bash fuzz/smoke.sh

clean:
	rm -rf $(VENV) results $(EXT) tests/embedded/target firmware/target docs/api
	cargo clean
