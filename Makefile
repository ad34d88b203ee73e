# slidercrank: the two commands of the README.
#
#   make demo   set everything up (.venv, release build of the extension) and run the main job:
#               the paper's reproduction (figures 4-7, metrics.csv/md, targets) into results/
#   make test   set everything up and run every check (Rust and Python); .ci/run calls this
#   make docs   the documentation site (docs/_build/html: Sphinx, the gallery run from examples/,
#               the executed tutorial), with the API references: Rust (cargo doc, target/doc) and
#               Python (pdoc, docs/api)
#   make wheel  an abi3 manylinux_2_28 wheel and the sdist (target/dist), each tested in a clean venv
#
# Needs only the toolchains: cargo (Rust: the workspace's `rust-version` in Cargo.toml) and
# python3 (>= 3.11) with pip and venv. Network: crates.io and PyPI only. `make demo` installs
# what the package needs to run (numpy, matplotlib, tqdm; maturin to build the extension);
# `make test` adds the test tool chain (the extras below: pytest, ruff, mypy, pdoc, hypothesis,
# pandas, dask[distributed], control). Everything Python goes into .venv; nothing is installed
# system-wide.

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
# pandas (the sweep table), optuna (sc.tune), the site's Sphinx tool chain (docs).
EXTRAS := dev,cluster,control,sweep,tune,docs

.PHONY: help setup demo test rust-test rust-doc embedded-check firmware ffi python-check python-doc docs clean
.PHONY: site site-check wheel publish-check citation-check

help:
	@echo "make demo   set up .venv with what the package needs to run and reproduce the paper's example (writes results/)"
	@echo "make test   set up .venv and run all checks (cargo fmt/clippy/test, no_std build, firmware, C ABI, ruff check and format, mypy, stubtest, pytest, the site)"
	@echo "make docs   build the documentation site (docs/_build/html) with the API references"
	@echo "make wheel  build the wheel and the sdist (target/dist) and test them in clean venvs"
	@echo "make clean  remove .venv, build outputs and results/"

# A virtual environment with the package installed (editable: Python files are used in place,
# the extension is rebuilt when a Rust source changes).
$(VPY):
	$(PYTHON) -m venv $(VENV)

# pip is upgraded first: a venv gets the pip its Python shipped with, which may be older than
# what maturin's editable installs and the dependencies' wheels need. The install is verbose
# (-v) so that maturin's and cargo's progress shows: the first build compiles the crates in
# release mode for several minutes (docs/results.md gives a measured time).
$(EXT): $(VPY) $(RUST_SOURCES)
	$(PIP) install --quiet --upgrade pip
	@echo "Installing slidercrank and building its extension (release). A first build compiles every"
	@echo "crate: 22 min on this project's 2-core machine under load, less on a quiet one"
	@echo "(docs/results.md, \"Build time\"); later builds redo only what changed."
	$(PIP) install -v --editable .
	@test -f $@ || { echo "expected the extension at $@ after the install" >&2; exit 1; }
	@touch $@

# The test tool chain: the extras of pyproject.toml, installed without rebuilding the extension
# (their requirements are read from pyproject.toml, the one place they are listed).
TEST_DEPS := $(VENV)/.test-extras
$(TEST_DEPS): pyproject.toml | $(EXT)
	$(VPY) -c 'import sys, tomllib; x = tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]; print("\n".join(r for e in sys.argv[1].split(",") for r in x[e]))' '$(EXTRAS)' > $@.txt
	$(PIP) install --quiet --requirement $@.txt
	@mv $@.txt $@

# The package with the test tool chain (what `make test` and `make docs` use).
setup: $(TEST_DEPS)

demo: $(EXT)
	$(VENV)/bin/slidercrank reproduce --preset both --out results

# Everything CI checks. The Rust checks come first (they need no Python environment). The
# wheel's check (`make wheel`: a second release build with zig and the Python suite again in a
# clean venv, 15-20 min more on a 2-core machine) is not part of it yet.
test: rust-test embedded-check fuzz-smoke firmware ffi python-check docs site-check publish-check citation-check

# The API references, built with every warning an error (a broken link or an undocumented
# item fails `make test`).
docs: rust-doc python-doc site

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
	$(VPY) -m ruff format --check python tests examples benches
	$(VPY) -m mypy python/slidercrank
	$(VPY) -m mypy.stubtest slidercrank._native
	$(VPY) -m pytest
	# The examples in the docstrings (__main__ would run the command line on import).
	$(VPY) -m pytest --doctest-modules python/slidercrank --ignore=python/slidercrank/__main__.py

# The fuzz targets (fuzz/: a controller step, re-acquisition after a burst of bad readings,
# the SRWNN blob loader) built with libFuzzer and run 5 s each in `make test` where a nightly
# toolchain is present (skipped otherwise; their proptest versions run in cargo test every
# time): about 3 min on an idle 2-core machine, most of it the build. FUZZ_SECONDS=600 for a
# longer campaign.
.PHONY: fuzz-smoke
fuzz-smoke:
	FUZZ_SECONDS=$${FUZZ_SECONDS:-5} bash fuzz/smoke.sh

clean:
	rm -rf $(VENV) results $(EXT) tests/embedded/target firmware/target docs/api docs/_build docs/gallery docs/_generated
	cargo clean

# ---- Publishing: the documentation site, the wheel and the sdist, the crates, the citation ----

# The README's two pictures (docs/img/): the tuned reproduction's one-page summary and the last
# frame of its animation, at screen resolution. Committed because a README is read where
# nothing is built (GitHub, crates.io, PyPI); regenerate them when the results change.
.PHONY: readme-images
readme-images: $(EXT)
	$(VPY) -c 'import shutil, slidercrank as sc; r = sc.reproduce("target/readme", "tuned", dpi=90, quiet=True); shutil.copy(r.out_dir / "summary_tuned.png", "docs/img/summary.png"); shutil.copy(r.out_dir / "hybrid_tuned_nominal_frame.png", "docs/img/frame.png")'

SITE := docs/_build/html
DIST := target/dist

# The site: Sphinx runs the gallery (examples/ with small settings, docs/_ext/gallery_scraper.py)
# and executes the tutorial notebook (an error in either fails the build); the pdoc and rustdoc
# references are copied in (api/, rust/).
site: setup rust-doc python-doc
	rm -rf $(SITE) docs/gallery docs/_build/gallery-out docs/_build/.doctrees docs/_generated
	$(VENV)/bin/sphinx-build -q -W --keep-going -b html -d docs/_build/.doctrees docs $(SITE)
	cp -r docs/api $(SITE)/api
	cp -r target/doc $(SITE)/rust
	@echo "site: $(SITE)/index.html"

# The site in headless Chromium (Debian's chromium and chromium-driver, installed if missing).
site-check: site
	bash docs/install_browser.sh
	$(VPY) docs/check_site.py $(SITE)

# An abi3 wheel for manylinux_2_28 (maturin links with zig against that glibc) and the sdist,
# from the same target/ as the earlier steps; tests/wheel/check.sh tests both in clean venvs.
wheel: setup
	$(PIP) install --quiet 'maturin[zig]>=1.9.4,<2'
	rm -rf $(DIST)
	# (maturin finds zig as `python -m ziglang` of the python on the PATH: the venv's.)
	PATH="$(abspath $(VENV))/bin:$$PATH" $(VENV)/bin/maturin build --release --zig \
		--compatibility manylinux_2_28 --interpreter $(VPY) --out $(DIST)
	$(VENV)/bin/maturin sdist --out $(DIST)
	bash tests/wheel/check.sh $(DIST) $(abspath $(VPY))

# `cargo publish --dry-run` of every publishable crate (packaged and built as crates.io would,
# the unpublished workspace dependencies through cargo's temporary local registry), failing on
# any warning but the dry run's own.
# Cargo takes a registry crate of a given version as immutable, so a later dry run of the same
# version would reuse the earlier one's packaged crates, their unpacked copies in CARGO_HOME
# and their build: all three removed first (the build in a target dir of its own).
publish-check:
	rm -rf target/package target/publish-check $${CARGO_HOME:-$$HOME/.cargo}/registry/src/-*/slidercrank-*
	cargo publish --dry-run --workspace --allow-dirty --target-dir target/publish-check 2>&1 | tee target/publish-dry-run.log
	@if grep '^warning' target/publish-dry-run.log | grep -v 'aborting upload due to dry run'; then \
		echo "publish-check: cargo publish --dry-run warns (above)" >&2; exit 1; fi

# CITATION.cff against the Citation File Format schema (cffconvert, in its own venv: it pins
# old versions of its dependencies).
CFF_VENV := target/cff-venv
citation-check:
	test -x $(CFF_VENV)/bin/cffconvert || { $(PYTHON) -m venv $(CFF_VENV) && \
		$(CFF_VENV)/bin/pip install --quiet --disable-pip-version-check 'cffconvert==2.0.0'; }
	$(CFF_VENV)/bin/cffconvert --validate -i CITATION.cff

# The equal-effort study (issue 21; not in `make test`: about 20 min on the 2-core machine):
# every controller and every ablation variant tuned with the same budget (200 trials, seed 1),
# evaluated on the same cases; writes results/equal_effort/ (table.md, history_*.csv,
# history.png, tuned/*.json). `make tuned-gains` then regenerates
# crates/slidercrank-control/src/tuned_gains.rs from those tunings.
.PHONY: equal-effort tuned-gains
EQUAL_EFFORT_OUT ?= results/equal_effort
equal-effort: $(EXT)
	$(VPY) -m slidercrank.equal_effort --out $(EQUAL_EFFORT_OUT)

tuned-gains:
	$(VPY) -m slidercrank.equal_effort --out $(EQUAL_EFFORT_OUT) \
		--write-rust crates/slidercrank-control/src/tuned_gains.rs
