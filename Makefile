# polarplane: two commands on a fresh machine with Python 3, Rust and the build tools.
#   make demo   creates .venv, builds the package (release Rust core), runs the demo into out/
#   make test   builds, then runs cargo test, pytest and the linters
# Other targets: build, bench, lint, fmt, clean.

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)

RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml Cargo.lock

.PHONY: demo test build bench lint fmt clean

# The virtual environment with the runtime and development dependencies.
$(VENV)/.deps: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	@echo "installing the dependencies and compiling the Rust core once (a few minutes, quiet)"
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

# The compiled module, rebuilt (incrementally) whenever a Rust source changes.
$(VENV)/.built: $(VENV)/.deps $(RUST_SOURCES)
	$(VENV)/bin/maturin develop --release --quiet --skip-install 2>&1 | grep -v '^📦\|^🔗\|^🐍\|^🛠' || true
	$(PY) -c "import polarplane._core"
	touch $@

build: $(VENV)/.built

demo: build
	$(VENV)/bin/polarplane demo --out out

lint: build
	cargo fmt --all -- --check
	cargo clippy --workspace --all-targets --quiet -- -D warnings
	$(VENV)/bin/ruff check python tests bench
	$(VENV)/bin/ruff format --check python tests bench
	$(PY) -m mypy python/polarplane
	$(PY) -m mypy.stubtest polarplane._core --allowlist .stubtest-allowlist

test: lint
	cargo test -p polarplane-core --quiet
	$(PY) -m pytest

bench: build
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	$(PY) bench/run_all.py

fmt:
	cargo fmt --all
	$(VENV)/bin/ruff format python tests bench
	$(VENV)/bin/ruff check --fix python tests bench

clean:
	rm -rf $(VENV) target out
