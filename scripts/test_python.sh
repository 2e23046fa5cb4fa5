#!/usr/bin/env bash
# The Python package's tests (pytest) in a local virtualenv that this script creates (.venv, or
# $FFP_VENV) and fills with the package (built by maturin from crates/ffp-python) and its test
# dependencies (pytest, pytest-qt, dask, distributed, napari with PyQt6). The second half of
# scripts/test.sh. napari's canvas needs OpenGL: with no DISPLAY, an Xvfb server is started for
# the napari tests if Xvfb is installed (otherwise they are skipped, and fail under
# FFP_REQUIRE_NAPARI=1, as in CI).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

# The command line the Python tests compare against, bit for bit (already built by `cargo test`).
cargo build --profile test -p ffp
target_dir="${CARGO_TARGET_DIR:-target}"
export FFP_BIN="$PWD/$target_dir/debug/ffp"
case "$target_dir" in /*) FFP_BIN="$target_dir/debug/ffp" ;; esac

echo "== Python package (crates/ffp-python) into a virtualenv"
venv="${FFP_VENV:-.venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
py="$(cd "$venv" && pwd)/bin/python"
"$py" -m pip install -q --upgrade pip
"$py" -m pip install -q "./crates/ffp-python[test]"

echo "== Python tests"
export QT_QPA_PLATFORM=offscreen
xvfb_pid=""
if [ -z "${DISPLAY:-}" ] && command -v Xvfb >/dev/null 2>&1; then
    display=":$(( 90 + RANDOM % 9 ))"
    Xvfb "$display" -screen 0 1280x1024x24 -nolisten tcp >/dev/null 2>&1 &
    xvfb_pid=$!
    trap '[ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true' EXIT
    export DISPLAY="$display"
    sleep 1
fi
# Run from the tests' folder so that `import ffp` is the installed package, not the source tree.
(cd crates/ffp-python/tests && "$py" -m pytest -q -p no:cacheprovider -rs .)
