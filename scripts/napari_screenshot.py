"""The README's napari picture: the vessels phantom in napari's 3D view with the "Fourier
projection" widget docked beside it, following the camera, and the refined MIP layer.

    DISPLAY=:99 QT_QPA_PLATFORM=xcb .venv/bin/python scripts/napari_screenshot.py docs/img/napari.png

(Under Xvfb; needs the package installed in .venv, e.g. by scripts/test.sh.)
"""

from __future__ import annotations

import sys
import time

import napari
from qtpy.QtWidgets import QApplication

import ffp
from ffp._napari import FourierProjectionWidget, viewer_camera


def wait(cond, timeout=60.0):
    end = time.time() + timeout
    while not cond():
        QApplication.processEvents()
        time.sleep(0.02)
        if time.time() > end:
            raise TimeoutError("the widget did not render")


def main(out: str) -> None:
    viewer = napari.Viewer(show=True)
    viewer.window.resize(1400, 820)
    vol = ffp.read("phantom:vessels:128")
    viewer.add_image(vol.array, scale=vol.spacing, name="vessels", rendering="mip", colormap="gray")
    viewer.dims.ndisplay = 3
    widget = FourierProjectionWidget(viewer)
    viewer.window.add_dock_widget(widget, name="Fourier projection", area="right")
    viewer_camera(viewer).angles = (15.0, 35.0, 110.0)
    viewer_camera(viewer).zoom = 3.0
    wait(lambda: widget.renders >= 1 and not widget._busy and not widget._timer.isActive())
    viewer_camera(viewer).angles = (10.0, 40.0, 120.0)
    before = widget.renders
    wait(lambda: widget.renders > before and not widget._busy and not widget._timer.isActive())
    layers = len(viewer.layers)
    widget.refine_button.click()
    wait(lambda: len(viewer.layers) > layers)
    viewer.layers[-1].visible = False  # the 2D MIP layer stays in the list; the 3D view shows the volume
    viewer.layers.selection.active = viewer.layers[0]
    for _ in range(20):
        QApplication.processEvents()
        time.sleep(0.05)
    viewer.screenshot(out, canvas_only=False)
    print(out, widget.status.text())
    viewer.close()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/img/napari.png")
