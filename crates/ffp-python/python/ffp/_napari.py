"""The napari plugin: a reader for the volume formats napari lacks, and the "Fourier projection"
dock widget that renders the selected 3D image layer at the 3D camera's angles while it moves.

Registered through the npe2 manifest ``napari.yaml`` (entry point ``napari.manifest``).
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

import ffp

#: Files the reader opens (napari has no reader of its own for these); folders of DICOM slices.
EXTENSIONS = (".nrrd", ".nhdr", ".mha", ".mhd", ".nii", ".nii.gz", ".hdr")


def _is_dicom_folder(path: str) -> bool:
    try:
        names = sorted(os.listdir(path))[:64]
    except OSError:
        return False
    for name in names:
        full = os.path.join(path, name)
        if not os.path.isfile(full):
            continue
        try:
            with open(full, "rb") as f:
                head = f.read(132)
        except OSError:
            continue
        if len(head) == 132 and head[128:132] == b"DICM":
            return True
    return False


def get_reader(path: Any) -> Optional[Callable[[Any], List[Tuple[Any, Dict[str, Any], str]]]]:
    """The npe2 reader hook: a reader for one NRRD, MetaImage, NIfTI file or DICOM folder."""
    if isinstance(path, (list, tuple)):
        if len(path) != 1:
            return None
        path = path[0]
    p = os.fspath(path)
    if os.path.isdir(p):
        return read_layers if _is_dicom_folder(p) else None
    return read_layers if p.lower().endswith(EXTENSIONS) else None


def read_layers(path: Any) -> List[Tuple[Any, Dict[str, Any], str]]:
    """One Image layer: the volume's array ``(n1, n2, n3)`` with ``scale`` = its spacing in mm."""
    if isinstance(path, (list, tuple)):
        path = path[0]
    p = os.fspath(path)
    vol = ffp.read(p)
    name = os.path.basename(os.path.normpath(p))
    meta = {"ffp": vol.info}
    return [(vol.array, {"name": name, "scale": vol.spacing, "metadata": meta}, "image")]


def camera_rotation(camera: Any, displayed: Tuple[int, ...] = (0, 1, 2)) -> Tuple[np.ndarray, bool]:
    """The rotation (rows r1, r2, r3 in the layer's array axes) of napari's 3D camera, and
    whether the screen is mirrored relative to it.

    Rays run along the camera's view direction (r3); image rows run down the screen, against the
    up direction (r2 = -up); r1 = r2 x r3 makes a proper rotation, which is the screen's
    left-to-right direction when napari's axes orientation is right-handed (its default). For a
    left-handed orientation the screen shows the mirror image, and the second value is True.
    """
    view = np.zeros(3)
    up = np.zeros(3)
    for k, axis in enumerate(displayed[-3:]):
        view[axis] = camera.view_direction[k]
        up[axis] = camera.up_direction[k]
    r3 = view / np.linalg.norm(view)
    r2 = -(up - r3 * np.dot(up, r3))
    r2 /= np.linalg.norm(r2)
    r1 = np.cross(r2, r3)
    mirrored = str(getattr(camera, "handedness", "right")).lower().endswith("left")
    return np.array([r1, r2, r3]), mirrored


def viewer_camera(viewer: Any) -> Any:
    """The viewer's camera: ``viewer.scene.camera`` (napari 0.9 and later) or ``viewer.camera``."""
    scene = getattr(viewer, "scene", None)
    camera = getattr(scene, "camera", None)
    return camera if camera is not None else viewer.camera


def _to_qimage(image: np.ndarray) -> Any:
    from qtpy.QtGui import QImage

    finite = image[np.isfinite(image)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    scale = 255.0 / (hi - lo) if hi > lo else 0.0
    grey = np.clip((np.nan_to_num(image, nan=lo) - lo) * scale, 0, 255).astype(np.uint8)
    grey = np.ascontiguousarray(grey)
    h, w = grey.shape
    q = QImage(grey.data, w, h, w, QImage.Format.Format_Grayscale8)
    return q.copy()


def _make_widget_class() -> type:
    from qtpy.QtCore import Qt, QTimer
    from qtpy.QtGui import QPixmap
    from qtpy.QtWidgets import (
        QComboBox,
        QFormLayout,
        QLabel,
        QPushButton,
        QSizePolicy,
        QVBoxLayout,
        QWidget,
    )
    from superqt.utils import create_worker

    class FourierProjectionWidget(QWidget):
        """Renders the selected 3D image layer by Fourier projection at the angles of the 3D
        camera, following it (debounced, off the UI thread); "Refine (MIP)" adds the ray-cast
        maximum intensity projection of the same view, on the same pixels, as a layer."""

        #: Milliseconds the camera must rest before a new view is rendered.
        DEBOUNCE_MS = 80

        def __init__(self, napari_viewer: Any) -> None:
            super().__init__()
            self.viewer = napari_viewer
            self._renderers: Dict[Tuple[Any, ...], ffp.Renderer] = {}
            self._busy = False
            self._pending = False
            self._closed = False
            #: The last image rendered, its rotation and report (for tests and scripts).
            self.last_image: Optional[np.ndarray] = None
            self.last_rotation: Optional[np.ndarray] = None
            self.last_report: Optional[Dict[str, Any]] = None
            self.last_refined: Optional[Any] = None
            self.renders = 0

            self.method = QComboBox()
            self.method.addItems(["ffp", "sum", "mip", "minip", "mean"])
            self.tol = QComboBox()
            self.tol.addItems(["1e-2", "1e-3", "1e-4", "1e-5"])
            self.tol.setCurrentText("1e-3")
            self.image = QLabel("select a 3D image layer and turn the 3D view")
            self.image.setAlignment(Qt.AlignmentFlag.AlignCenter)
            self.image.setMinimumSize(256, 256)
            self.image.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Expanding)
            self.status = QLabel("")
            self.status.setWordWrap(True)
            self.refine_button = QPushButton("Refine (MIP)")

            form = QFormLayout()
            form.addRow("Method", self.method)
            form.addRow("Tolerance", self.tol)
            layout = QVBoxLayout(self)
            layout.addLayout(form)
            layout.addWidget(self.image)
            layout.addWidget(self.refine_button)
            layout.addWidget(self.status)

            self._timer = QTimer(self)
            self._timer.setSingleShot(True)
            self._timer.setInterval(self.DEBOUNCE_MS)
            self._timer.timeout.connect(self.render_now)

            viewer_camera(self.viewer).events.angles.connect(self._schedule)
            self.viewer.layers.selection.events.active.connect(self._schedule)
            self.viewer.layers.events.inserted.connect(self._schedule)
            self.viewer.dims.events.ndisplay.connect(self._schedule)
            self.method.currentTextChanged.connect(self._method_changed)
            self.tol.currentTextChanged.connect(self._schedule)
            self.refine_button.clicked.connect(self.refine)
            self._schedule()

        # -- the layer and the view ------------------------------------------------------

        def layer(self) -> Optional[Any]:
            """The active layer if it is a 3D image, else the topmost 3D image layer."""
            from napari.layers import Image

            active = self.viewer.layers.selection.active
            if isinstance(active, Image) and active.ndim == 3 and not active.rgb:
                return active
            for layer in reversed(list(self.viewer.layers)):
                if isinstance(layer, Image) and layer.ndim == 3 and not layer.rgb:
                    return layer
            return None

        def rotation(self) -> Tuple[np.ndarray, bool]:
            """The camera's rotation in the layer's array axes, and whether the screen mirrors it."""
            return camera_rotation(viewer_camera(self.viewer), tuple(self.viewer.dims.displayed))

        def _volume(self, layer: Any) -> ffp.Volume:
            return ffp.Volume(np.asarray(layer.data), spacing=tuple(float(s) for s in layer.scale))

        def _renderer(self, layer: Any, method: str, tol: Optional[float]) -> ffp.Renderer:
            key = (id(layer), id(layer.data), tuple(layer.scale), method, tol)
            r = self._renderers.get(key)
            if r is None:
                # One renderer a layer and method: the spectrum is made once.
                self._renderers = {k: v for k, v in self._renderers.items() if k[0] == id(layer)}
                options = {"tol": tol} if method == "ffp" else {}
                r = ffp.Renderer(self._volume(layer), method, **options)
                self._renderers[key] = r
            return r

        # -- live rendering -------------------------------------------------------------

        def _method_changed(self, method: str) -> None:
            self.tol.setEnabled(method == "ffp")
            self._schedule()

        def _schedule(self, *_: Any) -> None:
            if not self._closed:
                self._timer.start()

        def render_now(self) -> None:
            """Renders the current view now (or as soon as the render under way ends)."""
            if self._busy:
                self._pending = True
                return
            layer = self.layer()
            if layer is None:
                self.status.setText("no 3D image layer to project")
                return
            rot, mirrored = self.rotation()
            method = self.method.currentText()
            tol = float(self.tol.currentText()) if method == "ffp" else None
            self._busy = True

            def work() -> Tuple[np.ndarray, np.ndarray, bool, Dict[str, Any], float]:
                start = time.perf_counter()
                r = self._renderer(layer, method, tol)
                prepared = time.perf_counter() - start
                img = r.render(rot)
                return img, rot, mirrored, r.last_report, prepared

            worker = create_worker(work)
            worker.returned.connect(self._shown)
            worker.errored.connect(self._failed)
            worker.start()

        def _shown(self, result: Tuple[np.ndarray, np.ndarray, bool, Dict[str, Any], float]) -> None:
            img, rot, mirrored, report, prepared = result
            self._busy = False
            if self._closed:
                return
            self.last_image, self.last_rotation, self.last_report = img, rot, report
            self.renders += 1
            shown = img[:, ::-1] if mirrored else img
            pix = QPixmap.fromImage(_to_qimage(shown))
            self.image.setPixmap(
                pix.scaled(
                    self.image.size(),
                    Qt.AspectRatioMode.KeepAspectRatio,
                    Qt.TransformationMode.SmoothTransformation,
                )
            )
            m1, m2 = report["size"]
            text = f"{report['method']} {report['view_ms']:.1f} ms a view, {m1} x {m2} pixels"
            if prepared > 0.05:
                text += f" (prepared in {prepared:.1f} s)"
            if mirrored:
                text += "; shown mirrored, as napari's left-handed axes show the volume"
            self.status.setText(text)
            if self._pending:
                self._pending = False
                self.render_now()

        def _failed(self, error: BaseException) -> None:
            self._busy = False
            self.status.setText(f"ffp: {error}")
            if self._pending:
                self._pending = False
                self.render_now()

        # -- refinement -----------------------------------------------------------------

        def refine(self) -> None:
            """Adds the ray-cast MIP of the last view, on its pixels, as an image layer."""
            layer = self.layer()
            if layer is None or self.last_rotation is None or self.last_report is None:
                self.status.setText("nothing to refine yet")
                return
            rot = self.last_rotation
            size = tuple(self.last_report["size"])
            pixel = tuple(self.last_report["pixel_mm"])
            self.refine_button.setEnabled(False)
            self.status.setText("ray casting the MIP...")

            def work() -> Tuple[np.ndarray, Dict[str, Any]]:
                r = self._renderer(layer, "mip", None)
                return r.render(rot, size=size, pixel=pixel), r.last_report

            def done(result: Tuple[np.ndarray, Dict[str, Any]]) -> None:
                img, report = result
                self.refine_button.setEnabled(True)
                if self._closed:
                    return
                self.last_refined = self.viewer.add_image(
                    img,
                    name=f"MIP of {layer.name}",
                    scale=(pixel[1], pixel[0]),
                    metadata={"ffp": report, "rotation": rot.tolist()},
                )
                self.status.setText(f"MIP {report['view_ms']:.1f} ms, added as a layer")

            def failed(error: BaseException) -> None:
                self.refine_button.setEnabled(True)
                self.status.setText(f"ffp: {error}")

            worker = create_worker(work)
            worker.returned.connect(done)
            worker.errored.connect(failed)
            worker.start()

        def closeEvent(self, event: Any) -> None:  # noqa: N802 (Qt's name)
            self._closed = True
            self._timer.stop()
            super().closeEvent(event)

    return FourierProjectionWidget


def __getattr__(name: str) -> Any:
    # The widget class needs Qt; make it on first use so that the reader works without Qt.
    if name == "FourierProjectionWidget":
        cls = _make_widget_class()
        globals()[name] = cls
        return cls
    raise AttributeError(name)
