#!/usr/bin/env python3
"""Writes one small anatomy stored five ways, with independent tools (nibabel, pynrrd), and the
anatomical views CONVENTIONS.md defines, computed here from the RAS array by the convention's
formulas alone, for ffp's test `app/tests/anatomical_views.rs`.

Run once, commit the output (a few KB):

    /work/venv/bin/pip install numpy nibabel pynrrd
    /work/venv/bin/python scripts/make_orientation_fixtures.py

The anatomy is `A[x, y, z]` in RAS+ order (x to the patient's right, y anterior, z superior),
6 x 4 x 8 voxels (even sizes: reversing an axis moves its centre voxel, which ffp must undo) of
spacing 1.0 x 1.5 x 2.0 mm, values `1 + x + 10 y + 100 z` so that any mirror or axis swap shows.
Its files:

- `ras.nii.gz`  stored as is;
- `lps.nii.gz`  x and y reversed (DICOM's order), a proper affine;
- `las.nii.gz`  x reversed only: a negative-determinant affine, no rotation shows it as RAS;
- `pir.nii.gz`  a sagittal acquisition: array axes posterior, inferior, right (axes exchanged);
- `lps.nrrd`    LPS storage in an LPS `space` (pynrrd), as ITK writes it;
- `oblique.nii.gz` RAS turned 20 degrees about the superior axis (letters of two sides).

`orientation_manifest.json` lists each file with its storage code (nibabel's `aff2axcodes`)
and, for the views below on a lattice of `--size 8x10 --pixel P1xP2` (pixels on voxel centres),
the ray-cast `sum` image expected from the RAS array (rows M2, columns M1, CONVENTIONS.md's pixel
positions `s = (index - floor(M/2)) p`): the sum along the rays of the voxels times the spacing
along them, which is the integral of the trilinear interpolant along a ray through voxel centres.
"""

import json
import pathlib

import nibabel as nib
import nrrd
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "fixtures" / "orientation"

SHAPE = (6, 4, 8)
SPACING = np.array([1.0, 1.5, 2.0])
ORIGIN = np.array([-10.0, 20.0, -30.0])

# r1 (image right), r2 (image down), r3 (rays) in RAS+, as CONVENTIONS.md states them.
VIEWS = {
    "anterior": ((-1, 0, 0), (0, 0, -1), (0, -1, 0)),
    "posterior": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "left": ((0, -1, 0), (0, 0, -1), (1, 0, 0)),
    "right": ((0, 1, 0), (0, 0, -1), (-1, 0, 0)),
    "superior": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),
    "inferior": ((-1, 0, 0), (0, -1, 0), (0, 0, 1)),
}
SIZE = (8, 10)


def anatomy():
    x, y, z = np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij")
    return (1 + x + 10 * y + 100 * z).astype(np.float32)


def stored(a, affine, codes):
    """The RAS array and affine stored in the axis codes `codes`, by nibabel's orientation tools."""
    start = nib.orientations.io_orientation(affine)
    want = nib.orientations.axcodes2ornt(codes)
    t = nib.orientations.ornt_transform(start, want)
    data = nib.orientations.apply_orientation(a, t)
    aff = affine @ nib.orientations.inv_ornt_aff(t, a.shape)
    assert nib.aff2axcodes(aff) == tuple(codes), (nib.aff2axcodes(aff), codes)
    return np.ascontiguousarray(data), aff


def expected_sum(a, view):
    """The anterior (...) sum of the RAS array on the 8 x 10 lattice, by the convention alone."""
    r1, r2, r3 = (np.array(r, dtype=float) for r in VIEWS[view])
    # Pixel spacing: the voxel spacing along the image axes, so pixels sit on voxel centres.
    p1 = float(np.abs(r1) @ SPACING)
    p2 = float(np.abs(r2) @ SPACING)
    ray_axis = int(np.argmax(np.abs(r3)))
    m1, m2 = SIZE
    centre = np.array([n // 2 for n in SHAPE])
    img = np.zeros((m2, m1), dtype=np.float64)
    for v in range(m2):
        for u in range(m1):
            s1, s2 = (u - m1 // 2) * p1, (v - m2 // 2) * p2
            x = s1 * r1 + s2 * r2  # absolute mm of the ray's point at depth 0
            i = centre + x / SPACING
            idx = [int(round(k)) for k in i]
            assert np.allclose(i, idx)
            total = 0.0
            for j in range(SHAPE[ray_axis]):
                idx[ray_axis] = j
                if all(0 <= idx[k] < SHAPE[k] for k in range(3)):
                    total += float(a[tuple(idx)])
            img[v, u] = total * SPACING[ray_axis]
    return img, (p1, p2)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    a = anatomy()
    affine = np.diag([*SPACING, 1.0])
    affine[:3, 3] = ORIGIN
    entries = []
    for name, codes in [
        ("ras.nii.gz", "RAS"),
        ("lps.nii.gz", "LPS"),
        ("las.nii.gz", "LAS"),
        ("pir.nii.gz", "PIR"),
    ]:
        data, aff = stored(a, affine, codes)
        img = nib.Nifti1Image(data, aff)
        img.set_sform(aff, code=1)
        img.set_qform(aff, code=1)
        nib.save(img, str(OUT / name))
        entries.append({"file": name, "storage": codes, "dims": list(data.shape)})
    # NRRD in LPS space: the LPS array, its directions and origin in LPS (x and y negated).
    data, aff = stored(a, affine, "LPS")
    to_lps = np.diag([-1.0, -1.0, 1.0, 1.0])
    lps_aff = to_lps @ aff
    header = {
        "space": "left-posterior-superior",
        "space directions": lps_aff[:3, :3].T,
        "space origin": lps_aff[:3, 3],
        "encoding": "raw",
    }
    nrrd.write(str(OUT / "lps.nrrd"), data, header, index_order="F")
    entries.append({"file": "lps.nrrd", "storage": "LPS", "dims": list(data.shape)})
    # RAS turned 20 degrees about z (superior): letters name two sides.
    t = np.deg2rad(20.0)
    rot = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    oblique = affine.copy()
    oblique[:3, :3] = rot @ affine[:3, :3]
    img = nib.Nifti1Image(a, oblique)
    img.set_sform(oblique, code=1)
    img.set_qform(oblique, code=1)
    nib.save(img, str(OUT / "oblique.nii.gz"))
    views = {}
    for view in VIEWS:
        img, pixel = expected_sum(a, view)
        views[view] = {
            "pixel": list(pixel),
            "sum": img.astype(np.float32).ravel().tolist(),
        }
    manifest = {
        "size": list(SIZE),
        "files": entries,
        "oblique": {"file": "oblique.nii.gz", "storage": "".join(nib.aff2axcodes(oblique))},
        "views": views,
    }
    (OUT / "orientation_manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"wrote {len(entries) + 1} files and {len(views)} views to {OUT}")


if __name__ == "__main__":
    main()
