#!/usr/bin/env python3
"""Writes the TIFF fixtures of ffp-io with tifffile (an independent writer: Christoph Gohlke's,
the one microscopy pipelines use), and the broken TIFFs of tests/data/bad.

Run once, commit the output (a few KB):

    python3 -m venv /work/venv && /work/venv/bin/pip install numpy tifffile imagecodecs
    /work/venv/bin/python scripts/make_tiff_fixtures.py

Each fixture holds v[i1, i2, i3] = i1 + 10 i2 + 100 i3 (i1 the column, i2 the row, i3 the page or
z-slice; plus 1000 per channel and 2000 per time point in the hyperstacks), so any axis mix-up
shows. `tests/data/fixtures/tiff_manifest.json` records, per case, the file, the read options, and
what tifffile says: dimensions, spacing in mm (from the ImageJ description or the OME-XML, as
tifffile parses them), the stored sample type and every voxel value (first index fastest); ffp-io's
test `fixtures.rs` compares against it.
"""

import json
import pathlib
import struct

import numpy as np
import tifffile

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "fixtures"
BAD = ROOT / "tests" / "data" / "bad"
DIMS = (5, 4, 3)  # (n1, n2, n3): columns, rows, slices
manifest = {}

# Lengths in mm per unit, for the spacing tifffile reports.
MM = {"mm": 1.0, "um": 1e-3, "µm": 1e-3, "micron": 1e-3, "nm": 1e-6, "cm": 10.0}


def ramp(dims=DIMS):
    """The ramp as a tifffile array: shape (n3, n2, n1), so page k, row j, column i."""
    n1, n2, n3 = dims
    k, j, i = np.meshgrid(np.arange(n3), np.arange(n2), np.arange(n1), indexing="ij")
    return (i + 10 * j + 100 * k).astype(np.float64)


def flat(zyx):
    """Values in ffp's order, first index fastest: a (z, y, x) array in C order is exactly that."""
    return [float(v) for v in np.asarray(zyx, dtype=np.float64).ravel(order="C")]


def record(key, file, dims, spacing, dtype, zyx, options=None, notes_contain=()):
    manifest[key] = {
        "file": file,
        "options": options or {},
        "dims": list(dims),
        "spacing": [float(s) for s in spacing],
        "dtype": dtype,
        "values": flat(zyx),
        "orientation": None,
        "notes_contain": list(notes_contain),
    }


def read_back(file):
    """What tifffile itself reads: the array of the first series."""
    with tifffile.TiffFile(OUT / file) as tif:
        return tif.series[0].asarray()


def plain_fixtures():
    types = {"u8": np.uint8, "i8": np.int8, "u16": np.uint16, "i16": np.int16,
             "u32": np.uint32, "i32": np.int32, "f32": np.float32, "f64": np.float64}
    for name, t in types.items():
        data = ramp()
        if t in (np.uint8, np.int8):
            data = data // 4  # 8 bits hold at most 255: keep the ramp small
        if np.issubdtype(t, np.signedinteger):
            data = data - 60
        f = f"tiff_{name}.tif"
        # No ImageJ or OME metadata, no resolution: the reader assumes 1 mm and says so.
        tifffile.imwrite(OUT / f, data.astype(t), photometric="minisblack", metadata=None)
        back = read_back(f)
        record(f, f, DIMS, (1, 1, 1), name, back, notes_contain=["no voxel size"])

    # Big-endian float64 in BigTIFF, deflate-compressed with the floating-point predictor.
    f = "tiff_bigtiff_be_f64.tif"
    tifffile.imwrite(OUT / f, ramp() / 4, bigtiff=True, byteorder=">", metadata=None,
                     compression="zlib", predictor=True, photometric="minisblack")
    with tifffile.TiffFile(OUT / f) as tif:
        assert tif.is_bigtiff and tif.byteorder == ">"
    record(f, f, DIMS, (1, 1, 1), "f64", read_back(f), notes_contain=["no voxel size"])

    # LZW with the horizontal predictor, int32, strips of one row.
    f = "tiff_lzw_i32.tif"
    tifffile.imwrite(OUT / f, (ramp() - 200).astype(np.int32), compression="lzw",
                     predictor=True, rowsperstrip=1, metadata=None, photometric="minisblack")
    record(f, f, DIMS, (1, 1, 1), "i32", read_back(f))

    # Tiled, uint16, a size that is not a multiple of the tile.
    dims = (20, 18, 2)
    f = "tiff_tiled_u16.tif"
    tifffile.imwrite(OUT / f, ramp(dims).astype(np.uint16), tile=(16, 16), metadata=None,
                     photometric="minisblack")
    record(f, f, dims, (1, 1, 1), "u16", read_back(f))

    # Half floats.
    f = "tiff_f16.tif"
    tifffile.imwrite(OUT / f, (ramp() / 8).astype(np.float16), metadata=None,
                     photometric="minisblack")
    record(f, f, DIMS, (1, 1, 1), "f16", read_back(f))

    # Resolution tags in centimetres (pixels per cm), no ImageJ description: the pixel size from
    # them, the unknown slice spacing taken equal to the smaller pixel side.
    f = "tiff_resolution_cm.tif"
    tifffile.imwrite(OUT / f, ramp().astype(np.uint16), resolution=(40.0, 20.0),
                     resolutionunit="CENTIMETER", metadata=None, photometric="minisblack")
    record(f, f, DIMS, (0.25, 0.5, 0.25), "u16", read_back(f), notes_contain=["slice spacing"])


def sample_fixtures():
    # RGB (three samples per pixel, interleaved): one channel is read.
    rgb = np.stack([ramp() // 4, ramp() // 4 + 1, ramp() // 4 + 2], axis=-1).astype(np.uint8)
    f = "tiff_rgb_u8.tif"
    tifffile.imwrite(OUT / f, rgb, photometric="rgb", metadata=None)
    back = read_back(f)
    assert back.shape == (3, 4, 5, 3)
    record(f, f, DIMS, (1, 1, 1), "u8", back[..., 0], notes_contain=["3 channels", "channel 0"])
    record(f + "#channel2", f, DIMS, (1, 1, 1), "u8", back[..., 2], options={"channel": 2})

    # Two samples stored as separate planes (PlanarConfiguration 2).
    two = np.stack([ramp(), ramp() + 1000]).astype(np.uint16)  # (samples, z, y, x)
    two = np.moveaxis(two, 0, 1)  # (z, samples, y, x)
    f = "tiff_planar_u16.tif"
    tifffile.imwrite(OUT / f, two, planarconfig="separate", photometric="minisblack",
                     metadata=None)
    back = read_back(f)
    assert back.shape == (3, 2, 4, 5), back.shape
    record(f + "#channel1", f, DIMS, (1, 1, 1), "u16", back[:, 1], options={"channel": 1})


def imagej_fixtures():
    # A hyperstack: 2 time points, 3 slices, 2 channels (ImageJ's TZCYX), 0.5 x 0.25 um pixels,
    # 2 um slices.
    t, z, c = 2, 3, 2
    stack = np.zeros((t, z, c, 4, 5), dtype=np.uint16)
    for ti in range(t):
        for ci in range(c):
            stack[ti, :, ci] = ramp() + 1000 * ci + 2000 * ti
    f = "tiff_imagej_hyperstack.tif"
    tifffile.imwrite(OUT / f, stack, imagej=True, resolution=(1 / 0.5, 1 / 0.25),
                     metadata={"axes": "TZCYX", "spacing": 2.0, "unit": "um"})
    with tifffile.TiffFile(OUT / f) as tif:
        ij = tif.imagej_metadata
        assert ij["channels"] == 2 and ij["slices"] == 3 and ij["frames"] == 2, ij
        back = tif.series[0].asarray()
        x_res = tif.pages[0].tags["XResolution"].value
    assert back.shape == (2, 3, 2, 4, 5)
    mm = MM[ij["unit"]]
    spacing = (x_res[1] / x_res[0] * mm, 0.25 * mm, ij["spacing"] * mm)
    record(f, f, DIMS, spacing, "u16", back[0, :, 0], notes_contain=["2 channels", "2 time points"])
    record(f + "#c1t1", f, DIMS, spacing, "u16", back[1, :, 1], options={"channel": 1, "time": 1})
    record(f + "#c1t0", f, DIMS, spacing, "u16", back[0, :, 1], options={"channel": 1})
    record(f + "#c0t1", f, DIMS, spacing, "u16", back[1, :, 0], options={"time": 1})

    # ImageJ writes a stack of more than 4 GB as one directory and the other images contiguous
    # after it; tifffile does the same when asked (imagej=True, contiguous): a plain z-stack in
    # millimetres (unit written by ImageJ as 'mm').
    f = "tiff_imagej_z_f32.tif"
    tifffile.imwrite(OUT / f, ramp().astype(np.float32), imagej=True, resolution=(2.0, 2.0),
                     metadata={"spacing": 1.5, "unit": "mm", "axes": "ZYX"})
    with tifffile.TiffFile(OUT / f) as tif:
        back = tif.series[0].asarray()
    record(f, f, DIMS, (0.5, 0.5, 1.5), "f32", back)
    # The same file as ImageJ writes it beyond 4 GB: the first directory's link to the next set
    # to 0, the other images found only from the description's images=3, contiguous.
    b = bytearray((OUT / f).read_bytes())
    first = struct.unpack_from("<I", b, 4)[0]
    struct.pack_into("<I", b, next_ifd_field(b, first), 0)
    f = "tiff_imagej_one_ifd.tif"
    (OUT / f).write_bytes(bytes(b))
    with tifffile.TiffFile(OUT / f) as tif:
        assert len(tif.pages) == 1
        back = tif.series[0].asarray()
    assert back.shape == (3, 4, 5), back.shape
    record(f, f, DIMS, (0.5, 0.5, 1.5), "f32", back, notes_contain=["contiguous"])


def ome_fixtures():
    # OME-TIFF: 2 channels, 3 slices, pixels 0.4 x 0.3 um, slices 1.5 um; zlib.
    c = 2
    stack = np.zeros((3, c, 4, 5), dtype=np.uint16)  # ZCYX
    for ci in range(c):
        stack[:, ci] = ramp() + 1000 * ci
    f = "tiff_ome_zcyx.ome.tif"
    tifffile.imwrite(OUT / f, stack, ome=True, compression="zlib", photometric="minisblack",
                     metadata={"axes": "ZCYX", "PhysicalSizeX": 0.4, "PhysicalSizeY": 0.3,
                               "PhysicalSizeZ": 1.5, "PhysicalSizeXUnit": "µm",
                               "PhysicalSizeYUnit": "µm", "PhysicalSizeZUnit": "µm"})
    with tifffile.TiffFile(OUT / f) as tif:
        assert tif.is_ome
        back = tif.series[0].asarray()
    assert back.shape == (3, 2, 4, 5), back.shape
    spacing = (0.4e-3, 0.3e-3, 1.5e-3)
    record(f, f, DIMS, spacing, "u16", back[:, 0], notes_contain=["OME-TIFF", "2 channels"])
    record(f + "#channel1", f, DIMS, spacing, "u16", back[:, 1], options={"channel": 1})

    # Time first, nanometres, BigTIFF, float32: DimensionOrder as tifffile writes it for TZYX.
    stack = np.stack([ramp(), ramp() + 2000]).astype(np.float32)  # TZYX
    f = "tiff_ome_tzyx_nm.ome.tif"
    tifffile.imwrite(OUT / f, stack, ome=True, bigtiff=True, photometric="minisblack",
                     metadata={"axes": "TZYX", "PhysicalSizeX": 250.0, "PhysicalSizeXUnit": "nm",
                               "PhysicalSizeY": 250.0, "PhysicalSizeYUnit": "nm",
                               "PhysicalSizeZ": 500.0, "PhysicalSizeZUnit": "nm"})
    with tifffile.TiffFile(OUT / f) as tif:
        back = tif.series[0].asarray()
    record(f + "#time1", f, DIMS, (250e-6, 250e-6, 500e-6), "f32", back[1], options={"time": 1})


def folder_fixtures():
    # A folder of numbered single-page TIFFs, numbered so that a plain string sort is wrong
    # (img_2 before img_10), with a stray non-TIFF file beside them.
    d = OUT / "tiff_folder"
    d.mkdir(exist_ok=True)
    for old in d.iterdir():
        old.unlink()
    data = ramp().astype(np.uint16)
    for k, number in enumerate([2, 9, 10]):
        tifffile.imwrite(d / f"img_{number}.tif", data[k], metadata=None,
                         photometric="minisblack")
    (d / "notes.txt").write_text("acquired with a light-sheet microscope\n")
    back = np.stack([tifffile.imread(d / f"img_{n}.tif") for n in (2, 9, 10)])
    record("tiff_folder", "tiff_folder", DIMS, (1, 1, 1), "u16", back,
           notes_contain=["3 files", "no voxel size"])


def bad_fixtures():
    """Broken TIFFs; their expected error kinds are listed in tests/data/bad/expected.txt."""
    good = (OUT / "tiff_u16.tif").read_bytes()
    # Cut in the middle of the pixel data (tifffile writes the pixels after the first IFD).
    (BAD / "tiff_truncated.tif").write_bytes(good[: len(good) // 2])
    # A first IFD offset beyond the end of the file.
    (BAD / "tiff_bad_ifd_offset.tif").write_bytes(good[:4] + struct.pack("<I", 1 << 30) + good[8:])
    # Pages of different sizes.
    with tifffile.TiffWriter(BAD / "tiff_mixed_sizes.tif") as w:
        w.write(np.zeros((4, 5), np.uint16), metadata=None, photometric="minisblack")
        w.write(np.zeros((5, 5), np.uint16), metadata=None, photometric="minisblack")
    # Pages of different sample types.
    with tifffile.TiffWriter(BAD / "tiff_mixed_types.tif") as w:
        w.write(np.zeros((4, 5), np.uint16), metadata=None, photometric="minisblack")
        w.write(np.zeros((4, 5), np.float32), metadata=None, photometric="minisblack")
    # A huge declared width and height (3 pages of 65535 x 65535, 24 GiB as f32) in a file of a
    # few hundred bytes: refused from the header, before anything is allocated.
    huge = bytearray(good)
    for tag in (256, 257, 278):  # width, height, rows per strip (one strip, consistent)
        patch_tag(huge, tag, 65535)
    (BAD / "tiff_huge_dims.tif").write_bytes(bytes(huge))
    # An ImageJ description that declares more images than the file holds.
    tifffile.imwrite(BAD / "tiff_imagej_short.tif", ramp().astype(np.uint16), imagej=True,
                     metadata={"axes": "ZYX"})
    b = (BAD / "tiff_imagej_short.tif").read_bytes().replace(b"images=3", b"images=9")
    (BAD / "tiff_imagej_short.tif").write_bytes(b)
    # OME-XML whose sizes disagree with the pages.
    tifffile.imwrite(BAD / "tiff_ome_sizes.ome.tif", ramp().astype(np.uint16), ome=True,
                     metadata={"axes": "ZYX"})
    b = (BAD / "tiff_ome_sizes.ome.tif").read_bytes().replace(b'SizeZ="3"', b'SizeZ="7"')
    (BAD / "tiff_ome_sizes.ome.tif").write_bytes(b)
    # OME-XML that is not well formed.
    b = (OUT / "tiff_ome_zcyx.ome.tif").read_bytes().replace(b"</Pixels>", b"</Pixelz>")
    (BAD / "tiff_ome_broken_xml.ome.tif").write_bytes(b)
    # A compression the reader does not have (JPEG XL, 50002).
    odd = bytearray(good)
    patch_tag(odd, 259, 50002)
    (BAD / "tiff_unknown_compression.tif").write_bytes(bytes(odd))
    # Two IFDs pointing at each other (a cycle).
    with tifffile.TiffWriter(BAD / "tiff_ifd_cycle.tif") as w:
        for _ in range(2):
            w.write(np.zeros((4, 5), np.uint16), metadata=None, photometric="minisblack")
    b = bytearray((BAD / "tiff_ifd_cycle.tif").read_bytes())
    first = struct.unpack_from("<I", b, 4)[0]
    second = next_ifd_field(b, first)
    third = next_ifd_field(b, struct.unpack_from("<I", b, second)[0])
    struct.pack_into("<I", b, third, first)
    (BAD / "tiff_ifd_cycle.tif").write_bytes(bytes(b))
    # A channel that does not exist is the caller's error, not the file's; tested in Rust.


def ifd_entries(b, offset):
    (count,) = struct.unpack_from("<H", b, offset)
    for n in range(count):
        yield offset + 2 + 12 * n


def next_ifd_field(b, offset):
    """The position of the 'next IFD' offset of the classic little-endian IFD at `offset`."""
    (count,) = struct.unpack_from("<H", b, offset)
    return offset + 2 + 12 * count


def patch_tag(b, tag, value):
    """Sets the inline value of a SHORT or LONG tag in every IFD of a little-endian TIFF."""
    ifd = struct.unpack_from("<I", b, 4)[0]
    while ifd:
        found = False
        for e in ifd_entries(b, ifd):
            t, kind, count = struct.unpack_from("<HHI", b, e)
            if t == tag:
                assert count == 1
                struct.pack_into("<H" if kind == 3 else "<I", b, e + 8, value)
                found = True
        if not found:
            raise KeyError(tag)
        ifd = struct.unpack_from("<I", b, next_ifd_field(b, ifd))[0]


def main():
    plain_fixtures()
    sample_fixtures()
    imagej_fixtures()
    ome_fixtures()
    folder_fixtures()
    bad_fixtures()
    text = json.dumps(manifest, indent=1, sort_keys=True)
    (OUT / "tiff_manifest.json").write_text(text + "\n")
    print(f"{len(manifest)} TIFF fixtures")


if __name__ == "__main__":
    main()
