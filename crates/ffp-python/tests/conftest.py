"""Shared fixtures: the ``ffp`` command line to compare against, and small volumes."""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
from typing import Any, Dict, List

import numpy as np
import pytest

import ffp

REPO = pathlib.Path(__file__).resolve().parents[3]
FIXTURES = REPO / "tests" / "data" / "fixtures"


def _cli() -> pathlib.Path:
    env = os.environ.get("FFP_BIN")
    candidates = [pathlib.Path(env)] if env else []
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    candidates += [target / "debug" / "ffp", target / "release" / "ffp"]
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return c
    raise RuntimeError(
        "the ffp command line is needed to compare against: build it with "
        "`cargo build --profile test -p ffp` or set FFP_BIN"
    )


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    return _cli()


def run_cli(cli: pathlib.Path, *args: Any) -> Dict[str, Any]:
    """Runs ``ffp ARGS --json`` and returns its JSON object."""
    out = subprocess.run(
        [str(cli), *map(str, args), "--json"], capture_output=True, text=True, check=False
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope="session")
def shepp() -> ffp.Volume:
    return ffp.read("phantom:shepp-logan:40")


@pytest.fixture(scope="session")
def manifest() -> Dict[str, Any]:
    """manifest.json, with the exact entries of dicom_manifest.json (scripts/make_dicom_fixtures.py)
    added; those replace entries of the same name (dicom_gap, which the reader now resamples).
    Entries with a tolerance (lossy codecs, resampling) or an expected error are left to ffp-io's
    tests/fixtures.rs."""
    entries = json.loads((FIXTURES / "manifest.json").read_text())
    dicom = json.loads((FIXTURES / "dicom_manifest.json").read_text())
    for name, want in dicom.items():
        if want["values_tol"] == 0 and want["expect_error"] is None:
            entries[name] = want
    return entries


def rel_l2(a: np.ndarray, b: np.ndarray) -> float:
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def turntable(frames: int, start: List[float] = [0.0, 0.0, 0.0], axis: int = 2) -> List[List[float]]:
    """The rotations of ``ffp cine --frames K --axis A --rot START``."""
    step = 360.0 / frames
    out = []
    for k in range(frames):
        a = list(start)
        a[axis - 1] += step * k
        out.append(a)
    return out
