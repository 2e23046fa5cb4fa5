#!/usr/bin/env bash
# Every test: the Rust workspace (`cargo test --workspace`), then the Python package's tests
# (scripts/test_python.sh: pytest in a virtualenv it creates). Needs only Rust 1.95 and
# Python >= 3.9 with the venv module.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

echo "== Rust tests"
cargo test --workspace
# JPEG-LS DICOM is opt-in (CharLS is C++, built by cmake): tested where cmake and g++ are.
if command -v cmake >/dev/null 2>&1 && command -v g++ >/dev/null 2>&1; then
    cargo test -p ffp-io --features dicom-jpegls
else
    echo "== JPEG-LS DICOM tests skipped: they need cmake and g++ (apt-get install cmake g++)"
fi
scripts/test_python.sh
