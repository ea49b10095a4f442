#!/usr/bin/env bash
# The one gate, locally and in CI (STYLE.md §14): formatting, lints, every test,
# the docs and the benchmarks' build. Installs what the tests need first.
set -euo pipefail
cd "$(dirname "$0")/.."

# Python packages the tests use as independent oracles and peers.
python3 -m pip install --quiet --disable-pip-version-check -r scripts/requirements-test.txt

cargo fmt --all -- --check
# Modules of a crate never import each other in a circle (issue 11).
python3 scripts/module_cycles.py
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
cargo bench --workspace --no-run
