"""Type stubs of ffp's native module (crates/ffp-python/src/lib.rs)."""

from os import PathLike
from typing import Any, Dict, Iterable, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

# Angles (alpha, beta, gamma) in degrees, a 3x3 matrix (rows r1, r2, r3), or an anatomical view:
# "anterior", "posterior", "left", "right", "superior", "inferior" (CONVENTIONS.md).
_Rotation = Union[str, Sequence[float], Sequence[Sequence[float]], np.ndarray]
_Pair = Union[float, Tuple[float, float]]
_Size = Union[int, Tuple[int, int]]
_Bytes = Union[int, str]

class Volume:
    """A 3D volume ``array[i1, i2, i3]`` (nibabel's order) with voxel ``spacing`` in mm.

    A float32 Fortran-ordered aligned array is used without a copy; any other real array is
    converted once (``numpy.require(array, float32, ["F", "A"])``). NaN marks missing voxels;
    infinite values and complex arrays are refused.
    """

    def __init__(self, array: npt.ArrayLike, spacing: Optional[Union[float, Sequence[float]]] = None) -> None: ...
    @property
    def array(self) -> npt.NDArray[np.float32]:
        """The samples, float32, Fortran order, shape ``(n1, n2, n3)``."""
    @property
    def spacing(self) -> Tuple[float, float, float]:
        """Voxel spacing ``(d1, d2, d3)`` in mm."""
    @property
    def shape(self) -> Tuple[int, int, int]:
        """``(n1, n2, n3)``."""
    @property
    def info(self) -> Dict[str, Any]:
        """``format``, ``source``, ``dtype``; for files also ``orientation`` (the RAS+ affine,
        or None), ``storage`` (its axis code as stored: ``RAS``, ``LPS``, ...; or None),
        ``notes``, ``range``, ``nan_count``, ``load_ms``."""

def read(
    path: Union[str, "PathLike[str]"],
    *,
    raw_dims: Optional[Tuple[int, int, int]] = None,
    raw_type: Optional[str] = None,
    raw_spacing: Optional[Union[float, Sequence[float]]] = None,
    raw_endian: str = "little",
    raw_header_bytes: int = 0,
    series: Optional[str] = None,
    channel: Optional[int] = None,
    time: Optional[int] = None,
    level: Optional[int] = None,
    allow_outside_data: bool = False,
    memory_limit: Optional[_Bytes] = None,
    ras: bool = False,
) -> Volume:
    """Reads NIfTI, NRRD, MetaImage, TIFF stacks (multi-page, BigTIFF, ImageJ hyperstacks,
    OME-TIFF, a folder of numbered TIFF slices), raw, a DICOM folder, an OME-Zarr store (NGFF
    0.4 on Zarr v2, 0.5 on Zarr v3), or ``phantom:NAME[:SIZE[:SPACING]]``.

    ``series`` picks a DICOM series (SeriesInstanceUID), an OME-TIFF image (index, ID or
    Name) or an OME-Zarr multiscales image (index or name); ``channel`` and ``time`` pick one
    channel and time point of a multi-channel or time-lapse file (default 0; ``info["notes"]``
    says how many there are); ``level`` a resolution level of an OME-Zarr pyramid, 0 the finest
    (default: the finest that fits ``memory_limit``; the notes say which).

    ``ras=True`` puts a patient scan in its closest RAS+ order (axes reversed or exchanged, no
    resampling; ``info["notes"]`` says what was done), so that anatomical views
    (``rot="anterior"``) give the same picture however the file stores the anatomy; they are
    refused on a volume read otherwise from a non-RAS file. A volume without orientation takes
    its array axes as RAS+.

    The returned volume's array is read-only. Raises ``OSError`` for unreadable or malformed
    files, ``MemoryError`` when the volume exceeds ``memory_limit`` (default: what the system
    has), ``ValueError`` for bad options.
    """

class Renderer:
    """Prepares once for a volume and method, then renders any view.

    ``method``: ``ffp`` (Fourier projection at ``tol``), ``sum``, ``mip``, ``minip``, ``mean``
    (ray casting), ``mpr`` (a slice at ``depth``; a thick slab with ``slab`` mm and
    ``slab_mode``). Options that do not apply to the method raise ``ValueError``. ``threads``
    renders on a pool of that many threads; ``memory_limit`` caps every allocation.
    ``depth_cue`` (``ffp``, ``sum``; 0 to 1) weighs points nearest the viewer 1 and the farthest
    ``1 - depth_cue``; ``light`` (a direction in view coordinates, the way the light travels) and
    ``shade`` (mm) shade an ``ffp`` or ``sum`` view (see CONVENTIONS.md). ``hu`` maps
    Hounsfield units to attenuation for ``ffp``, ``sum`` and ``mean``: ``None`` (default) does
    it for a volume ``read`` judged a CT (``info["ct"]``), ``True`` always, ``False`` never;
    ``last_report["hu"]`` says what was done and why.
    """

    def __init__(
        self,
        volume: Volume,
        method: str = "ffp",
        *,
        tol: Optional[float] = None,
        kernel: Optional[str] = None,
        width: Optional[int] = None,
        oversample: Optional[float] = None,
        no_deapodize: bool = False,
        no_crop: bool = False,
        threshold: Optional[float] = None,
        background: Optional[float] = None,
        hu: Optional[bool] = None,
        memory: Optional[_Bytes] = None,
        interp: str = "linear",
        slab: Optional[float] = None,
        slab_mode: str = "mip",
        ray_step: Optional[float] = None,
        band_limit: bool = False,
        no_skip: bool = False,
        depth_cue: Optional[float] = None,
        light: Optional[Tuple[float, float, float]] = None,
        shade: Optional[float] = None,
        threads: Optional[int] = None,
        memory_limit: Optional[_Bytes] = None,
    ) -> None: ...
    def render(
        self,
        rot: Optional[_Rotation] = None,
        *,
        size: Optional[_Size] = None,
        pixel: Optional[_Pair] = None,
        depth: float = 0.0,
    ) -> npt.NDArray[np.float32]:
        """One view, shape ``(M2, M1)``: ``ffp render -o x.npy`` bit for bit."""
    def render_many(
        self,
        rots: Iterable[_Rotation],
        *,
        size: Optional[_Size] = None,
        pixel: Optional[_Pair] = None,
        depth: float = 0.0,
    ) -> npt.NDArray[np.float32]:
        """Views on one lattice, shape ``(K, M2, M1)``: ``ffp cine -o x.npy`` bit for bit."""
    @property
    def last_report(self) -> Optional[Dict[str, Any]]:
        """The last render's account, with the keys of the command line's ``--json``."""
    @property
    def prepare_report(self) -> Dict[str, Any]:
        """``method``, ``prepare_ms`` and ``prepare`` (the spectrum's kernel, crop, bytes...)."""
    @property
    def method(self) -> str: ...
    @property
    def volume(self) -> Volume: ...

def lattice(
    volume: Volume,
    rots: Iterable[_Rotation],
    *,
    size: Optional[_Size] = None,
    pixel: Optional[_Pair] = None,
) -> Tuple[Tuple[int, int], Tuple[float, float]]:
    """``((M1, M2), (p1, p2))``: the lattice ``render_many`` uses for these rotations."""
