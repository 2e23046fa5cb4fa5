"""The napari plugin: its reader, and the dock widget following the 3D camera (offscreen Qt)."""

from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

if os.environ.get("FFP_REQUIRE_NAPARI"):
    import napari  # noqa: F401  (CI: the plugin must be tested)
else:
    napari = pytest.importorskip("napari")

import ffp
from ffp import _napari
from conftest import FIXTURES


def test_the_manifest_names_the_reader_and_the_widget():
    from npe2 import PluginManifest

    manifest = PluginManifest.from_distribution("ffp")
    commands = {c.id for c in manifest.contributions.commands}
    assert {"ffp.get_reader", "ffp.fourier_projection"} <= commands
    assert manifest.contributions.widgets[0].display_name == "Fourier projection"


@pytest.mark.parametrize(
    "name", ["nrrd_raw_le_i16.nrrd", "meta_f32.mha", "nifti1_f32.nii", "nrrd_detached_u8.nhdr", "dicom_ct"]
)
def test_the_reader_gives_image_layers_with_the_spacing_as_scale(manifest, name):
    path = str(FIXTURES / name)
    reader = _napari.get_reader(path)
    assert reader is not None
    [(data, meta, kind)] = reader(path)
    assert kind == "image"
    vol = ffp.read(path)
    np.testing.assert_array_equal(data, vol.array)
    assert tuple(meta["scale"]) == vol.spacing
    if name in manifest:
        assert list(data.shape) == manifest[name]["dims"]


def test_the_reader_declines_what_it_cannot_open(tmp_path):
    assert _napari.get_reader(str(tmp_path / "x.png")) is None
    assert _napari.get_reader(str(tmp_path)) is None  # an empty folder is no DICOM series
    assert _napari.get_reader([str(FIXTURES / "meta_f32.mha")] * 2) is None


@pytest.fixture
def gl(qapp):
    """napari's canvas needs OpenGL; Qt's offscreen platform gets it from an X server (Xvfb)."""
    from qtpy.QtGui import QOpenGLContext

    if not QOpenGLContext().create():
        msg = (
            "no OpenGL context for napari's canvas: QT_QPA_PLATFORM=offscreen takes GL from an "
            "X server (run Xvfb and set DISPLAY; scripts/test.sh does)"
        )
        if os.environ.get("FFP_REQUIRE_NAPARI"):
            pytest.fail(msg)
        pytest.skip(msg)


def test_napari_opens_the_files_through_the_plugin(gl, make_napari_viewer):
    viewer = make_napari_viewer()
    layers = viewer.open(str(FIXTURES / "meta_f32.mha"), plugin="ffp")
    assert len(layers) == 1
    assert tuple(layers[0].scale) == ffp.read(FIXTURES / "meta_f32.mha").spacing


def _settle(qtbot, widget, renders):
    qtbot.waitUntil(lambda: widget.renders >= renders and not widget._busy and not widget._timer.isActive(), timeout=20000)


def test_the_widget_follows_the_camera_and_refines(gl, make_napari_viewer, qtbot):
    viewer = make_napari_viewer()
    vol = ffp.read("phantom:shepp-logan:32")
    layer = viewer.add_image(vol.array, scale=vol.spacing, name="shepp")
    viewer.dims.ndisplay = 3
    widget = _napari.FourierProjectionWidget(viewer)
    viewer.window.add_dock_widget(widget, name="Fourier projection")
    _settle(qtbot, widget, 1)

    seen = []
    for angles in [(0.0, 0.0, 90.0), (10.0, 35.0, 60.0), (-20.0, 70.0, 15.0)]:
        before = widget.renders
        _napari.viewer_camera(viewer).angles = angles
        _settle(qtbot, widget, before + 1)
        rot, mirrored = _napari.camera_rotation(_napari.viewer_camera(viewer), tuple(viewer.dims.displayed))
        np.testing.assert_array_equal(widget.last_rotation, rot)
        # The rows are the camera's: rays along its view direction, image rows down the screen.
        np.testing.assert_allclose(rot[2], _napari.viewer_camera(viewer).view_direction, atol=1e-12)
        np.testing.assert_allclose(rot[1], -np.asarray(_napari.viewer_camera(viewer).up_direction), atol=1e-12)
        assert not mirrored
        want = ffp.render(ffp.Volume(layer.data, spacing=tuple(layer.scale)), "ffp", rot, tol=1e-3)
        np.testing.assert_array_equal(widget.last_image, want)
        seen.append(widget.last_image)
    assert not np.array_equal(seen[0], seen[1])

    # A burst of camera moves renders far fewer views than moves, ending at the last one.
    before = widget.renders
    for k in range(30):
        _napari.viewer_camera(viewer).angles = (0.0, float(k), 90.0)
    _settle(qtbot, widget, before + 1)
    assert widget.renders - before < 10
    final, _ = _napari.camera_rotation(_napari.viewer_camera(viewer), tuple(viewer.dims.displayed))
    qtbot.waitUntil(lambda: np.array_equal(widget.last_rotation, final), timeout=20000)

    # Refine adds the ray-cast MIP of the same view on the same pixels.
    n = len(viewer.layers)
    widget.refine_button.click()
    qtbot.waitUntil(lambda: len(viewer.layers) == n + 1, timeout=20000)
    mip = viewer.layers[-1]
    report = widget.last_report
    want = ffp.render(
        ffp.Volume(layer.data, spacing=tuple(layer.scale)),
        "mip",
        widget.last_rotation,
        size=tuple(report["size"]),
        pixel=tuple(report["pixel_mm"]),
    )
    np.testing.assert_array_equal(mip.data, want)
    assert mip.name == "MIP of shepp"

    # Other methods follow the camera too.
    before = widget.renders
    widget.method.setCurrentText("mip")
    _settle(qtbot, widget, before + 1)
    assert widget.last_report["method"] == "mip"
