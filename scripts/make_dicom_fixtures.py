#!/usr/bin/env python3
"""Writes the DICOM fixtures of ffp-io's compressed, multi-frame and resampled cases with
independent tools, the manifest that says what those tools decode from each, and the DICOM part
of the corpus of broken files in tests/data/bad.

- pydicom 3 writes the uncompressed sources (a CT series of 4 slices of 16 x 12, int16 stored in
  12 bits, HU = stored - 1024; an 8-bit MR series for JPEG baseline) and the enhanced multi-frame
  CT (one file, per-frame functional groups);
- DCMTK (Debian's `dcmtk`) compresses them: `dcmcjpeg` JPEG baseline, extended and lossless
  (process 14, first-order prediction), `dcmcjpls` JPEG-LS lossless, `dcmcrle`
  RLE, `dcmconv` the deflated transfer syntax (DCMTK has no JPEG 2000 encoder);
- GDCM (Debian's `libgdcm-tools`) `gdcmconv` compresses JPEG 2000, lossless and lossy, and
  JPEG-LS near-lossless (DCMTK refuses signed samples there);
- pydicom decodes every file again (pylibjpeg-libjpeg, pylibjpeg-openjpeg, pyjpegls,
  pylibjpeg-rle) and the script checks lossless cases against the ramp they were made from; the
  manifest records, per fixture, the dimensions, spacing, stored type, every value (first index
  fastest; for lossy cases pydicom's decoded values, with the tolerance `values_tol` that two
  conforming decoders may differ by), the RAS+ world_from_voxel affine and notes the reader must
  give. `crates/ffp-io/tests/fixtures.rs` reads `tests/data/fixtures/dicom_manifest.json` beside
  `manifest.json` (an entry here supersedes one of the same name there).

Each slice holds v = i1 + 10 i2 + 100 i3 - 200 (i1 the column, i2 the row, i3 the slice in space),
so any axis mix-up or sign error shows.

Rerun (the output is committed; a few dozen KB):

    apt-get install dcmtk libgdcm-tools
    python3 -m venv /work/venv-dicom
    /work/venv-dicom/bin/pip install numpy pydicom pylibjpeg pylibjpeg-libjpeg \\
        pylibjpeg-openjpeg pylibjpeg-rle pyjpegls
    /work/venv-dicom/bin/python scripts/make_dicom_fixtures.py

It rewrites only the folders it owns (listed in `CASES` and `BAD_CASES` below) and
`dicom_manifest.json`, and the lines of `tests/data/bad/expected.txt` for its broken files.
"""

import json
import pathlib
import shutil
import subprocess
import tempfile

import numpy as np
import pydicom
import pydicom.dataset
import pydicom.uid
from pydicom.pixels import apply_modality_lut
from pydicom.sequence import Sequence
from fixture_expected import update_expected

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "tests" / "data" / "fixtures"
BAD = ROOT / "tests" / "data" / "bad"
# UIDs are hashed from each file's path under this root, wherever the checkout is, so reruns give
# the same UIDs.
UID_ROOT = pathlib.PurePosixPath("/work/main")
N1, N2, N3 = 16, 12, 4  # columns, rows, slices
OFFSET = 200
INTERCEPT = -1024.0
# LPS+: rows run along +x, columns along +y (axial), slices 2.5 mm apart along +z.
ROW_DIR = np.array([1.0, 0.0, 0.0])
COL_DIR = np.array([0.0, 1.0, 0.0])
PIXEL_SPACING = (0.8, 0.6)  # (between rows, between columns) as DICOM orders them
STEP = 2.5
ORIGIN = np.array([-20.0, 10.0, 40.0])

manifest = {}
bad_expect = {}


def uid_for(*parts):
    return pydicom.uid.generate_uid(entropy_srcs=[str(p) for p in parts])


def ramp(n1=N1, n2=N2, n3=N3, offset=OFFSET, k3=100):
    i1, i2, i3 = np.meshgrid(np.arange(n1), np.arange(n2), np.arange(n3), indexing="ij")
    return (i1 + 10 * i2 + k3 * i3 - offset).astype(np.int64)


def flat(values):
    """Values in ffp's order: first index fastest (Fortran order of an [i1, i2, i3] array)."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel(order="F")]


def lps_to_ras(aff):
    out = np.array(aff, dtype=np.float64)
    out[:2, :] *= -1.0
    return out


def affine(row_dir, col_dir, normal, spacing, step, origin):
    aff = np.eye(4)
    aff[:3, 0] = row_dir * spacing[1]
    aff[:3, 1] = col_dir * spacing[0]
    aff[:3, 2] = normal * step
    aff[:3, 3] = origin
    return lps_to_ras(aff)


def record(name, dims, spacing, dtype, values, aff, notes_contain=(), values_tol=0.0,
           reference="ramp", expect_error=None):
    manifest[name] = {
        "expect_error": expect_error,
        "dims": list(dims),
        "spacing": [float(s) for s in spacing],
        "dtype": dtype,
        "values": flat(values),
        "values_tol": values_tol,
        "values_reference": reference,
        "orientation": [[float(x) for x in row] for row in aff],
        "notes_contain": list(notes_contain),
    }


def base_dataset(path, sop_class, modality, series_uid, number):
    meta = pydicom.dataset.FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop_class
    path = pathlib.Path(path).resolve()
    # Sources in a temporary folder are named by their last two parts.
    rel = (path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT)
           else f"source/{path.parent.name}/{path.name}")
    meta.MediaStorageSOPInstanceUID = uid_for(UID_ROOT / rel)
    meta.TransferSyntaxUID = pydicom.uid.ExplicitVRLittleEndian
    ds = pydicom.dataset.FileDataset(str(path), {}, file_meta=meta, preamble=b"\0" * 128)
    ds.SOPClassUID = sop_class
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = uid_for("ffp dicom fixtures study")
    ds.SeriesInstanceUID = series_uid
    ds.FrameOfReferenceUID = uid_for("ffp dicom fixtures frame")
    ds.Modality = modality
    ds.InstanceNumber = number
    ds.PatientName = "FFP^Fixture"
    ds.PatientID = "ffp"
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    return ds


def ct_slice(path, series_uid, stored, position, number, bits_stored=12, orientation=None,
             spacing=PIXEL_SPACING, intercept=INTERCEPT):
    """One CT slice: `stored` indexed [column, row], signed, HU = stored + intercept."""
    ds = base_dataset(path, pydicom.uid.CTImageStorage, "CT", series_uid, number)
    ds.ImagePositionPatient = [float(x) for x in position]
    ds.ImageOrientationPatient = [float(x) for x in (orientation if orientation is not None
                                                     else list(ROW_DIR) + list(COL_DIR))]
    ds.PixelSpacing = [float(x) for x in spacing]
    ds.SliceThickness = 99.0  # deliberately wrong: spacing must come from the positions
    ds.Columns, ds.Rows = stored.shape
    ds.BitsAllocated = 16
    ds.BitsStored = bits_stored
    ds.HighBit = bits_stored - 1
    ds.PixelRepresentation = 1
    ds.RescaleSlope = 1.0
    ds.RescaleIntercept = intercept
    ds.RescaleType = "HU"
    # Rows of the image are the second index: a [row, column] array in C order.
    ds.PixelData = np.ascontiguousarray(stored.T).astype("<i2").tobytes()
    ds.save_as(str(path), enforce_file_format=True)


def mr_slice(path, series_uid, stored, position, number):
    """One 8-bit MR slice (JPEG baseline holds 8-bit samples only), no rescale."""
    ds = base_dataset(path, pydicom.uid.MRImageStorage, "MR", series_uid, number)
    ds.ImagePositionPatient = [float(x) for x in position]
    ds.ImageOrientationPatient = [float(x) for x in list(ROW_DIR) + list(COL_DIR)]
    ds.PixelSpacing = [float(x) for x in PIXEL_SPACING]
    ds.Columns, ds.Rows = stored.shape
    ds.BitsAllocated = 8
    ds.BitsStored = 8
    ds.HighBit = 7
    ds.PixelRepresentation = 0
    ds.PixelData = np.ascontiguousarray(stored.T).astype(np.uint8).tobytes()
    ds.save_as(str(path), enforce_file_format=True)


def run(*cmd):
    subprocess.run([str(c) for c in cmd], check=True, capture_output=True)


def fresh(folder):
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    return folder


def decoded(path):
    """What pydicom decodes from `path` after the modality LUT (DCMTK's lossy JPEG shifts signed
    samples to unsigned and the intercept with them), indexed [row, column] or [frame, row,
    column]."""
    ds = pydicom.dcmread(str(path))
    arr = apply_modality_lut(ds.pixel_array, ds)
    return np.asarray(arr, dtype=np.float64), ds


def normal():
    return np.cross(ROW_DIR, COL_DIR)


# The compressed series: (folder, tool command with {src} and {dst}, transfer syntax UID, lossy,
# the note naming the codec).
COMPRESSED = [
    ("dicom_jpeg_lossless", ["dcmcjpeg", "+e1", "+un", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.70", False),
    ("dicom_jpeg_lossless_p14", ["dcmcjpeg", "+el", "+un", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.57", False),
    ("dicom_jpeg_extended", ["dcmcjpeg", "+ee", "+un", "+q", "85", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.51", True),
    ("dicom_jpegls", ["dcmcjpls", "+el", "+un", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.80", False),
    ("dicom_jpegls_near", ["gdcmconv", "--jpegls", "--lossy", "-e", "2", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.81", True),
    ("dicom_rle", ["dcmcrle", "{src}", "{dst}"], "1.2.840.10008.1.2.5", False),
    ("dicom_deflate", ["dcmconv", "+td", "{src}", "{dst}"], "1.2.840.10008.1.2.1.99", False),
    ("dicom_j2k", ["gdcmconv", "--j2k", "{src}", "{dst}"], "1.2.840.10008.1.2.4.90", False),
    ("dicom_j2k_lossy", ["gdcmconv", "--j2k", "--lossy", "-r", "4", "{src}", "{dst}"],
     "1.2.840.10008.1.2.4.91", True),
]


def compressed_series(tmp):
    values = ramp()
    n = normal()
    src_dir = fresh(tmp / "ct")
    sources = []
    # Files named out of spatial order, so the reader must sort by position.
    order = [2, 0, 3, 1]
    for file_k, k in enumerate(order):
        p = src_dir / f"IM{file_k:04d}"
        ct_slice(p, uid_for("ffp ct source"), values[:, :, k], ORIGIN + k * STEP * n, k + 1)
        sources.append((p, k))
    aff = affine(ROW_DIR, COL_DIR, n, PIXEL_SPACING, STEP, ORIGIN)
    for name, cmd, ts, lossy in COMPRESSED:
        folder = fresh(OUT / name)
        got = np.zeros(values.shape)
        for src, k in sources:
            dst = folder / src.name
            run(*[c.format(src=src, dst=dst) for c in cmd])
            if cmd[0] == "gdcmconv" and lossy:
                # GDCM gives lossy output a random SOP instance UID; a hashed one keeps reruns
                # byte for byte the same (the codestream is GDCM's as written).
                ds = pydicom.dcmread(str(dst))
                uid = uid_for(UID_ROOT / dst.relative_to(ROOT).as_posix())
                ds.SOPInstanceUID = ds.file_meta.MediaStorageSOPInstanceUID = uid
                ds.save_as(str(dst), enforce_file_format=True)
            arr, ds = decoded(dst)
            assert ds.file_meta.TransferSyntaxUID == ts, (name, ds.file_meta.TransferSyntaxUID)
            got[:, :, k] = arr.T
        hu = got
        # The stored type as the tool wrote it (DCMTK's lossy JPEG stores signed samples unsigned).
        dtype = f"{'i' if ds.PixelRepresentation else 'u'}{ds.BitsAllocated}"
        if lossy:
            err = np.abs(got - (values + INTERCEPT)).max()
            assert 0 < err < 40, (name, err)
            if name == "dicom_jpegls_near":
                # JPEG-LS near-lossless bounds every sample's error by NEAR.
                assert err <= 2, err
            # JPEG-LS decoding is exact integer arithmetic; two conforming JPEG decoders' IDCTs
            # may each be 1 off the ideal (ITU-T T.83), and JPEG 2000's irreversible wavelet
            # rounds floats, so 2 stored units (the rescale slope is 1).
            tol = {"dicom_jpegls_near": 0.0}.get(name, 2.0)
            # jpeg-decoder (dicom-rs's JPEG codec) has no 12-bit DCT: the reader must say so.
            error = ({"kind": "unsupported", "contains": "12-bit DCT JPEG"}
                     if name == "dicom_jpeg_extended" else None)
            record(name, (N1, N2, N3), (PIXEL_SPACING[1], PIXEL_SPACING[0], STEP), dtype, hu,
                   aff, [ts], values_tol=tol, reference="pydicom", expect_error=error)
        else:
            assert (got == values + INTERCEPT).all(), name
            record(name, (N1, N2, N3), (PIXEL_SPACING[1], PIXEL_SPACING[0], STEP), dtype, hu,
                   aff, [ts])

    # JPEG baseline: 8-bit samples only, so an MR series of 8-bit values.
    folder = fresh(OUT / "dicom_jpeg_baseline")
    src_dir = fresh(tmp / "mr")
    values8 = ramp(offset=0, k3=40)  # 0 .. 15 + 110 + 120 = 245
    got = np.zeros(values8.shape)
    for file_k, k in enumerate(order):
        src = src_dir / f"IM{file_k:04d}"
        mr_slice(src, uid_for("ffp mr source"), values8[:, :, k], ORIGIN + k * STEP * n, k + 1)
        dst = folder / src.name
        # +sr: DCMTK otherwise maps the pixel range of a slice without rescale onto the samples.
        run("dcmcjpeg", "+eb", "+sr", "+un", "+q", "85", src, dst)
        arr, ds = decoded(dst)
        assert ds.file_meta.TransferSyntaxUID == "1.2.840.10008.1.2.4.50"
        got[:, :, k] = arr.T
    err = np.abs(got - values8).max()
    assert 0 < err < 20, err
    record("dicom_jpeg_baseline", (N1, N2, N3), (PIXEL_SPACING[1], PIXEL_SPACING[0], STEP), "u8",
           got, aff, ["1.2.840.10008.1.2.4.50"], values_tol=2.0, reference="pydicom")


def uneven_series():
    """Slices at uneven positions (steps 1.25, 1.25, 1.5, 1 mm): resampled onto 1 mm. Values are
    linear along the normal (40 per mm), so linear interpolation reproduces them exactly."""
    folder = fresh(OUT / "dicom_uneven")
    z = [0.0, 1.25, 2.5, 4.0, 5.0]
    n1, n2 = 5, 4
    i1, i2 = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
    uid = uid_for("ffp uneven")
    for k, zk in enumerate(z):
        stored = i1 + 10 * i2 + int(round(40 * zk))
        ct_slice(folder / f"S{k}", uid, stored, np.array([0.0, 0.0, zk]), k + 1,
                 spacing=(1.0, 1.0), intercept=0.0, bits_stored=16)
    grid = np.arange(6) * 1.0
    want = np.stack([i1 + 10 * i2 + 40 * g for g in grid], axis=2)
    aff = affine(ROW_DIR, COL_DIR, normal(), (1.0, 1.0), 1.0, np.zeros(3))
    # Interpolation weights are f64, the samples f32: within a few f32 roundings of 200.
    record("dicom_uneven", (n1, n2, 6), (1.0, 1.0, 1.0), "i16", want, aff,
           ["resampled", "1.000 mm"], values_tol=1e-4)


def gap_series():
    """The folder `dicom_gap` of make_io_fixtures.py (one of five slices missing), now resampled:
    the missing slice is interpolated from its neighbours, exactly the ramp it was cut from."""
    vals = ramp(3, 3, 5, offset=0)
    aff = affine(ROW_DIR, COL_DIR, normal(), (1.0, 1.0), 1.5, np.zeros(3))
    record("dicom_gap", (3, 3, 5), (1.0, 1.0, 1.5), "i16", vals, aff,
           ["1 slice missing", "resampled"])


def enhanced_ct(path, values, positions, orientation, spacing, frame_order, intercepts):
    """An enhanced CT (one file, `values[:, :, k]` the frame at `positions[k]`), frames stored in
    `frame_order`, per-frame positions and rescale, shared orientation and pixel measures."""
    ds = base_dataset(path, pydicom.uid.EnhancedCTImageStorage, "CT",
                      uid_for("ffp enhanced", path.name), 1)
    ds.ImageType = ["ORIGINAL", "PRIMARY", "AXIAL", "NONE"]
    ds.Columns, ds.Rows = values.shape[0], values.shape[1]
    ds.NumberOfFrames = len(frame_order)
    ds.BitsAllocated = 16
    ds.BitsStored = 12
    ds.HighBit = 11
    ds.PixelRepresentation = 1
    shared = pydicom.dataset.Dataset()
    po = pydicom.dataset.Dataset()
    po.ImageOrientationPatient = [float(x) for x in orientation]
    shared.PlaneOrientationSequence = Sequence([po])
    pm = pydicom.dataset.Dataset()
    pm.PixelSpacing = [float(x) for x in spacing]
    pm.SliceThickness = 99.0
    shared.PixelMeasuresSequence = Sequence([pm])
    ds.SharedFunctionalGroupsSequence = Sequence([shared])
    per_frame = []
    frames = []
    for k in frame_order:
        item = pydicom.dataset.Dataset()
        pp = pydicom.dataset.Dataset()
        pp.ImagePositionPatient = [float(x) for x in positions[k]]
        item.PlanePositionSequence = Sequence([pp])
        pv = pydicom.dataset.Dataset()
        pv.RescaleIntercept = intercepts[k]
        pv.RescaleSlope = 1.0
        pv.RescaleType = "HU"
        item.PixelValueTransformationSequence = Sequence([pv])
        fc = pydicom.dataset.Dataset()
        fc.InStackPositionNumber = k + 1
        item.FrameContentSequence = Sequence([fc])
        per_frame.append(item)
        frames.append(np.ascontiguousarray(values[:, :, k].T).astype("<i2").tobytes())
    ds.PerFrameFunctionalGroupsSequence = Sequence(per_frame)
    ds.PixelData = b"".join(frames)
    ds.save_as(str(path), enforce_file_format=True)


def multiframe():
    """Enhanced CT, coronal (rows along +x, columns along -z), frames 2 mm apart along the normal,
    stored out of spatial order, each frame with its own intercept; as written by pydicom and
    recompressed by dcmcjpls (one JPEG-LS fragment per frame)."""
    values = ramp()
    row_dir = np.array([1.0, 0.0, 0.0])
    col_dir = np.array([0.0, 0.0, -1.0])
    n = np.cross(row_dir, col_dir)
    step = 2.0
    origin = np.array([5.0, -30.0, 60.0])
    positions = [origin + k * step * n for k in range(N3)]
    spacing = (0.5, 0.75)
    order = [3, 1, 0, 2]
    intercepts = [-1024.0, -1000.0, -1024.0, -1010.0]
    hu = values + np.array(intercepts)[None, None, :]
    aff = affine(row_dir, col_dir, n, spacing, step, origin)
    folder = fresh(OUT / "dicom_enhanced_ct")
    src = folder / "enhanced.dcm"
    enhanced_ct(src, values, positions, list(row_dir) + list(col_dir), spacing, order, intercepts)
    # pydicom applies the first frame's rescale to every frame; compare the stored values.
    stored = np.asarray(pydicom.dcmread(str(src)).pixel_array, dtype=np.int64)
    assert (stored[np.argsort(order)].transpose(2, 1, 0) == values).all()
    record("dicom_enhanced_ct", (N1, N2, N3), (spacing[1], spacing[0], step), "i16", hu, aff,
           ["multi-frame", "4 frames"])
    # One per-frame functional group too many (as in files cut down from larger ones): the first
    # NumberOfFrames groups are used, with a note.
    folder = fresh(OUT / "dicom_enhanced_extra_group")
    ds = pydicom.dcmread(str(src))
    extra = pydicom.dataset.Dataset()
    pp = pydicom.dataset.Dataset()
    pp.ImagePositionPatient = [0.0, 0.0, -500.0]
    extra.PlanePositionSequence = Sequence([pp])
    ds.PerFrameFunctionalGroupsSequence.append(extra)
    ds.save_as(str(folder / "enhanced.dcm"), enforce_file_format=True)
    record("dicom_enhanced_extra_group", (N1, N2, N3), (spacing[1], spacing[0], step), "i16", hu,
           aff, ["5 per-frame functional groups for 4 frames"])
    folder = fresh(OUT / "dicom_enhanced_jpegls")
    dst = folder / "enhanced.dcm"
    run("dcmcjpls", "+el", "+un", src, dst)
    ds = pydicom.dcmread(str(dst))
    assert ds.file_meta.TransferSyntaxUID == "1.2.840.10008.1.2.4.80"
    stored = np.asarray(ds.pixel_array, dtype=np.int64)
    assert (stored[np.argsort(order)].transpose(2, 1, 0) == values).all()
    record("dicom_enhanced_jpegls", (N1, N2, N3), (spacing[1], spacing[0], step), "i16", hu, aff,
           ["multi-frame", "1.2.840.10008.1.2.4.80"])
    return src


def element_offset(data, tag_bytes):
    at = data.find(tag_bytes)
    assert at >= 0
    return at


def bad_cases(enhanced_src):
    """Broken variants of the new formats, each with the error kind ffp-io must give."""

    def bad_folder(name, kind):
        bad_expect[name] = kind
        return fresh(BAD / name)

    # A JPEG-LS series whose every stream is cut in half (the DICOM encapsulation intact):
    # nothing decodes.
    d = bad_folder("dicom_jpegls_truncated", "file")
    for p in sorted((OUT / "dicom_jpegls").iterdir()):
        ds = pydicom.dcmread(str(p))
        frame = next(pydicom.encaps.generate_frames(ds.PixelData, number_of_frames=1))
        ds.PixelData = pydicom.encaps.encapsulate([frame[: len(frame) // 2]])
        ds.save_as(str(d / p.name), enforce_file_format=True)
    # JPEG-LS fragments whose item lengths claim more than the file holds.
    d = bad_folder("dicom_jpegls_fragment_length", "file")
    for p in sorted((OUT / "dicom_jpegls").iterdir()):
        b = bytearray(p.read_bytes())
        # The second item of the pixel data sequence (the first is the offset table).
        pix = b.rfind(b"\xe0\x7f\x10\x00")
        items = [i for i in range(pix, len(b) - 8) if b[i:i + 4] == b"\xfe\xff\x00\xe0"]
        frag = items[1]
        b[frag + 4:frag + 8] = (0x7FFF_FFF0).to_bytes(4, "little")
        (d / p.name).write_bytes(bytes(b))
    # A JPEG 2000 series with the codestream's body overwritten: the headers parse, the code
    # blocks do not.
    d = bad_folder("dicom_j2k_garbage", "file")
    for p in sorted((OUT / "dicom_j2k").iterdir()):
        b = bytearray(p.read_bytes())
        soc = b.find(b"\xff\x4f\xff\x51")
        for i in range(soc + 120, len(b) - 20):
            b[i] = (i * 7919) & 0xFF
        (d / p.name).write_bytes(bytes(b))
    # RLE frames whose header points the second segment past the end of the fragment.
    d = bad_folder("dicom_rle_bad_offsets", "file")
    for p in sorted((OUT / "dicom_rle").iterdir()):
        ds = pydicom.dcmread(str(p))
        frame = bytearray(next(pydicom.encaps.generate_frames(ds.PixelData, number_of_frames=1)))
        frame[8:12] = (len(frame) + 1000).to_bytes(4, "little")
        ds.PixelData = pydicom.encaps.encapsulate([bytes(frame)])
        ds.save_as(str(d / p.name), enforce_file_format=True)
    # RLE frames whose last segment decodes to fewer bytes than Rows x Columns (dicom-rs 0.10
    # indexed past it: the read_dicom_codecs fuzz target's first crash).
    d = bad_folder("dicom_rle_short_segment", "file")
    for p in sorted((OUT / "dicom_rle").iterdir()):
        ds = pydicom.dcmread(str(p))
        frame = next(pydicom.encaps.generate_frames(ds.PixelData, number_of_frames=1))
        last = int.from_bytes(frame[8:12], "little")
        # The second segment replaced by one run of 10 zeros.
        ds.PixelData = pydicom.encaps.encapsulate([frame[:last] + bytes([0xF7, 0])])
        ds.save_as(str(d / p.name), enforce_file_format=True)
    # JPEG baseline frames whose image is larger than Rows x Columns say (the decoder would write
    # past its buffer): the header is changed to say 8 x 6.
    d = bad_folder("dicom_jpeg_wrong_size", "file")
    for p in sorted((OUT / "dicom_jpeg_baseline").iterdir()):
        ds = pydicom.dcmread(str(p))
        ds.Rows, ds.Columns = 6, 8
        ds.save_as(str(d / p.name), enforce_file_format=True)
    # An enhanced CT declaring 40 frames with the pixel data of 4.
    d = bad_folder("dicom_enhanced_too_many_frames", "file")
    ds = pydicom.dcmread(str(enhanced_src))
    ds.NumberOfFrames = 40
    ds.save_as(str(d / "enhanced.dcm"), enforce_file_format=True)
    # An enhanced CT declaring 2^31 - 1 frames: refused before anything is allocated.
    d = bad_folder("dicom_enhanced_huge_frames", "file")
    ds.NumberOfFrames = 2**31 - 1
    ds.save_as(str(d / "enhanced.dcm"), enforce_file_format=True)
    # An enhanced CT with fewer per-frame functional groups than frames.
    d = bad_folder("dicom_enhanced_missing_groups", "file")
    ds = pydicom.dcmread(str(enhanced_src))
    del ds.PerFrameFunctionalGroupsSequence[2:]
    ds.save_as(str(d / "enhanced.dcm"), enforce_file_format=True)
    # A JPEG-LS enhanced CT with the fragment of one frame removed.
    d = bad_folder("dicom_enhanced_jpegls_missing_fragment", "file")
    ds = pydicom.dcmread(str(OUT / "dicom_enhanced_jpegls" / "enhanced.dcm"))
    frames = list(pydicom.encaps.generate_frames(ds.PixelData, number_of_frames=4))
    ds.PixelData = pydicom.encaps.encapsulate(frames[:3])
    ds.save_as(str(d / "enhanced.dcm"), enforce_file_format=True)
    # A series with a gap of four slice steps: too wide to interpolate across.
    d = bad_folder("dicom_wide_gap", "file")
    uid = uid_for("ffp wide gap")
    for k, zk in enumerate([0.0, 1.0, 2.0, 6.0, 7.0]):
        ct_slice(d / f"S{k}", uid, ramp(4, 3, 1)[:, :, 0], np.array([0.0, 0.0, zk]), k + 1)


# fuzz/fuzz_targets/dicom_wrap.rs: the transfer syntaxes its first input byte picks from.
FUZZ_SYNTAXES = ["1.2.840.10008.1.2.4.50", "1.2.840.10008.1.2.4.51", "1.2.840.10008.1.2.4.57",
                 "1.2.840.10008.1.2.4.70", "1.2.840.10008.1.2.4.80", "1.2.840.10008.1.2.4.81",
                 "1.2.840.10008.1.2.4.90", "1.2.840.10008.1.2.4.91", "1.2.840.10008.1.2.5",
                 "1.2.840.10008.1.2.1.98", "1.2.840.10008.1.2.1"]


def fuzz_seeds():
    """Seeds of the `read_dicom_codecs` fuzz target: each fixture's frames in the layout of
    `fuzz/fuzz_targets/dicom_wrap.rs` (transfer syntax, flags, columns - 1, rows - 1, then the
    frames' streams separated by `FRAME|`)."""
    folder = ROOT / "fuzz" / "corpus" / "read_dicom_codecs"
    folder.mkdir(parents=True, exist_ok=True)
    cases = [(name, "IM0000") for name, *_ in COMPRESSED if name != "dicom_deflate"]
    cases += [("dicom_jpeg_baseline", "IM0000"), ("dicom_enhanced_jpegls", "enhanced.dcm"),
              ("dicom_enhanced_ct", "enhanced.dcm"), ("dicom_ct", "IM0000")]
    for name, file in cases:
        ds = pydicom.dcmread(str(OUT / name / file))
        frames = int(ds.get("NumberOfFrames", 1))
        ts = ds.file_meta.TransferSyntaxUID
        if ts.is_encapsulated:
            streams = list(pydicom.encaps.generate_frames(ds.PixelData, number_of_frames=frames))
        else:
            ts = "1.2.840.10008.1.2.1"
            streams = [ds.PixelData]
        flags = ((ds.BitsAllocated == 16) | (ds.PixelRepresentation << 1) | ((frames - 1) << 2)
                 | (16 if frames > 1 else 0))
        head = bytes([FUZZ_SYNTAXES.index(ts), flags, ds.Columns - 1, ds.Rows - 1])
        (folder / f"seed_{name}").write_bytes(head + b"FRAME|".join(streams))


def write_expected():
    update_expected(BAD / "expected.txt", bad_expect)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        compressed_series(pathlib.Path(tmp))
    uneven_series()
    gap_series()
    src = multiframe()
    bad_cases(src)
    write_expected()
    fuzz_seeds()
    (OUT / "dicom_manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    print(f"{len(manifest)} fixtures, {len(bad_expect)} broken files")


if __name__ == "__main__":
    main()
