"""ffp: fast views of 3D medical and microscopy volumes.

Fourier projection (the projection-slice theorem with gridding: ``tol`` is the relative L2 error
allowed against the exact answer), ray casting (``sum``, ``mip``, ``minip``, ``mean``, thick
slabs) and MPR, on NumPy arrays, from the same Rust engine as the ``ffp`` command line::

    import numpy as np, ffp
    vol = ffp.Volume(np.random.rand(64, 64, 64), spacing=(1.0, 1.0, 2.0))
    img = ffp.render(vol, "ffp", rot=(30, 20, 10), tol=1e-3)      # (M2, M1) float32
    r = ffp.Renderer(vol, "mip")                                    # prepares once
    stack = r.render_many([(0, a, 0) for a in range(0, 360, 10)])   # (K, M2, M1)
    r.last_report                                                   # the CLI's --json keys

Geometry, units and image layout are those of the command line (docs/CONVENTIONS.md): the array
is ``array[i1, i2, i3]`` (nibabel's order), spacing in mm, ``rot`` the angles
``(alpha, beta, gamma)`` in degrees of ``R = R1(alpha) R2(beta) R3(gamma)`` or a 3x3 rotation
matrix whose rows are the image's u axis, v axis and the viewing direction; images have ``M2``
rows of ``M1`` pixels, ``size=(M1, M2)``, ``pixel=(p1, p2)`` mm (or one number).

Errors: ``ValueError`` for bad arguments, ``OSError`` for files, ``MemoryError`` when a volume,
spectrum or image would exceed the memory budget (the message names the bytes),
``KeyboardInterrupt`` when Ctrl-C cancels a long call.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from ._ffp import Renderer, Volume, __version__, lattice, read

__all__ = ["Volume", "Renderer", "read", "render", "lattice", "METHODS", "__version__"]

#: The rendering methods, as the command line's ``--method`` names them.
METHODS = ("ffp", "sum", "mip", "minip", "mean", "mpr")

Rotation = Union[Sequence[float], Sequence[Sequence[float]], np.ndarray]


def render(
    volume: Volume,
    method: str = "ffp",
    rot: Rotation = (0.0, 0.0, 0.0),
    *,
    size: Optional[Union[int, Tuple[int, int]]] = None,
    pixel: Optional[Union[float, Tuple[float, float]]] = None,
    depth: float = 0.0,
    **options: Any,
) -> np.ndarray:
    """Renders one view of ``volume``: a float32 array of shape ``(M2, M1)``.

    The same image, bit for bit, as ``ffp render ... -o image.npy`` with the same options.
    ``options`` are those of :class:`Renderer` (``tol``, ``kernel``, ``oversample``,
    ``threshold``, ``background``, ``hu``, ``interp``, ``slab``, ``slab_mode``, ...). To render
    several views, make a :class:`Renderer` once instead: it keeps the spectrum.
    """
    return Renderer(volume, method, **options).render(rot, size=size, pixel=pixel, depth=depth)
