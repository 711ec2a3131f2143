# `make test` runs every test (Rust, and Python once crates/py has tests) and installs
# what the tests need, idempotently, on a fresh machine.

SHELL := /bin/bash
CARGO ?= cargo
# The Vulkan test path runs on lavapipe; GL (llvmpipe) needs nothing installed.
APT_PACKAGES := libvulkan1 mesa-vulkan-drivers

.PHONY: test deps rust-test py-deps py-test lint bench release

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
	@if dpkg -s mesa-vulkan-drivers >/dev/null 2>&1; then export MARTA_REQUIRE_VULKAN=1; fi; \
	if cargo nextest --version >/dev/null 2>&1; then \
	  $(CARGO) nextest run --workspace --exclude marta-py --release --no-fail-fast; \
	else \
	  $(CARGO) test --workspace --exclude marta-py --release --no-fail-fast; \
	fi

PYTHON ?= python3
WHEELS := $(CURDIR)/target/wheels

py-deps:
	@$(PYTHON) -c "import numpy, pytest" 2>/dev/null || $(PYTHON) -m pip install -q numpy pytest
	@command -v maturin >/dev/null || $(PYTHON) -m pip install -q maturin

# Builds the wheel with maturin, installs it, and runs pytest from outside the tree.
py-test: py-deps
	rm -rf $(WHEELS)
	cd crates/py && maturin build --release -o $(WHEELS)
	$(PYTHON) -m pip install -q --force-reinstall --no-deps $(WHEELS)/marta-*.whl
	cd /tmp && $(PYTHON) -m pytest -q $(CURDIR)/crates/py/tests

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --release -- -D warnings

bench:
	$(CARGO) run --release -- bench

release:
	$(CARGO) build --release
