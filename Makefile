# `make test` runs every test, Rust (unit, property and the end-to-end suite in tests/)
# and Python, and installs what the tests need, idempotently, on a fresh machine: the
# Vulkan driver through apt, and the Python packages into the project's .venv.

SHELL := /bin/bash
CARGO ?= cargo
# The Vulkan test path runs on lavapipe; GL (llvmpipe) needs nothing installed.
APT_PACKAGES := libvulkan1 mesa-vulkan-drivers

.PHONY: test deps rust-test py-deps py-test lint bench bench-py bench-pybullet release fuzz fuzz-corpus soak

test: deps rust-test py-test

deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ]; then \
	    echo "installing$$missing"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing) >/dev/null \
	      || echo "warning: could not install$$missing; Vulkan tests will be skipped"; \
	  else echo "warning:$$missing missing and cannot install; Vulkan tests will be skipped"; fi; \
	fi

# Vulkan is required by the tests whenever lavapipe is installed.
rust-test:
	$(CARGO) build --release -p marta-cli
	@if dpkg -s mesa-vulkan-drivers >/dev/null 2>&1; then export MARTA_REQUIRE_VULKAN=1; fi; \
	if cargo nextest --version >/dev/null 2>&1; then \
	  $(CARGO) nextest run --workspace --exclude marta-py --release --no-fail-fast; \
	else \
	  $(CARGO) test --workspace --exclude marta-py --release --no-fail-fast; \
	fi; rc=$$?; \
	if [ $$rc = 0 ]; then rm -rf "$${TMPDIR:-/tmp}/marta-tests"; fi; exit $$rc

VENV := $(CURDIR)/.venv
PYTHON := $(VENV)/bin/python
WHEELS := $(CURDIR)/target/wheels

# The project's virtualenv, never the system Python.
py-deps:
	@test -x $(PYTHON) || python3 -m venv $(VENV)
	@$(PYTHON) -c "import numpy, pytest, maturin, mcap, mcap_protobuf, rerun, pandas, matplotlib, gymnasium, ray" 2>/dev/null || \
	  $(PYTHON) -m pip install -q numpy pytest maturin "mcap>=1.6" "mcap-protobuf-support>=0.6" "rerun-sdk>=0.41" "pandas>=2" "matplotlib>=3.8" "gymnasium>=1.0" "ray>=2.40"

# Builds the wheel with maturin, installs it into .venv, and runs pytest from outside
# the tree.
py-test: py-deps
	rm -rf $(WHEELS)
	cd crates/py && $(VENV)/bin/maturin build --release -o $(WHEELS)
	$(PYTHON) -m pip install -q --force-reinstall --no-deps $(WHEELS)/marta-*.whl
	cd /tmp && $(PYTHON) -m pytest -q $(CURDIR)/crates/py/tests

# cargo hakari verify: crates/hack still holds every build's features (cargo install
# cargo-hakari; after a dependency change, cargo hakari generate).
lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings
	@if cargo hakari --version >/dev/null 2>&1; then $(CARGO) hakari verify; \
	else echo "cargo-hakari is not installed; skipping cargo hakari verify"; fi

bench:
	$(CARGO) run --release -- bench

# Env.step against the Rust lockstep loop (needs the wheel in .venv: make py-test).
# marta across processes against PyBullet at 64², side by side (installs pybullet
# into .venv on first use; not part of `make test`).
bench-pybullet: py-deps
	$(CARGO) build --release -p marta-cli
	@$(PYTHON) -c "import pybullet" 2>/dev/null || $(PYTHON) -m pip install -q "pybullet>=3.2"
	$(PYTHON) $(CURDIR)/crates/py/benches/vs_pybullet.py 3 10 2000

bench-py:
	cd /tmp && $(PYTHON) $(CURDIR)/crates/py/benches/env_step.py 5 20

release:
	$(CARGO) build --release

# Coverage-guided fuzzing of every loader (cargo fuzz, nightly), FUZZ_SECONDS per
# target; new inputs that reach new code are kept in fuzz/corpus/<target>, findings
# in fuzz/artifacts/<target>. `make test` replays the corpus on stable.
FUZZ_SECONDS ?= 600
FUZZ_TARGETS := config memory message mcap metrics
fuzz:
	@rustup toolchain list 2>/dev/null | grep -q nightly || { echo "make fuzz needs a nightly toolchain: rustup toolchain install nightly"; exit 2; }
	@cargo +nightly fuzz --version >/dev/null 2>&1 || cargo +nightly install -q cargo-fuzz --locked
	@mkdir -p fuzz/logs
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p fuzz/corpus/$$t fuzz/artifacts/$$t; \
	  echo "fuzzing $$t for $(FUZZ_SECONDS) s"; \
	  (cd fuzz && cargo +nightly fuzz run -O $$t corpus/$$t -- -max_total_time=$(FUZZ_SECONDS) \
	    -artifact_prefix=artifacts/$$t/ -print_final_stats=1) > fuzz/logs/$$t.log 2>&1; rc=$$?; \
	  grep -E "^stat::number_of_executed_units|^Done|SUMMARY" fuzz/logs/$$t.log; \
	  [ $$rc = 0 ] || { echo "$$t: a finding, see fuzz/logs/$$t.log and fuzz/artifacts/$$t"; exit 1; }; \
	done

# Rewrites the real-file seeds of fuzz/corpus (configs, a short run's files, messages).
fuzz-corpus:
	$(CARGO) build --release -p marta-cli
	$(CARGO) test --release -p marta-e2e --test reliability -- --ignored --exact fuzz_corpus::write_the_seed_corpus

# The soak test (not part of `make test`): SOAK_SECONDS of back-to-back runs with
# random kill -9s, Ctrl-Cs and resumes, and parallel runs; see docs/reliability.md.
SOAK_SECONDS ?= 1800
soak:
	$(CARGO) build --release -p marta-cli
	SOAK_SECONDS=$(SOAK_SECONDS) $(CARGO) test --release -p marta-e2e --test reliability -- --ignored --exact soak::soak --nocapture
