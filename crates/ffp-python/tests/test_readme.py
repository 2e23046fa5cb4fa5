"""The README's Python example runs as written (as the Rust one runs as a doctest)."""

from __future__ import annotations

import re

import numpy as np

from conftest import REPO


def test_the_readmes_python_example_runs():
    text = (REPO / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has a Python example"
    scope: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), scope)
    assert scope["img"].dtype == np.float32 and scope["img"].ndim == 2
    assert scope["stack"].shape[0] == 36
    assert scope["mip"].shape == scope["stack"].shape[1:]
    assert set(scope["r"].last_report) >= {"method", "size", "pixel_mm", "view_ms_each"}
