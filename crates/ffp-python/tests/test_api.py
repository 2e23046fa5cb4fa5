"""The Python API against the command line (bit for bit), analytic references and exact
invariants, and its errors."""

from __future__ import annotations

import json
import pathlib
import pickle
import signal
import threading
import time
import _thread

import numpy as np
import pytest

import ffp
from conftest import FIXTURES, REPO, rel_l2, run_cli, turntable

# -- volumes ---------------------------------------------------------------------------------


def test_float32_fortran_arrays_are_shared_and_others_converted_once():
    a = np.asfortranarray(np.random.default_rng(1).random((6, 7, 8), dtype=np.float32))
    v = ffp.Volume(a, spacing=(0.5, 1.0, 2.0))
    assert np.shares_memory(v.array, a)
    assert v.shape == (6, 7, 8) and v.spacing == (0.5, 1.0, 2.0)
    c = np.ascontiguousarray(a)  # C order: converted to Fortran order, same values
    w = ffp.Volume(c, spacing=1.5)
    assert not np.shares_memory(w.array, c)
    assert w.array.flags["F_CONTIGUOUS"] and w.array.dtype == np.float32
    np.testing.assert_array_equal(w.array, c)
    assert w.spacing == (1.5, 1.5, 1.5)
    for dtype in (np.int16, np.uint8, np.float64, bool):
        x = (np.arange(24).reshape(2, 3, 4) % 5).astype(dtype)
        np.testing.assert_array_equal(ffp.Volume(x).array, x.astype(np.float32))
    assert ffp.Volume(x).info["dtype"] == "bool"


def test_bad_volumes_are_refused_with_the_right_exception():
    with pytest.raises(TypeError, match="complex"):
        ffp.Volume(np.zeros((2, 2, 2), np.complex64))
    with pytest.raises(ValueError, match="3D array"):
        ffp.Volume(np.zeros((4, 4), np.float32))
    inf = np.zeros((2, 3, 4), np.float32)
    inf[1, 2, 3] = np.inf
    with pytest.raises(ValueError, match=r"\[1, 2, 3\]"):
        ffp.Volume(inf)
    with pytest.raises(ValueError, match="spacing"):
        ffp.Volume(np.zeros((2, 2, 2)), spacing=(1.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="spacing"):
        ffp.Volume(np.zeros((2, 2, 2)), spacing=(1.0, 2.0))
    with pytest.raises(TypeError):
        ffp.Volume(np.array([["a"]], dtype=object).reshape(1, 1, 1))


def test_nan_is_missing_and_pickling_keeps_everything():
    a = np.ones((4, 5, 6), np.float32, order="F")
    a[1, 1, 1] = np.nan
    v = ffp.Volume(a, spacing=(1, 2, 3))
    w = pickle.loads(pickle.dumps(v))
    assert w.spacing == v.spacing and w.shape == v.shape
    np.testing.assert_array_equal(w.array, v.array)
    img = ffp.render(v, "sum")
    assert np.isfinite(img).all()


def test_read_gives_the_files_values_spacing_and_info(manifest):
    for name, want in manifest.items():
        path = FIXTURES / name
        if not path.exists() or "values" not in want:
            continue
        if "jpegls" in name:
            # JPEG-LS is opt-in (CharLS is C++): a default build refuses it, saying how to get it.
            try:
                v = ffp.read(path)
            except OSError as e:
                assert "--features dicom-jpegls" in str(e), str(e)
                continue
        else:
            v = ffp.read(path)
        assert list(v.shape) == want["dims"], name
        np.testing.assert_allclose(v.spacing, want["spacing"], rtol=1e-6, err_msg=name)
        np.testing.assert_allclose(
            v.array.ravel(order="F"), np.asarray(want["values"], np.float32), rtol=1e-6, err_msg=name
        )
        assert v.info["dtype"] == want["dtype"], name
        assert not v.array.flags["WRITEABLE"]


def test_read_tiff_stacks_with_channel_and_time():
    manifest = json.loads((FIXTURES / "tiff_manifest.json").read_text())
    assert len(manifest) >= 20
    for key, want in manifest.items():
        v = ffp.read(FIXTURES / want["file"], **want["options"])
        assert list(v.shape) == want["dims"], key
        np.testing.assert_allclose(v.spacing, want["spacing"], rtol=1e-6, err_msg=key)
        np.testing.assert_allclose(
            v.array.ravel(order="F"), np.asarray(want["values"], np.float32), rtol=1e-6, err_msg=key
        )
        assert v.info["dtype"] == want["dtype"], key
    with pytest.raises(ValueError, match="time point 2 does not exist"):
        ffp.read(FIXTURES / "tiff_imagej_hyperstack.tif", time=2)
    with pytest.raises(OSError, match="pages must agree"):
        ffp.read(REPO / "tests" / "data" / "bad" / "tiff_mixed_sizes.tif")


def test_anatomical_views_of_every_storage_match_the_conventions():
    orient = FIXTURES / "orientation"
    manifest = json.loads((orient / "orientation_manifest.json").read_text())
    m1, m2 = manifest["size"]
    for entry in manifest["files"]:
        v = ffp.read(orient / entry["file"], ras=True)
        assert v.info["storage"] == entry["storage"], entry
        r = ffp.Renderer(v, "sum")
        for view, want in manifest["views"].items():
            img = r.render(view, size=(m1, m2), pixel=tuple(want["pixel"]))
            np.testing.assert_array_equal(
                img.ravel(), np.asarray(want["sum"], np.float32), err_msg=f"{entry} {view}"
            )
    stored = ffp.read(orient / "las.nii.gz")
    assert stored.info["storage"] == "LAS"
    with pytest.raises(ValueError, match="ras=True"):
        ffp.Renderer(stored, "sum").render("anterior")
    with pytest.raises(ValueError, match="not a view"):
        ffp.Renderer(stored, "sum").render("lateral")
    # An array has no orientation: its axes are RAS+, so anterior is a rotation of them.
    a = ffp.Renderer(ffp.Volume(np.ones((4, 5, 6), np.float32)), "sum")
    np.testing.assert_array_equal(
        a.render("anterior"), a.render([[-1, 0, 0], [0, 0, -1], [0, -1, 0]])
    )


def test_read_ome_zarr_stores_with_level_channel_and_time():
    manifest = json.loads((FIXTURES / "zarr_manifest.json").read_text())
    assert len(manifest) >= 13
    for key, want in manifest.items():
        options = dict(want["options"])
        if "memory" in options:
            options["memory_limit"] = options.pop("memory")
        v = ffp.read(FIXTURES / want["file"], **options)
        assert list(v.shape) == want["dims"], key
        np.testing.assert_allclose(v.spacing, want["spacing"], rtol=1e-6, err_msg=key)
        np.testing.assert_array_equal(
            v.array.ravel(order="F"), np.asarray(want["values"], np.float32), err_msg=key
        )
        assert v.info["dtype"] == want["dtype"], key
        for note in want["notes_contain"]:
            assert any(note in n for n in v.info["notes"]), (key, note, v.info["notes"])
    store = FIXTURES / "zarr_v05_sharded_u8.zarr"
    with pytest.raises(ValueError, match="level 3 does not exist: the store has 3 levels"):
        ffp.read(store, level=3)
    with pytest.raises(MemoryError, match="level 0 of 3"):
        ffp.read(store, level=0, memory_limit=900)
    with pytest.raises(OSError, match="zarr_zero_chunk"):
        ffp.read(REPO / "tests" / "data" / "bad" / "zarr_zero_chunk.zarr")


def test_a_ct_read_from_a_file_maps_hounsfield_units_by_default(tmp_path):
    hu = np.full((12, 10, 8), -1000.0, np.float32, order="F")
    hu[3:9, 2:8, 2:6] = 40.0
    hu[4:8, 3:7, 3:5] = 1000.0
    hu[:2] = -3024.0
    path = tmp_path / "ct.raw"
    hu.ravel(order="F").tofile(path)
    v = ffp.read(path, raw_dims=(12, 10, 8), raw_type="f32")
    assert v.info["ct"]["is_ct"], v.info["ct"]
    # The same voxels mapped beforehand, with the same float32 operations.
    mu = ffp.Volume(np.maximum((hu + np.float32(1000)) / np.float32(1000), np.float32(0)))
    for method in ("sum", "mean"):
        r = ffp.Renderer(v, method)
        img = r.render((20, 10, 0))
        assert r.last_report["hu"]["on"] and r.last_report["hu"]["why"].startswith("a CT")
        np.testing.assert_array_equal(img, ffp.Renderer(mu, method).render((20, 10, 0)))
        kept = ffp.Renderer(v, method, hu=False)
        assert not np.array_equal(kept.render((20, 10, 0)), img)
        assert kept.last_report["hu"]["why"] == "turned off"
    # ffp: the default is hu=True; a MIP keeps HU; an array is never guessed at.
    np.testing.assert_array_equal(
        ffp.Renderer(v, "ffp").render((20, 10, 0)), ffp.Renderer(v, "ffp", hu=True).render((20, 10, 0))
    )
    mip = ffp.Renderer(v, "mip")
    assert mip.render((20, 10, 0)).max() > 100 and not mip.last_report["hu"]["on"]
    arr = ffp.Renderer(ffp.Volume(hu), "sum")
    arr.render()
    assert not arr.last_report["hu"]["on"]
    with pytest.raises(ValueError, match="hu applies to the transparent projections"):
        ffp.Renderer(v, "mip", hu=True)


def test_read_errors():
    with pytest.raises(OSError, match="nonexistent"):
        ffp.read("/nonexistent/scan.nii")
    with pytest.raises(OSError, match="bad_crc"):
        ffp.read(REPO / "tests" / "data" / "bad" / "bad_crc.nii.gz")
    with pytest.raises(MemoryError, match="bytes"):
        ffp.read("phantom:blobs:32", memory_limit=1000)
    with pytest.raises(ValueError, match="raw_dims and raw_type"):
        ffp.read(FIXTURES / "meta_u8.raw", raw_dims=(5, 4, 3))
    with pytest.raises(ValueError, match="phantom|unknown"):
        ffp.read("phantom:nonsense:16")


def test_raw_files_read_like_the_command_line(tmp_path):
    a = np.random.default_rng(2).random((7, 6, 5)).astype(">f4")
    path = tmp_path / "x.raw"
    a.ravel(order="F").tofile(path)
    v = ffp.read(path, raw_dims=(7, 6, 5), raw_type="f32", raw_endian="big", raw_spacing=(1, 2, 3))
    np.testing.assert_array_equal(v.array, a.astype(np.float32))
    assert v.spacing == (1.0, 2.0, 3.0)


# -- images, bit for bit against the command line --------------------------------------------

CASES = [
    ("phantom:shepp-logan:40", "ffp", {"tol": 1e-3}, []),
    ("phantom:shepp-logan:40", "ffp", {"tol": 1e-5}, []),
    (
        "phantom:shepp-logan:40",
        "ffp",
        {"kernel": "kb", "width": 5, "oversample": 2.0},
        ["--kernel", "kb", "--width", "5", "--oversample", "2"],
    ),
    ("phantom:ct-head:40", "ffp", {"hu": True}, ["--hu"]),
    ("phantom:blobs:40", "ffp", {"threshold": 0.2, "background": 0.1}, ["--threshold", "0.2", "--background", "0.1"]),
    ("phantom:shepp-logan:40", "sum", {}, []),
    ("phantom:shepp-logan:40", "sum", {"band_limit": True}, ["--band-limit"]),
    ("phantom:shepp-logan:40", "sum", {"interp": "cubic"}, ["--interp", "cubic"]),
    ("phantom:vessels:40", "mip", {}, []),
    ("phantom:vessels:40", "mip", {"ray_step": 0.7, "no_skip": True}, ["--ray-step", "0.7", "--no-skip"]),
    ("phantom:shepp-logan:40", "minip", {}, []),
    ("phantom:shepp-logan:40", "mean", {}, []),
    ("phantom:vessels:40", "ffp", {"depth_cue": 0.7}, ["--depth-cue", "0.7"]),
    (
        "phantom:vessels:40",
        "ffp",
        {"tol": 1e-2, "depth_cue": 0.5, "light": (1.0, -1.0, 0.5), "shade": 2.0},
        ["--depth-cue", "0.5", "--light", "1,-1,0.5", "--shade", "2"],
    ),
    ("phantom:vessels:40", "ffp", {"light": (0.0, 1.0, 0.0)}, ["--light", "0,1,0"]),
    ("phantom:vessels:40", "sum", {"depth_cue": 1.0}, ["--depth-cue", "1"]),
    (
        "phantom:vessels:40",
        "sum",
        {"depth_cue": 0.5, "light": (1.0, -1.0, 0.5), "shade": 2.0},
        ["--depth-cue", "0.5", "--light", "1,-1,0.5", "--shade", "2"],
    ),
]


def _cli_tol(options):
    return ["--tol", repr(options["tol"])] if "tol" in options else []


@pytest.mark.parametrize("source,method,options,flags", CASES)
def test_render_equals_the_command_line_bit_for_bit(cli, tmp_path, source, method, options, flags):
    out = tmp_path / "img.npy"
    args = ["render", source, "--method", method, "--rot", "30,20,10", "-o", out]
    report = run_cli(cli, *args, *_cli_tol(options), *flags)
    want = np.load(out)
    r = ffp.Renderer(ffp.read(source), method, **options)
    got = r.render((30, 20, 10))
    assert got.dtype == np.float32 and got.shape == want.shape
    np.testing.assert_array_equal(got, want)
    mine = r.last_report
    assert set(mine) == set(report) - {"output", "window"}
    for key in ("method", "input", "dims", "spacing", "rot", "size", "pixel_mm", "image", "prepare", "cue"):
        assert mine[key] == report[key], key
    assert mine["cue"]["depth_cue"] == options.get("depth_cue", 0.0)


@pytest.mark.parametrize(
    "options,flags,depth",
    [
        ({}, [], 3.5),
        ({"interp": "cubic"}, ["--interp", "cubic"], -2.0),
        ({"slab": 6.0, "slab_mode": "mean"}, ["--slab", "6", "--slab-mode", "mean"], -2.0),
        ({"slab": 8.0}, ["--slab", "8"], 0.0),
    ],
)
def test_mpr_and_slabs_equal_the_command_line(cli, tmp_path, options, flags, depth):
    out = tmp_path / "mpr.npy"
    src = "phantom:shepp-logan:40"
    args = ["render", src, "--method", "mpr", "--rot", "0,60,30", "--depth", depth, "-o", out]
    report = run_cli(cli, *args, *flags)
    got = ffp.render(ffp.read(src), "mpr", (0, 60, 30), depth=depth, **options)
    np.testing.assert_array_equal(got, np.load(out))
    assert report["depth_mm"] == depth


def test_size_and_pixel_as_on_the_command_line(cli, tmp_path):
    out = tmp_path / "img.npy"
    src = "phantom:shepp-logan:40"
    run_cli(cli, "render", src, "--rot", "10,0,0", "--size", "50x40", "--pixel", "0.8", "-o", out)
    got = ffp.render(ffp.read(src), "ffp", (10, 0, 0), size=(50, 40), pixel=0.8)
    assert got.shape == (40, 50)
    np.testing.assert_array_equal(got, np.load(out))
    sq = ffp.render(ffp.read(src), "ffp", (10, 0, 0), size=32, pixel=(0.8, 0.8))
    assert sq.shape == (32, 32)


def test_arrays_render_as_the_command_line_renders_their_raw_file(cli, tmp_path):
    a = np.random.default_rng(3).random((20, 18, 16), dtype=np.float32)
    a = np.asfortranarray(a)
    raw = tmp_path / "a.raw"
    a.ravel(order="F").tofile(raw)
    out = tmp_path / "a.npy"
    raw_args = ["--raw-dims", "20x18x16", "--raw-type", "f32", "--raw-spacing", "1x1.5x2"]
    for method in ("ffp", "mip"):
        run_cli(cli, "render", raw, *raw_args, "--method", method, "--rot", "5,40,-20", "-o", out)
        got = ffp.render(ffp.Volume(a, spacing=(1, 1.5, 2)), method, (5, 40, -20))
        np.testing.assert_array_equal(got, np.load(out))


@pytest.mark.parametrize("method", ["ffp", "mip", "sum"])
def test_render_many_equals_the_cine_bit_for_bit(cli, tmp_path, method):
    out = tmp_path / "cine.npy"
    src = "phantom:shepp-logan:32"
    report = run_cli(
        cli, "cine", src, "--method", method, "--frames", 7, "--axis", 1, "--rot", "10,20,30", "-o", out
    )
    r = ffp.Renderer(ffp.read(src), method)
    got = r.render_many(turntable(7, [10.0, 20.0, 30.0], axis=1))
    want = np.load(out)
    assert got.shape == want.shape == (7, report["size"][1], report["size"][0])
    np.testing.assert_array_equal(got, want)
    mine = r.last_report
    assert set(mine) == set(report) - {"output", "axis", "step_deg"}
    assert mine["frames"] == 7 and len(mine["view_ms_each"]) == 7
    assert mine["size"] == report["size"] and mine["prepare"] == report["prepare"]


# -- analytic references and exact invariants ------------------------------------------------


def _gaussian(n=48, spacing=(1.0, 1.0, 1.5), sigma=3.0):
    c = [np.arange(n) - n // 2 for _ in range(3)]
    x, y, z = np.meshgrid(c[0] * spacing[0], c[1] * spacing[1], c[2] * spacing[2], indexing="ij")
    return np.exp(-(x * x + y * y + z * z) / (2 * sigma * sigma)), spacing, sigma


@pytest.mark.parametrize("tol", [1e-3, 1e-5])
def test_fourier_projection_of_a_gaussian_meets_its_tolerance(tol):
    # The line integral of exp(-|x|^2 / 2 s^2) is sqrt(2 pi) s exp(-(s1^2 + s2^2) / 2 s^2) at
    # every angle; sampled at 1.5 voxels a sigma and more, the discrete answer is that to 1e-30.
    g, spacing, sigma = _gaussian()
    vol = ffp.Volume(g, spacing=spacing)
    r = ffp.Renderer(vol, "ffp", tol=tol)
    for rot in [(30, 20, 10), (0, 90, 0), (-47, 12.5, 101)]:
        img = r.render(rot)
        m2, m1 = img.shape
        p1, p2 = r.last_report["pixel_mm"]
        s1 = (np.arange(m1) - m1 // 2) * p1
        s2 = (np.arange(m2) - m2 // 2) * p2
        want = np.sqrt(2 * np.pi) * sigma * np.exp(-(s1[None, :] ** 2 + s2[:, None] ** 2) / (2 * sigma**2))
        assert rel_l2(img, want) < tol, rot


def test_mip_and_mpr_exact_invariants():
    g, _, _ = _gaussian(n=32, spacing=(1.0, 1.0, 1.0))
    vol = ffp.Volume(g)
    mip = ffp.render(vol, "mip", (0, 0, 0))
    assert mip.max() == np.float32(1.0)  # the centre ray passes through the centre voxel
    assert (mip <= 1.0).all()
    sl = ffp.render(vol, "mpr", (0, 0, 0), size=(32, 32), pixel=1.0)
    np.testing.assert_array_equal(sl, vol.array[:, :, 16].T)  # rows run along i2


def test_transparent_projections_conserve_mass(shepp):
    mass = float(np.sum(shepp.array, dtype=np.float64)) * np.prod(shepp.spacing)
    for method in ("ffp", "sum"):
        r = ffp.Renderer(shepp, method)
        img = r.render((30, 20, 10))
        p1, p2 = r.last_report["pixel_mm"]
        assert abs(float(img.sum(dtype=np.float64)) * p1 * p2 - mass) < 1e-3 * mass, method


def test_a_rotation_matrix_is_the_same_view_as_its_angles():
    g, spacing, _ = _gaussian(n=32)
    vol = ffp.Volume(g, spacing=spacing)
    a, b, c = np.radians([30.0, 20.0, 10.0])
    r1 = np.array([[1, 0, 0], [0, np.cos(a), np.sin(a)], [0, -np.sin(a), np.cos(a)]])
    r2 = np.array([[np.cos(b), 0, -np.sin(b)], [0, 1, 0], [np.sin(b), 0, np.cos(b)]])
    r3 = np.array([[np.cos(c), np.sin(c), 0], [-np.sin(c), np.cos(c), 0], [0, 0, 1]])
    m = r1 @ r2 @ r3
    by_angles = ffp.render(vol, "ffp", (30, 20, 10))
    by_matrix = ffp.render(vol, "ffp", m)
    assert rel_l2(by_matrix, by_angles) < 1e-6
    with pytest.raises(ValueError, match="rotation"):
        ffp.render(vol, "ffp", np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="rot"):
        ffp.render(vol, "ffp", (1.0, 2.0))


# -- errors ----------------------------------------------------------------------------------


def test_bad_arguments_are_value_errors_that_name_the_option(shepp):
    with pytest.raises(ValueError, match="one of ffp, sum, mip, minip, mean, mpr"):
        ffp.Renderer(shepp, "xray")
    with pytest.raises(ValueError, match="no_crop"):
        ffp.Renderer(shepp, "mip", no_crop=True)
    with pytest.raises(ValueError, match="tol"):
        ffp.Renderer(shepp, "ffp", tol=-1.0)
    with pytest.raises(ValueError, match="tol picks the kernel"):
        ffp.Renderer(shepp, "ffp", tol=1e-3, kernel="es")
    with pytest.raises(ValueError, match="interpolation"):
        ffp.Renderer(shepp, "sum", interp="sinc")
    with pytest.raises(ValueError, match="depth"):
        ffp.Renderer(shepp, "ffp").render((0, 0, 0), depth=2.0)
    with pytest.raises(ValueError, match="size"):
        ffp.Renderer(shepp, "mpr").render((0, 0, 0), size=(0, 4))
    with pytest.raises(ValueError, match="threads"):
        ffp.Renderer(shepp, "mip", threads=0)
    with pytest.raises(ValueError, match="empty"):
        ffp.Renderer(shepp, "mip").render_many([])
    with pytest.raises(ValueError, match="depth_cue"):
        ffp.Renderer(shepp, "ffp", depth_cue=1.5)
    with pytest.raises(ValueError, match="depth_cue"):
        ffp.Renderer(shepp, "mip", depth_cue=0.5)
    with pytest.raises(ValueError, match="light"):
        ffp.Renderer(shepp, "ffp", light=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="light"):
        ffp.Renderer(shepp, "mip", shade=1.0)
    with pytest.raises(ValueError, match="band_limit"):
        ffp.Renderer(shepp, "sum", band_limit=True, light=(1.0, 0.0, 0.0))


def test_the_memory_budget_is_a_memory_error_naming_the_bytes(shepp):
    with pytest.raises(MemoryError, match=r"needs \d+ bytes"):
        ffp.Renderer(shepp, "ffp", memory_limit="64K")
    r = ffp.Renderer(shepp, "mip", memory_limit=2_000_000)
    with pytest.raises(MemoryError, match="bytes"):
        r.render_many([(0, a, 0) for a in range(200)])


def test_threads_give_the_same_image(shepp):
    one = ffp.Renderer(shepp, "ffp", threads=1).render((30, 20, 10))
    two = ffp.Renderer(shepp, "ffp", threads=2).render((30, 20, 10))
    np.testing.assert_array_equal(one, two)


# -- the GIL and Ctrl-C ----------------------------------------------------------------------


def test_rendering_releases_the_gil():
    vol = ffp.read("phantom:shepp-logan:96")
    r = ffp.Renderer(vol, "sum", no_skip=True)
    ticks = 0
    done = threading.Event()

    def work():
        r.render_many([(0, a, 0) for a in range(0, 360, 30)])
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    # Held for the whole batch (hundreds of ms), the GIL would allow at most a tick or two.
    assert ticks > 20, ticks


def test_ctrl_c_cancels_a_long_render_and_leaves_the_renderer_usable():
    # A shell's background job inherits SIGINT ignored, and then Python installs no handler, so
    # that Ctrl-C (and interrupt_main) would do nothing: install Python's own for this test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _ctrl_c_cancels()
    finally:
        signal.signal(signal.SIGINT, previous)


def _ctrl_c_cancels():
    # Each view slow enough (quarter-voxel steps through 128^3) that the batch takes seconds even
    # from a release wheel on a fast machine (at 96^3 with Joseph steps it once finished in
    # under the timer's 0.3 s).
    vol = ffp.read("phantom:shepp-logan:128")
    r = ffp.Renderer(vol, "sum", no_skip=True, ray_step=0.25)
    start = time.perf_counter()
    r.render((0, 37, 0))
    one = time.perf_counter() - start
    # Enough views for about 5 s (at most 4000: the stack of images is held, 130 KB each).
    count = min(4000, max(360, int(5.0 / one) + 1))
    views = [(0, k * 360.0 / count, 0) for k in range(count)]
    timer = threading.Timer(0.3, _thread.interrupt_main)
    start = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        r.render_many(views)
    elapsed = time.perf_counter() - start
    timer.join()
    assert elapsed < 0.3 + 0.5 + 5 * one, (elapsed, one)
    assert r.render((0, 0, 0)).shape[0] > 0
