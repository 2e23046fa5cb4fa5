#!/usr/bin/env python3
"""Writes the small volume fixtures of ffp-io with independent tools (nibabel, pynrrd, SimpleITK,
pydicom), and the corpus of broken files in tests/data/bad.

Run once, commit the output (a few KB):

    python3 -m venv /work/venv && /work/venv/bin/pip install numpy nibabel pynrrd SimpleITK pydicom
    /work/venv/bin/python scripts/make_io_fixtures.py

A full run rewrites the good fixtures too, and pynrrd stamps its files with the date; to add
broken files, rebuild only tests/data/bad from the committed fixtures, which reproduces every
existing broken file byte for byte:

    /work/venv/bin/python scripts/make_io_fixtures.py --bad-only

Each fixture holds v[i1, i2, i3] = i1 + 10 i2 + 100 i3 (minus an offset for signed types), so any
axis mix-up shows. `tests/data/fixtures/manifest.json` records what each tool says about its file:
dimensions, spacing (mm), the stored sample type, every voxel value after scaling (first index
fastest), and the world_from_voxel affine in RAS+ mm (ITK's and NRRD's LPS converted by negating
x and y), which ffp-io's test `fixtures.rs` compares against.
"""

import gzip
import json
import os
import pathlib
import shutil
import struct
import sys
import zlib

import nibabel as nib
import nrrd
import numpy as np
import pydicom
import pydicom.dataset
import pydicom.uid
import SimpleITK as sitk

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "fixtures"
# DICOM UIDs are hashed from each file's path. The committed files were made in a checkout at
# /work/main; hashing that path wherever the script runs keeps reruns byte for byte the same.
UID_ROOT = pathlib.PurePosixPath("/work/main")
DIMS = (5, 4, 3)
manifest = {}


def ramp(dims=DIMS, offset=0.0):
    i1, i2, i3 = np.meshgrid(*[np.arange(n) for n in dims], indexing="ij")
    return (i1 + 10 * i2 + 100 * i3).astype(np.float64) - offset


def flat(values):
    """Values in ffp's order: first index fastest (Fortran order of an [i1, i2, i3] array)."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel(order="F")]


def record(name, dims, spacing, dtype, values, affine, notes_contain=()):
    manifest[name] = {
        "dims": list(dims),
        "spacing": [float(s) for s in spacing],
        "dtype": dtype,
        "values": flat(values),
        "orientation": None if affine is None else [[float(x) for x in row] for row in affine],
        "notes_contain": list(notes_contain),
    }


def rotation_affine(zooms, shift):
    """A 90-degree turn about z (i1 -> +y, i2 -> -x) with zooms and a shift, in RAS mm."""
    r = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]], dtype=np.float64)
    a = np.eye(4)
    a[:3, :3] = r * np.asarray(zooms)
    a[:3, 3] = shift
    return a


def nifti_fixtures():
    zooms = (0.8, 1.25, 2.5)
    aff = rotation_affine(zooms, (10.0, -20.0, 30.0))
    types = {"u8": np.uint8, "i8": np.int8, "u16": np.uint16, "i16": np.int16,
             "u32": np.uint32, "i32": np.int32, "f32": np.float32, "f64": np.float64}
    for name, t in types.items():
        offset = 100.0 if np.issubdtype(t, np.signedinteger) else 0.0
        data = ramp(offset=offset)
        if t is np.int8:
            data = ramp(offset=100.0) // 4  # int8 holds -128..127: keep the ramp small
        img = nib.Nifti1Image(data.astype(t), aff)
        img.header.set_xyzt_units("mm")
        img.header.set_data_dtype(t)
        f = f"nifti1_{name}.nii"
        nib.save(img, OUT / f)
        record(f, DIMS, zooms, name, np.asarray(nib.load(OUT / f).dataobj, dtype=np.float64), nib.load(OUT / f).affine)

    # int16 with scl_slope / scl_inter, gzip, big-endian header.
    raw = ramp(offset=100.0).astype(np.int16)
    hdr = nib.Nifti1Header(endianness=">")
    hdr.set_data_dtype(np.int16)
    img = nib.Nifti1Image(raw, aff, header=hdr)
    img.header.set_slope_inter(0.5, -1024.0)
    img.header.set_xyzt_units("mm")
    f = "nifti1_i16_scaled_be.nii.gz"
    nib.save(img, OUT / f)
    loaded = nib.load(OUT / f)
    assert loaded.header.endianness == ">"
    record(f, DIMS, zooms, "i16", loaded.get_fdata(), loaded.affine, ["scl_slope 0.5"])

    # qform only (sform code 0), units in metres would be rare: keep mm, flip qfac.
    flip = aff.copy()
    flip[:3, 2] *= -1
    img = nib.Nifti1Image(ramp().astype(np.float32), None)
    img.set_qform(flip, code=1)
    img.set_sform(None, code=0)
    img.header.set_xyzt_units("mm")
    f = "nifti1_qform_only.nii"
    nib.save(img, OUT / f)
    loaded = nib.load(OUT / f)
    assert int(loaded.header["sform_code"]) == 0
    record(f, DIMS, zooms, "f32", loaded.get_fdata(), loaded.header.get_qform(), ["qform"])

    # 4D: the first volume is opened.
    data4 = np.stack([ramp(), ramp() + 1000], axis=3).astype(np.float32)
    img = nib.Nifti1Image(data4, aff)
    img.header.set_xyzt_units("mm")
    f = "nifti1_4d.nii.gz"
    nib.save(img, OUT / f)
    record(f, DIMS, zooms, "f32", data4[..., 0], nib.load(OUT / f).affine, ["2 volumes"])

    # NIfTI-2.
    img = nib.Nifti2Image(ramp().astype(np.float32), aff)
    img.header.set_xyzt_units("mm")
    f = "nifti2_f32.nii"
    nib.save(img, OUT / f)
    record(f, DIMS, zooms, "f32", nib.load(OUT / f).get_fdata(), nib.load(OUT / f).affine)

    # .hdr + .img pair.
    img = nib.Nifti1Pair(ramp().astype(np.uint16), aff)
    img.header.set_xyzt_units("mm")
    nib.save(img, OUT / "nifti1_pair.hdr")
    loaded = nib.load(OUT / "nifti1_pair.hdr")
    record("nifti1_pair.hdr", DIMS, zooms, "u16", loaded.get_fdata(), loaded.affine)


def lps_to_ras(a):
    a = np.array(a, dtype=np.float64)
    a[:2, :] *= -1
    return a


def nrrd_fixtures():
    # Raw little-endian int16 with space directions (LPS) and an origin.
    dirs = np.array([[0.0, 0.9, 0.0], [-1.1, 0.0, 0.0], [0.0, 0.0, 2.0]])  # rows: axis steps
    origin = np.array([5.0, 6.0, -7.0])
    data = ramp(offset=100.0).astype("<i2")
    header = {"space": "left-posterior-superior", "space directions": dirs, "space origin": origin,
              "encoding": "raw", "endian": "little"}
    f = "nrrd_raw_le_i16.nrrd"
    nrrd.write(str(OUT / f), data, header)
    back, _ = nrrd.read(str(OUT / f))
    aff = np.eye(4)
    aff[:3, :3] = dirs.T
    aff[:3, 3] = origin
    record(f, DIMS, (0.9, 1.1, 2.0), "i16", back, lps_to_ras(aff))

    # gzip big-endian float32 with spacings only (no orientation).
    data = ramp().astype(">f4")
    f = "nrrd_gzip_be_f32.nrrd"
    nrrd.write(str(OUT / f), data, {"spacings": [0.5, 0.75, 3.0], "encoding": "gzip", "endian": "big"})
    back, _ = nrrd.read(str(OUT / f))
    record(f, DIMS, (0.5, 0.75, 3.0), "f32", back, None)

    # Detached header with raw data file, uint8, RAS space.
    data = ramp().astype(np.uint8)
    header = {"space": "right-anterior-superior", "space directions": np.diag([1.5, 1.5, 1.5]),
              "encoding": "raw"}
    f = "nrrd_detached_u8.nhdr"
    nrrd.write(str(OUT / f), data, header, detached_header=True)
    back, hdr = nrrd.read(str(OUT / f))
    aff = np.eye(4)
    aff[:3, :3] = np.diag([1.5, 1.5, 1.5])
    record(f, DIMS, (1.5, 1.5, 1.5), "u8", back, aff)

    # gzip double, text encoding, 2D.
    data = ramp().astype(np.float64)
    f = "nrrd_text_f64.nrrd"
    nrrd.write(str(OUT / f), data, {"spacings": [1.0, 2.0, 3.0], "encoding": "ascii"})
    back, _ = nrrd.read(str(OUT / f))
    record(f, DIMS, (1.0, 2.0, 3.0), "f64", back, None)


def itk_image(values_ijk, pixel):
    # SimpleITK arrays are indexed [i3, i2, i1].
    img = sitk.GetImageFromArray(np.transpose(values_ijk, (2, 1, 0)).astype(pixel))
    img.SetSpacing((0.7, 0.9, 1.6))
    img.SetOrigin((-3.0, 4.0, 12.5))
    # Direction: columns are axis directions in LPS; a 90-degree turn about z.
    img.SetDirection((0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0))
    return img


def itk_affine(img):
    d = np.array(img.GetDirection()).reshape(3, 3)
    a = np.eye(4)
    a[:3, :3] = d * np.array(img.GetSpacing())
    a[:3, 3] = img.GetOrigin()
    return lps_to_ras(a)


def metaimage_fixtures():
    cases = [("meta_f32.mha", np.float32, False, "f32", 0.0),
             ("meta_i16_compressed.mha", np.int16, True, "i16", 100.0),
             ("meta_u8.mhd", np.uint8, False, "u8", 0.0)]
    for f, pixel, compress, name, offset in cases:
        img = itk_image(ramp(offset=offset), pixel)
        sitk.WriteImage(img, str(OUT / f), useCompression=compress)
        back = sitk.ReadImage(str(OUT / f))
        values = np.transpose(sitk.GetArrayFromImage(back), (2, 1, 0))
        record(f, DIMS, back.GetSpacing(), name, values, itk_affine(back))

    # A big-endian MetaImage: ITK always writes little-endian, so this one header is written here by
    # hand following the MetaIO keys, and its data with numpy.
    data = ramp(offset=100.0)
    (OUT / "meta_be_i32.raw").write_bytes(data.astype(">i4").tobytes(order="F"))
    (OUT / "meta_be_i32.mhd").write_text(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = True\n"
        "DimSize = 5 4 3\nElementSpacing = 2 2 2\nElementType = MET_INT\n"
        "ElementDataFile = meta_be_i32.raw\n")
    record("meta_be_i32.mhd", DIMS, (2, 2, 2), "i32", data, None)


def dicom_slice(path, series_uid, study_uid, pixels, position, orientation, spacing, number,
                 slope=2.0, intercept=-1024.0, description="CT"):
    """One CT slice: `pixels` indexed [row, column], int16 stored, HU = stored * slope + intercept."""
    meta = pydicom.dataset.FileMetaDataset()
    meta.MediaStorageSOPClassUID = pydicom.uid.CTImageStorage
    uid_path = str(UID_ROOT / pathlib.Path(path).resolve().relative_to(ROOT).as_posix())
    meta.MediaStorageSOPInstanceUID = pydicom.uid.generate_uid(entropy_srcs=[uid_path])
    meta.TransferSyntaxUID = pydicom.uid.ExplicitVRLittleEndian
    ds = pydicom.dataset.FileDataset(str(path), {}, file_meta=meta, preamble=b"\0" * 128)
    ds.SOPClassUID = meta.MediaStorageSOPClassUID
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = study_uid
    ds.SeriesInstanceUID = series_uid
    ds.SeriesDescription = description
    ds.Modality = "CT"
    ds.InstanceNumber = number
    ds.ImagePositionPatient = [float(x) for x in position]
    ds.ImageOrientationPatient = [float(x) for x in orientation]
    ds.PixelSpacing = [float(x) for x in spacing]
    ds.SliceThickness = 99.0  # deliberately wrong: spacing must come from the positions
    ds.Rows, ds.Columns = pixels.shape
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    ds.BitsAllocated = 16
    ds.BitsStored = 16
    ds.HighBit = 15
    ds.PixelRepresentation = 1
    ds.RescaleSlope = slope
    ds.RescaleIntercept = intercept
    ds.PixelData = pixels.astype("<i2").tobytes()
    ds.save_as(str(path), enforce_file_format=True)


def dicom_fixtures():
    """A CT series of 4 slices (files named out of order) beside a smaller second series."""
    folder = OUT / "dicom_ct"
    folder.mkdir()
    study = pydicom.uid.generate_uid(entropy_srcs=["ffp study"])
    series = pydicom.uid.generate_uid(entropy_srcs=["ffp series 1"])
    other = pydicom.uid.generate_uid(entropy_srcs=["ffp series 2"])
    # Rows along -y... a tilted frame: row direction (along a row, i.e. columns increasing) and
    # column direction, in LPS.
    row_dir = np.array([0.0, 1.0, 0.0])
    col_dir = np.array([0.0, 0.0, -1.0])
    normal = np.cross(row_dir, col_dir)
    spacing = (0.6, 0.7)  # (between rows, between columns)
    step = 2.5
    origin = np.array([-10.0, 20.0, 30.0])
    n1, n2, n3 = 6, 5, 4  # columns, rows, slices
    values = ramp((n1, n2, n3), offset=100.0)  # [i1 = column, i2 = row, i3 = slice]
    order = [2, 0, 3, 1]
    for file_k, k in enumerate(order):
        dicom_slice(folder / f"IM{file_k:04d}", series, study, values[:, :, k].T.astype(np.int16),
                    origin + k * step * normal, list(row_dir) + list(col_dir), spacing, k + 1)
    for k in range(2):
        dicom_slice(folder / f"OTHER{k}", other, study, np.zeros((3, 3), np.int16),
                    origin + k * normal, list(row_dir) + list(col_dir), (1.0, 1.0), k + 1,
                    description="scout")
    (folder / "README.txt").write_text("not a DICOM file: the reader must skip it\n")
    aff = np.eye(4)
    aff[:3, 0] = row_dir * spacing[1]
    aff[:3, 1] = col_dir * spacing[0]
    aff[:3, 2] = normal * step
    aff[:3, 3] = origin
    record("dicom_ct", (n1, n2, n3), (spacing[1], spacing[0], step), "i16", values * 2.0 - 1024.0,
           lps_to_ras(aff), ["2 series", "scout"])

    # A series with one slice missing: opened, and the gap reported.
    folder = OUT / "dicom_gap"
    folder.mkdir()
    uid = pydicom.uid.generate_uid(entropy_srcs=["ffp gap"])
    kept = [0, 1, 3, 4]
    vals = ramp((3, 3, 5))
    for k in kept:
        dicom_slice(folder / f"S{k}", uid, study, vals[:, :, k].T.astype(np.int16),
                    np.array([0.0, 0.0, 1.5 * k]), [1, 0, 0, 0, 1, 0], (1.0, 1.0), k + 1,
                    slope=1.0, intercept=0.0)
    aff = np.eye(4)
    aff[2, 2] = 1.5
    record("dicom_gap", (3, 3, 4), (1.0, 1.0, 1.5), "i16", vals[:, :, kept], lps_to_ras(aff),
           ["missing"])
    return study


BAD = OUT.parent / "bad"


def bad_fixtures():
    """Broken files, each derived from a good fixture, with the error kind expected of ffp-io:
    file (malformed: the file's fault), unsupported, limit (too large for memory)."""
    expect = {}

    def put(name, data, kind):
        (BAD / name).write_bytes(data)
        expect[name] = kind

    good = (OUT / "nifti1_f32.nii").read_bytes()
    hdr = bytearray(good[:352])

    def nifti_with(**patch):
        h = bytearray(hdr)
        for (off, fmt), value in patch.values():
            struct.pack_into(fmt, h, off, *value)
        return bytes(h)

    put("empty.nii", b"", "file")
    put("truncated_header.nii", good[:100], "file")
    put("truncated_data.nii", good[:-7], "file")
    put("wrong_magic.nii", nifti_with(m=((344, "4s"), (b"abc\0",))) + good[352:], "file")
    put("not_nifti.nii", b"hello world, this is not a volume" * 20, "file")
    put("dim0_zero.nii", nifti_with(d=((40, "<h"), (0,))) + good[352:], "file")
    put("negative_dim.nii", nifti_with(d=((42, "<h"), (-5,))) + good[352:], "file")
    put("huge_dims.nii", nifti_with(d=((42, "<3h"), (32767, 32767, 32767))) + good[352:], "limit")
    put("complex_type.nii", nifti_with(t=((70, "<2h"), (32, 64))) + good[352:], "unsupported")
    put("unknown_type.nii", nifti_with(t=((70, "<2h"), (99, 8))) + good[352:], "file")
    put("vox_offset_inside.nii", nifti_with(v=((108, "<f"), (100.0,))) + good[352:], "file")
    inf = bytearray(good)
    struct.pack_into("<f", inf, 352 + 4 * 7, float("inf"))
    put("infinite_value.nii", bytes(inf), "file")
    put("analyze_no_magic.hdr", nifti_with(m=((344, "4s"), (b"\0\0\0\0",))), "unsupported")
    put("pair_without_img.hdr", nifti_with(m=((344, "4s"), (b"ni1\0",)), v=((108, "<f"), (0.0,))), "file")
    # NIfTI-2 whose dimensions overflow 64-bit byte counts.
    n2 = bytearray((OUT / "nifti2_f32.nii").read_bytes())
    struct.pack_into("<3q", n2, 24, 2**40, 2**40, 2**40)
    put("overflow_dims_nifti2.nii", bytes(n2), "file")
    gz = (OUT / "nifti1_4d.nii.gz").read_bytes()
    put("truncated_gzip.nii.gz", gz[: len(gz) // 2], "file")
    corrupt = bytearray(gz)
    for k in range(40, 80):
        corrupt[k] ^= 0x5A
    put("corrupt_gzip.nii.gz", bytes(corrupt), "file")

    nrrd_good = (OUT / "nrrd_raw_le_i16.nrrd").read_bytes()
    head, body = nrrd_good.split(b"\n\n", 1)
    put("truncated.nrrd", nrrd_good[:-9], "file")
    put("no_magic.nrrd", b"NRRX0004\n" + head.split(b"\n", 1)[1] + b"\n\n" + body, "file")
    put("no_sizes.nrrd", head.replace(b"sizes: 5 4 3\n", b"") + b"\n\n" + body, "file")
    put("bad_sizes.nrrd", head.replace(b"sizes: 5 4 3", b"sizes: 5 x 3") + b"\n\n" + body, "file")
    put("block_type.nrrd", head.replace(b"type: int16", b"type: block") + b"\n\n" + body, "unsupported")
    put("bzip2.nrrd", head.replace(b"encoding: raw", b"encoding: bzip2") + b"\n\n" + body, "unsupported")
    put("overflow_sizes.nrrd",
        head.replace(b"sizes: 5 4 3", b"sizes: 18446744073709551615 4 3") + b"\n\n" + body, "file")
    put("huge_sizes.nrrd", head.replace(b"sizes: 5 4 3", b"sizes: 100000 100000 1000") + b"\n\n" + body,
        "limit")
    put("missing_data_file.nhdr",
        (OUT / "nrrd_detached_u8.nhdr").read_bytes().replace(b"nrrd_detached_u8.raw", b"nowhere.raw"), "file")
    gz_nrrd = bytearray((OUT / "nrrd_gzip_be_f32.nrrd").read_bytes())
    gz_start = gz_nrrd.index(b"\n\n") + 2
    for k in range(gz_start + 12, gz_start + 40):
        gz_nrrd[k] ^= 0xA5
    put("corrupt_gzip.nrrd", bytes(gz_nrrd), "file")

    mha = (OUT / "meta_f32.mha").read_bytes()
    mhead, mbody = mha.split(b"ElementDataFile = LOCAL\n", 1)
    put("truncated.mha", mha[:-5], "file")
    put("no_data_file_line.mha", mhead, "file")
    put("string_type.mha", mhead.replace(b"MET_FLOAT", b"MET_STRING") + b"ElementDataFile = LOCAL\n" + mbody,
        "unsupported")
    put("three_channels.mha", mhead.replace(b"NDims = 3\n", b"NDims = 3\nElementNumberOfChannels = 3\n")
        + b"ElementDataFile = LOCAL\n" + mbody, "unsupported")
    put("bad_dimsize.mha", mhead.replace(b"DimSize = 5 4 3", b"DimSize = 5 4") + b"ElementDataFile = LOCAL\n"
        + mbody, "file")
    zmha = bytearray((OUT / "meta_i16_compressed.mha").read_bytes())
    z_start = zmha.index(b"ElementDataFile = LOCAL\n") + len(b"ElementDataFile = LOCAL\n")
    for k in range(z_start + 4, z_start + 30):
        zmha[k] ^= 0x3C
    put("corrupt_zlib.mha", bytes(zmha), "file")
    put("missing_raw.mhd", (OUT / "meta_u8.mhd").read_bytes().replace(b"meta_u8.raw", b"absent.raw"), "file")
    put("garbage.bin", bytes(range(256)) * 4, "unknown")

    # DICOM folders: inconsistent sizes, two slices at one position, nothing readable.
    study = pydicom.uid.generate_uid(entropy_srcs=["ffp bad study"])
    for name, kind in [("dicom_mixed_sizes", "file"), ("dicom_same_position", "file"),
                       ("dicom_empty", "file")]:
        (BAD / name).mkdir()
        expect[name] = kind
    uid = pydicom.uid.generate_uid(entropy_srcs=["ffp bad 1"])
    for k, shape in enumerate([(4, 4), (4, 4), (5, 4)]):
        dicom_slice(BAD / "dicom_mixed_sizes" / f"S{k}", uid, study, np.zeros(shape, np.int16),
                    [0, 0, k], [1, 0, 0, 0, 1, 0], (1, 1), k + 1)
    uid = pydicom.uid.generate_uid(entropy_srcs=["ffp bad 2"])
    for k, z in enumerate([0.0, 1.0, 1.0]):
        dicom_slice(BAD / "dicom_same_position" / f"S{k}", uid, study, np.zeros((4, 4), np.int16),
                    [0, 0, z], [1, 0, 0, 0, 1, 0], (1, 1), k + 1)
    (BAD / "dicom_empty" / "notes.txt").write_text("no DICOM here\n")

    compressed_fixtures(put, expect)


    (BAD / "expected.txt").write_text(
        "# file, then the kind of error ffp-io must give: file | unsupported | limit | io | unknown\n"
        + "".join(f"{k} {v}\n" for k, v in sorted(expect.items())))


def gzip_header_len(b):
    """Length of the gzip member header at the start of `b` (RFC 1952, section 2.3)."""
    flg, k = b[3], 10
    if flg & 4:
        k += 2 + b[k] + 256 * b[k + 1]
    if flg & 8:
        k = b.index(0, k) + 1
    if flg & 16:
        k = b.index(0, k) + 1
    if flg & 2:
        k += 2
    return k


def silent_flip(stream, lo, hi):
    """`stream` with one bit flipped in its raw deflate data `stream[lo:hi]`, chosen (the first
    from the middle on) so that the data still inflate, completely and to as many bytes, but to
    different ones: damage that only the checksum (CRC-32 or Adler-32) can reveal."""
    good = zlib.decompress(stream[lo:hi], -15)
    for k in range(lo + (hi - lo) // 2, hi):
        for bit in range(8):
            b = bytearray(stream)
            b[k] ^= 1 << bit
            d = zlib.decompressobj(-15)
            try:
                out = d.decompress(bytes(b[lo:hi])) + d.flush()
            except zlib.error:
                continue
            if d.eof and not d.unused_data and len(out) == len(good) and out != good:
                return bytes(b)
    raise SystemExit("no silent flip found")


def stored_gzip(data):
    """A gzip member of stored (uncompressed) blocks: the same bytes with any zlib."""
    return gzip.compress(data, compresslevel=0, mtime=0)


def sub(data, old, new):
    """`data` with `old` replaced, which must occur."""
    assert old in data, old
    return data.replace(old, new)


def compressed_fixtures(put, expect):
    """Damaged gzip (NIfTI, NRRD) and zlib (MetaImage) data, files that declare more than they can
    hold, and data files outside the header's folder. All are the file's fault."""
    gz = (OUT / "nifti1_4d.nii.gz").read_bytes()
    raw = gzip.decompress(gz)
    h = gzip_header_len(gz)
    put("crc_only.nii.gz", silent_flip(gz, h, len(gz) - 8), "file")
    flip = bytearray(gz)
    flip[-8] ^= 0x10
    put("bad_crc.nii.gz", bytes(flip), "file")
    flip = bytearray(gz)
    flip[-4] ^= 0x01
    put("bad_isize.nii.gz", bytes(flip), "file")
    put("truncated_trailer.nii.gz", gz[:-3], "file")
    put("trailing_garbage.nii.gz", gz + b"garbage\n", "file")
    # Valid gzip, every CRC right, but more or fewer bytes than the header declares.
    put("extra_data.nii.gz", gz + stored_gzip(b"\0\0\0\0"), "file")
    put("short_stream.nii.gz", stored_gzip(raw[:-8]), "file")
    # A plain 4D file whose second volume is cut short.
    put("truncated_volume2.nii", raw[:-8], "file")
    # A tiny file declaring 200^3 f32 (32 MB): more than deflate can expand its bytes to.
    big = bytearray(raw[:352])
    struct.pack_into("<5h", big, 40, 3, 200, 200, 200, 1)
    put("huge_declared.nii.gz", stored_gzip(bytes(big) + raw[352:]), "file")

    nr = (OUT / "nrrd_gzip_be_f32.nrrd").read_bytes()
    start = nr.index(b"\n\n") + 2
    head, body = nr[:start], nr[start:]
    h = gzip_header_len(body)
    put("crc_only.nrrd", head + silent_flip(body, h, len(body) - 8), "file")
    put("trailing_garbage.nrrd", nr + b"\0\0", "file")
    put("extra_data.nrrd", nr + stored_gzip(b"\0\0\0\0"), "file")
    put("truncated_trailer.nrrd", nr[:-3], "file")
    put("huge_declared.nrrd", sub(head, b"sizes: 5 4 3", b"sizes: 200 200 200") + body, "file")
    detached = (OUT / "nrrd_detached_u8.nhdr").read_bytes()
    put("outside_data_file.nhdr",
        sub(detached, b"data file: nrrd_detached_u8.raw", b"data file: ../fixtures/nrrd_detached_u8.raw"),
        "file")
    put("absolute_data_file.nhdr",
        sub(detached, b"data file: nrrd_detached_u8.raw", b"data file: /etc/passwd"), "file")

    mha = (OUT / "meta_i16_compressed.mha").read_bytes()
    start = mha.index(b"ElementDataFile = LOCAL\n") + len(b"ElementDataFile = LOCAL\n")
    head, body = mha[:start], mha[start:]
    put("adler_only.mha", head + silent_flip(body, 2, len(body) - 4), "file")
    flip = bytearray(mha)
    flip[-1] ^= 0x01
    put("bad_adler.mha", bytes(flip), "file")
    put("trailing_garbage.mha", mha + b"\n", "file")
    put("extra_data.mha", head + zlib.compress(zlib.decompress(body) + b"\0\0", 0), "file")
    put("truncated_zlib.mha", mha[:-2], "file")
    dims = next(line for line in head.split(b"\n") if line.startswith(b"DimSize"))
    put("huge_declared.mha", sub(head, dims, b"DimSize = 200 200 200") + body, "file")
    mhd = (OUT / "meta_u8.mhd").read_bytes()
    put("outside_data_file.mhd", sub(mhd, b"meta_u8.raw", b"../fixtures/meta_u8.raw"), "file")
    put("absolute_data_file.mhd", sub(mhd, b"meta_u8.raw", b"/etc/passwd"), "file")

    # A folder whose only DICOM files are cut inside their headers: nothing readable remains.
    (BAD / "dicom_all_corrupt").mkdir()
    expect["dicom_all_corrupt"] = "file"
    slice_bytes = (BAD / "dicom_mixed_sizes" / "S0").read_bytes()
    (BAD / "dicom_all_corrupt" / "S0").write_bytes(slice_bytes[:300])
    (BAD / "dicom_all_corrupt" / "S1").write_bytes(slice_bytes[:180])


def main():
    bad_only = "--bad-only" in sys.argv[1:]
    for d in (BAD,) if bad_only else (OUT, BAD):
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
    if not bad_only:
        nifti_fixtures()
        nrrd_fixtures()
        metaimage_fixtures()
        dicom_fixtures()
        (OUT / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    bad_fixtures()
    for d in (OUT, BAD):
        total = sum(p.stat().st_size for p in d.rglob("*") if p.is_file())
        print(f"wrote {len(list(d.iterdir()))} files, {total} bytes, to {os.path.relpath(d)}")


if __name__ == "__main__":
    main()
