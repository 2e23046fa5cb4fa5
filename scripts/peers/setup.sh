#!/usr/bin/env bash
# Sets up the Python environment of the outside peers (RTK, VTK, FINUFFT, scipy) for
# scripts/peers/run_peers.py. The venv is never committed: /work/venv when that folder exists or
# FFP_VENV names another, else ./.venv in the repository.
# Usage: scripts/peers/setup.sh   (then: $VENV/bin/python scripts/peers/run_peers.py --help)
set -euo pipefail
if [[ -n "${FFP_VENV:-}" ]]; then
  venv="$FFP_VENV"
elif [[ -d /work/venv ]]; then
  venv=/work/venv
else
  venv="$(git rev-parse --show-toplevel 2>/dev/null || pwd)/.venv"
fi
if [[ ! -x "$venv/bin/python" ]]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --upgrade pip >/dev/null
"$venv/bin/python" -m pip install numpy scipy nibabel finufft vtk itk-rtk
# The first `import itk` compiles its lazy module cache (about 13 s): do it once here, not in a timing.
"$venv/bin/python" -c "import itk, numpy, scipy, nibabel, finufft, vtk; print('peers ready:', itk.Version.GetITKVersion())"
echo "venv: $venv"
