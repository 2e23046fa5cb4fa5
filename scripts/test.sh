#!/usr/bin/env bash
# Every test: the Rust workspace (`cargo test --workspace`), then the Python package's tests
# (scripts/test_python.sh: pytest in a virtualenv it creates). Needs only Rust 1.95 and
# Python >= 3.9 with the venv module.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

echo "== Rust tests"
cargo test --workspace
scripts/test_python.sh
