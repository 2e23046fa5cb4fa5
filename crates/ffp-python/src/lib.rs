//! `ffp._ffp`, the native module of the `ffp` Python package: NumPy volumes in, NumPy images out,
//! through the library surface of `ffp-engine`. The Python layer (`python/ffp/__init__.py`)
//! re-exports these names with the package's docs; the type stubs are `python/ffp/_ffp.pyi`.
//!
//! - A float32, Fortran-ordered, aligned array becomes a [`Volume`](PyVolume) without a copy (the
//!   volume keeps a reference to it); anything else is converted once by `numpy.require`.
//! - Rendering releases the GIL. The calling thread waits for the render on a helper thread and
//!   checks Python's signals every 50 ms, so Ctrl-C cancels a long render through the engine's
//!   [`Control`] and raises `KeyboardInterrupt`.
//! - Errors become `ValueError` (bad arguments), `OSError` (files), `MemoryError` (over the
//!   memory budget, naming the bytes); nothing panics into the interpreter.

// One unsafe item: the view of a NumPy array's memory as a slice (see `NumpySamples`).
#![allow(unsafe_code)]

use std::num::NonZeroUsize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

use numpy::{PyArray1, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use ffp_core::anatomy::{AnatomicalView, PatientFrame};
use ffp_core::{Angles, CoreError, Dims, ImageLattice, Limits, Rotation, Spacing, Volume};
use ffp_engine::ct::CtGuess;
use ffp_engine::request::{FfpKernel, Interp, MethodName, SlabMode};
use ffp_engine::{
    Control, EngineError, HuDecision, MethodRequest, Renderer, Source, Spelling, View,
};
use ffp_fourier::Cue;
use ffp_io::{DataType, Endian, RawOptions, ReadOptions};

/// How often a waiting call looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

// ---------------------------------------------------------------------------------------------
// Errors

fn memory_error(e: &CoreError) -> bool {
    matches!(e, CoreError::TooMuchMemory { .. })
}

/// The Python exception of an engine error: `MemoryError` for the memory budget, `OSError` for
/// files, `KeyboardInterrupt` for a cancel, `ValueError` for everything the caller asked wrongly.
// By value, to be `map_err(py_err)`.
#[allow(clippy::needless_pass_by_value)]
fn py_err(e: EngineError) -> PyErr {
    let msg = e.to_string();
    let memory = match &e {
        EngineError::Core(c) => memory_error(c),
        EngineError::Fourier(ffp_fourier::FourierError::Core(c))
        | EngineError::Raycast(ffp_raycast::RaycastError::Core(c))
        | EngineError::Phantom(ffp_phantom::PhantomError::Core(c)) => memory_error(c),
        EngineError::Io(ffp_io::IoError::TooLarge { .. }) => true,
        _ => false,
    };
    if memory {
        return PyMemoryError::new_err(msg);
    }
    if e.is_cancel() {
        return pyo3::exceptions::PyKeyboardInterrupt::new_err(msg);
    }
    match e {
        EngineError::Io(
            ffp_io::IoError::BadArgument { .. } | ffp_io::IoError::Cancelled { .. },
        ) => PyValueError::new_err(msg),
        EngineError::Io(_) => PyOSError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

fn value_error(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}

/// `py.check_signals()` (a named function: the method itself is not general over lifetimes).
fn check_signals(py: Python<'_>) -> PyResult<()> {
    py.check_signals()
}

// ---------------------------------------------------------------------------------------------
// Running without the GIL, cancellable by Ctrl-C

/// A job for a helper thread.
type Job = Box<dyn FnOnce() + Send>;

/// Idle helper threads, each waiting on its own channel. Helpers are kept, not spawned per call:
/// a new thread starts with a new allocator arena, and a view rendered on one pays its first-touch
/// page faults again (0.6 ms a 256^3 view here).
static IDLE: Mutex<Vec<mpsc::Sender<Job>>> = Mutex::new(Vec::new());

/// Runs `job` on an idle helper thread, starting one if none is idle.
fn run_on_helper(job: Job) -> Result<(), String> {
    let idle = IDLE.lock().ok().and_then(|mut v| v.pop());
    let helper = match idle {
        Some(h) => h,
        None => {
            let (tx, rx) = mpsc::channel::<Job>();
            let me = tx.clone();
            std::thread::Builder::new()
                .name("ffp-python".into())
                .spawn(move || {
                    while let Ok(job) = rx.recv() {
                        // A panic ends the job (its result channel closes), not the helper.
                        let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                        if let Ok(mut v) = IDLE.lock() {
                            v.push(me.clone());
                        }
                    }
                })
                .map_err(|e| e.to_string())?;
            tx
        }
    };
    helper
        .send(job)
        .map_err(|_| "a helper thread is gone".to_owned())
}

/// Runs `work` on a helper thread without the GIL while this thread checks Python's signals;
/// a pending signal (Ctrl-C) cancels the work's [`Control`] and is raised once the work stops.
fn run_detached<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&Control) -> Result<T, EngineError> + Send + 'static,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let control = Control::none().with_cancel_flag(Arc::clone(&flag));
    let (done, finished) = mpsc::sync_channel::<Result<T, EngineError>>(1);
    let outcome = py.detach(move || {
        let job: Job = Box::new(move || {
            let _ = done.send(work(&control));
        });
        if let Err(e) = run_on_helper(job) {
            return (
                None,
                Some(PyRuntimeError::new_err(format!(
                    "cannot start a render thread: {e}"
                ))),
            );
        }
        let mut signal = None;
        loop {
            match finished.recv_timeout(SIGNAL_POLL) {
                Ok(result) => return (Some(result), signal),
                Err(mpsc::RecvTimeoutError::Disconnected) => return (None, signal),
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if signal.is_none()
                        && let Err(e) = Python::attach(check_signals)
                    {
                        flag.store(true, Ordering::Relaxed);
                        signal = Some(e);
                    }
                }
            }
        }
    });
    match outcome {
        (_, Some(e)) => Err(e),
        (Some(result), None) => result.map_err(py_err),
        (None, None) => Err(PyRuntimeError::new_err(
            "ffp: internal error: the render thread panicked (please report it)",
        )),
    }
}

// ---------------------------------------------------------------------------------------------
// Volumes

/// A float32, Fortran-ordered, aligned NumPy array lent to a [`Volume`] without a copy.
struct NumpySamples {
    /// Keeps the array (and so its buffer) alive.
    _owner: Py<PyAny>,
    ptr: *const f32,
    len: usize,
}

// SAFETY: the pointer is the data buffer of the array `_owner` keeps alive, which NumPy neither
// moves nor frees while a reference exists (`resize` refuses referenced arrays); the slice is only
// read. `Py<PyAny>` is Send and Sync.
unsafe impl Send for NumpySamples {}
// SAFETY: as for Send: shared reads of memory that lives as long as `self`.
unsafe impl Sync for NumpySamples {}

impl AsRef<[f32]> for NumpySamples {
    fn as_ref(&self) -> &[f32] {
        // SAFETY: `ptr` points at `len` initialized, aligned f32 values (checked when made: the
        // array is float32, aligned and contiguous) owned by `_owner`, which outlives `self`.
        unsafe { std::slice::from_raw_parts(self.ptr, self.len) }
    }
}

/// A 3D volume: `array[i1, i2, i3]` (nibabel's order: the first index is the fastest in the
/// file) with voxel `spacing` in mm. NaN marks missing voxels; infinite values are refused.
///
/// A float32 Fortran-ordered array is used without a copy (writing to it afterwards changes the
/// volume, as `torch.from_numpy` does); any other real array is converted once to one.
#[pyclass(frozen, name = "Volume", module = "ffp")]
struct PyVolume {
    volume: Arc<Volume<f32>>,
    array: Py<PyAny>,
    info: String,
}

fn spacing_of(spacing: Option<&Bound<'_, PyAny>>) -> PyResult<[f64; 3]> {
    let Some(s) = spacing else {
        return Ok([1.0; 3]);
    };
    if let Ok(d) = s.extract::<f64>() {
        return Ok([d; 3]);
    }
    s.extract::<[f64; 3]>()
        .map_err(|_| value_error("spacing must be three numbers (mm) or one"))
}

impl PyVolume {
    /// Wraps `array` (any real array) after converting it to float32 Fortran order if needed.
    fn from_array(
        py: Python<'_>,
        array: &Bound<'_, PyAny>,
        spacing: [f64; 3],
        info: &serde_json::Value,
    ) -> PyResult<Self> {
        let np = py.import("numpy")?;
        if np
            .getattr("iscomplexobj")?
            .call1((array,))?
            .extract::<bool>()?
        {
            return Err(PyTypeError::new_err(
                "a volume holds real values; this array is complex (take .real or abs() first)",
            ));
        }
        let kwargs = PyDict::new(py);
        kwargs.set_item("dtype", "float32")?;
        kwargs.set_item("requirements", ("F_CONTIGUOUS", "ALIGNED"))?;
        let converted = np
            .getattr("require")?
            .call((array,), Some(&kwargs))
            .map_err(|e| PyTypeError::new_err(format!("cannot read the array as float32: {e}")))?;
        let arr = converted.cast::<PyArray3<f32>>().map_err(|_| {
            let ndim = converted
                .getattr("ndim")
                .and_then(|n| n.extract::<usize>())
                .unwrap_or(0);
            value_error(format!(
                "a volume is a 3D array; this one has {ndim} dimensions"
            ))
        })?;
        if !(arr.is_fortran_contiguous() && arr.is_aligned()) {
            return Err(PyRuntimeError::new_err(
                "numpy.require returned an array that is not Fortran-contiguous and aligned",
            ));
        }
        let shape = arr.shape();
        let dims =
            Dims::new([shape[0], shape[1], shape[2]]).map_err(|e| value_error(e.to_string()))?;
        let spacing = Spacing::new(spacing).map_err(|e| value_error(e.to_string()))?;
        let samples = NumpySamples {
            _owner: converted.clone().unbind(),
            ptr: arr.data().cast_const(),
            len: dims.len(),
        };
        let volume = Volume::from_shared(dims, spacing, Arc::new(samples))
            .map_err(|e| value_error(e.to_string()))?;
        Ok(Self {
            volume: Arc::new(volume),
            array: converted.unbind(),
            info: info.to_string(),
        })
    }
}

#[pymethods]
impl PyVolume {
    #[new]
    #[pyo3(signature = (array, spacing = None))]
    fn new(
        py: Python<'_>,
        array: &Bound<'_, PyAny>,
        spacing: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let dtype = array
            .getattr("dtype")
            .and_then(|d| d.str().map(|s| s.to_string()))
            .unwrap_or_else(|_| "unknown".to_owned());
        let info = serde_json::json!({"format": "array", "source": "array", "dtype": dtype});
        Self::from_array(py, array, spacing_of(spacing)?, &info)
    }

    /// The samples: a float32 Fortran-ordered array of shape `(n1, n2, n3)`.
    #[getter]
    fn array(&self, py: Python<'_>) -> Py<PyAny> {
        self.array.clone_ref(py)
    }

    /// Voxel spacing `(d1, d2, d3)` in mm.
    #[getter]
    fn spacing(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.volume.spacing().mm();
        (a, b, c)
    }

    /// `(n1, n2, n3)`.
    #[getter]
    fn shape(&self) -> (usize, usize, usize) {
        let [a, b, c] = self.volume.dims().get();
        (a, b, c)
    }

    /// What is known of the volume: `format`, `source`, `dtype` (as stored), and for files
    /// `orientation` (the affine, or None), `notes`, `range`, `nan_count`, `load_ms`.
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.info)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let this = slf.get();
        let args = (this.array.clone_ref(py), this.spacing());
        PyTuple::new(
            py,
            [
                slf.get_type().into_any(),
                args.into_pyobject(py)?.into_any(),
            ],
        )
    }

    fn __repr__(&self) -> String {
        let [a, b, c] = self.volume.dims().get();
        let [d, e, f] = self.volume.spacing().mm();
        format!("ffp.Volume(shape=({a}, {b}, {c}), spacing=({d}, {e}, {f}) mm)")
    }
}

impl PyVolume {
    /// The rotation of an anatomical view: from the affine of a volume read in RAS+ order
    /// (`ffp.read(path, ras=True)`), or the array axes taken as RAS+ for a volume without one.
    fn anatomical(&self, view: AnatomicalView) -> PyResult<Rotation> {
        let info: serde_json::Value = serde_json::from_str(&self.info).unwrap_or_default();
        let affine: Option<[[f64; 4]; 4]> =
            serde_json::from_value(info["orientation"].clone()).unwrap_or(None);
        let frame = match affine {
            Some(a) => PatientFrame::from_affine(&a).map_err(|e| value_error(e.to_string()))?,
            None => PatientFrame::identity(),
        };
        if !frame.to_ras().is_identity() {
            return Err(value_error(format!(
                "the volume is stored {}: read it with ffp.read(path, ras=True) for anatomical \
                 views (the same picture however the file stores the anatomy)",
                frame.code()
            )));
        }
        frame.rotation(view).map_err(|e| value_error(e.to_string()))
    }
}

fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.getattr("loads")?.call1((text,))
}

fn limits_of(memory_limit: Option<&Bound<'_, PyAny>>, threads: Option<usize>) -> PyResult<Limits> {
    let mut limits = Limits::system();
    if let Some(m) = memory_limit {
        limits = limits.with_memory(bytes_of(m, "memory_limit")?);
    }
    if let Some(t) = threads {
        let n = NonZeroUsize::new(t).ok_or_else(|| value_error("threads must be at least 1"))?;
        limits = limits.with_threads(Some(n));
    }
    Ok(limits)
}

fn bytes_of(value: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    if let Ok(n) = value.extract::<u64>() {
        return Ok(n);
    }
    let text: String = value
        .extract()
        .map_err(|_| value_error(format!("{name} must be a byte count (an int or '3G')")))?;
    ffp_core::memory::parse_bytes(&text)
        .ok_or_else(|| value_error(format!("{name} '{text}' is not a byte count")))
}

/// Reads a volume file (NIfTI, NRRD, MetaImage, TIFF stacks), a DICOM or TIFF-slice folder, an
/// OME-Zarr store, or a built-in phantom (`phantom:NAME[:SIZE[:SPACING]]`); `channel` and `time`
/// pick one of a multi-channel or time-lapse file, `level` a resolution level of an OME-Zarr
/// pyramid (default: the finest that fits `memory_limit`); `ras=True` puts a patient scan in its
/// closest RAS+ order (axes reversed or exchanged, no resampling), which anatomical views
/// (`rot="anterior"`) need.
#[pyfunction]
#[pyo3(signature = (
    path, *, raw_dims = None, raw_type = None, raw_spacing = None, raw_endian = "little",
    raw_header_bytes = 0, series = None, channel = None, time = None, level = None,
    allow_outside_data = false, memory_limit = None, ras = false
))]
#[allow(clippy::too_many_arguments)]
fn read(
    py: Python<'_>,
    path: &Bound<'_, PyAny>,
    raw_dims: Option<[usize; 3]>,
    raw_type: Option<&str>,
    raw_spacing: Option<&Bound<'_, PyAny>>,
    raw_endian: &str,
    raw_header_bytes: u64,
    series: Option<String>,
    channel: Option<usize>,
    time: Option<usize>,
    level: Option<usize>,
    allow_outside_data: bool,
    memory_limit: Option<&Bound<'_, PyAny>>,
    ras: bool,
) -> PyResult<PyVolume> {
    let text: String = py
        .import("os")?
        .getattr("fspath")?
        .call1((path,))?
        .extract()
        .map_err(|_| PyTypeError::new_err("path must be a str or os.PathLike"))?;
    let raw = match (raw_dims, raw_type) {
        (None, None) if raw_spacing.is_none() => None,
        (Some(dims), Some(t)) => Some(RawOptions {
            dims,
            dtype: DataType::parse(t).ok_or_else(|| {
                value_error(format!(
                    "unknown raw_type '{t}' (u8, i8, u16, i16, u32, i32, f32, f64)"
                ))
            })?,
            spacing_mm: spacing_of(raw_spacing)?,
            endian: match raw_endian {
                "little" | "le" => Endian::Little,
                "big" | "be" => Endian::Big,
                other => {
                    return Err(value_error(format!(
                        "raw_endian '{other}' must be little or big"
                    )));
                }
            },
            header_bytes: raw_header_bytes,
        }),
        _ => return Err(value_error("a raw file needs raw_dims and raw_type")),
    };
    let options = ReadOptions {
        raw,
        series,
        channel,
        time,
        level,
        allow_outside_data,
        limits: limits_of(memory_limit, None)?,
    };
    let source = Source::parse(&text);
    let limits = options.limits;
    let (loaded, storage) = run_detached(py, move |control| {
        let mut loaded = source.load(&options, control)?;
        let storage = match loaded.patient_frame()? {
            (frame, false) => Some(frame.code()),
            (_, true) => None,
        };
        if ras {
            loaded.to_ras(&limits)?;
        }
        Ok((loaded, storage))
    })?;
    let info = serde_json::json!({
        "storage": storage,
        "format": loaded.format,
        "source": loaded.source.label(),
        "dtype": loaded.dtype,
        "orientation": loaded.orientation,
        "ct": {"is_ct": loaded.ct.is_ct, "why": loaded.ct.why},
        "notes": loaded.notes,
        "range": loaded.range,
        "nan_count": loaded.nan_count,
        "load_ms": loaded.load_ms,
    });
    let spacing = loaded.volume.spacing().mm();
    let dims = loaded.volume.dims().get();
    // The reader's vector becomes the NumPy array's buffer (no copy), then the volume's.
    let data = Arc::try_unwrap(loaded.volume)
        .map_or_else(|shared| shared.data().to_vec(), Volume::into_data);
    let flat = PyArray1::from_vec(py, data);
    let array = flat.reshape_with_order(dims, numpy::npyffi::NPY_ORDER::NPY_FORTRANORDER)?;
    array.call_method1("setflags", (false,))?;
    PyVolume::from_array(py, array.as_any(), spacing, &info)
}

// ---------------------------------------------------------------------------------------------
// Renderers

/// Rotation from `(alpha, beta, gamma)` degrees or a 3x3 matrix whose rows are r1, r2, r3.
fn rotation_of(rot: &Bound<'_, PyAny>, volume: &PyVolume) -> PyResult<(Rotation, Option<Angles>)> {
    if let Ok(name) = rot.extract::<String>() {
        let view = AnatomicalView::parse(&name).ok_or_else(|| {
            value_error(format!(
                "rot '{name}' is not a view: anterior, posterior, left, right, superior, inferior"
            ))
        })?;
        let rotation = volume.anatomical(view)?;
        return Ok((rotation, Some(ffp_core::geometry::angles_of(&rotation))));
    }
    if let Ok([a, b, c]) = rot.extract::<[f64; 3]>() {
        let angles = Angles::new(a, b, c).map_err(|e| value_error(e.to_string()))?;
        return Ok((Rotation::from_angles(angles), Some(angles)));
    }
    let rows: [[f64; 3]; 3] = rot.extract().map_err(|_| {
        value_error(
            "rot must be three angles (alpha, beta, gamma) in degrees, a 3x3 rotation matrix or \
             a view ('anterior', ...)",
        )
    })?;
    let rotation = Rotation::from_rows(rows).map_err(|e| value_error(e.to_string()))?;
    Ok((rotation, None))
}

fn pair_of<T: for<'a, 'py> FromPyObjectOwned<'py> + Copy>(
    value: Option<&Bound<'_, PyAny>>,
    name: &str,
) -> PyResult<Option<[T; 2]>> {
    let Some(v) = value else {
        return Ok(None);
    };
    if let Ok(x) = v.extract::<T>() {
        return Ok(Some([x, x]));
    }
    v.extract::<[T; 2]>()
        .map(Some)
        .map_err(|_| value_error(format!("{name} must be two numbers or one")))
}

/// The engine's renderer behind a [`PyRenderer`], on a helper thread.
fn lock_engine(
    shared: &Mutex<Renderer>,
) -> Result<std::sync::MutexGuard<'_, Renderer>, EngineError> {
    shared
        .lock()
        .map_err(|_| EngineError::Request("this renderer failed in another thread".into()))
}

/// One view rendered by [`PyRenderer::render_one`].
struct Rendered {
    view: View,
    angles: Option<Angles>,
    /// Row-major pixels.
    data: Vec<f32>,
    report: ffp_engine::ViewReport,
    /// Wall time of the engine's `render_with` call, ms, timed in Rust.
    engine_ms: f64,
}

/// The last render of a [`PyRenderer`].
enum Last {
    /// One view: its report and geometry, and the array it returned (whose statistics are the
    /// account's `image`).
    View {
        report: ffp_engine::ViewReport,
        lattice: ImageLattice,
        angles: Option<Angles>,
        depth: f64,
        image: Py<PyAny>,
    },
    /// A stack: each view's time.
    Stack {
        times: Vec<f64>,
        lattice: ImageLattice,
        angles: Option<Angles>,
    },
}

/// Prepares once for a volume and method (the spectrum, or the ray caster's bricks), then
/// renders any view.
#[pyclass(frozen, name = "Renderer", module = "ffp")]
struct PyRenderer {
    renderer: Arc<Mutex<Renderer>>,
    volume: Py<PyVolume>,
    method: String,
    /// What the last render did; its JSON account is built when read, not on every render.
    last: Mutex<Option<Last>>,
    /// The volume's `source` (the report's `input`).
    input: String,
    /// The depth cue and light of every view.
    cue: Cue,
    /// Whether Hounsfield units are mapped to attenuation, and why.
    hu: HuDecision,
}

impl PyRenderer {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, Renderer>> {
        lock_engine(&self.renderer).map_err(py_err)
    }

    /// Renders one view on a helper thread.
    fn render_one(
        &self,
        py: Python<'_>,
        rot: &Bound<'_, PyAny>,
        size: Option<&Bound<'_, PyAny>>,
        pixel: Option<&Bound<'_, PyAny>>,
        depth: f64,
    ) -> PyResult<Rendered> {
        let (views, angles) = self.views(py, std::slice::from_ref(rot), size, pixel, depth)?;
        let view = views[0];
        let shared = Arc::clone(&self.renderer);
        let (data, report, ms) = run_detached(py, move |control| {
            let mut renderer = lock_engine(&shared)?;
            let start = std::time::Instant::now();
            let image = renderer.render_with(&view, control)?;
            let ms = start.elapsed().as_secs_f64() * 1e3;
            Ok((image.data, image.report, ms))
        })?;
        Ok(Rendered {
            view,
            angles,
            data,
            report,
            engine_ms: ms,
        })
    }

    fn views(
        &self,
        py: Python<'_>,
        rots: &[Bound<'_, PyAny>],
        size: Option<&Bound<'_, PyAny>>,
        pixel: Option<&Bound<'_, PyAny>>,
        depth: f64,
    ) -> PyResult<(Vec<View>, Option<Angles>)> {
        let parsed = rots
            .iter()
            .map(|r| rotation_of(r, self.volume.get()))
            .collect::<PyResult<Vec<_>>>()?;
        let rotations: Vec<Rotation> = parsed.iter().map(|p| p.0).collect();
        let size = pair_of::<usize>(size, "size")?;
        let pixel = pair_of::<f64>(pixel, "pixel")?;
        if !depth.is_finite() {
            return Err(value_error(format!("depth {depth} must be finite")));
        }
        let volume = Arc::clone(&self.volume.get().volume);
        let lattice: ImageLattice = py
            .detach(|| ffp_engine::lattice_for(&volume, &rotations, size, pixel))
            .map_err(py_err)?;
        let views = rotations
            .iter()
            .map(|&r| View::new(r, lattice).at_depth(depth).with_cue(self.cue))
            .collect();
        Ok((views, parsed.first().and_then(|p| p.1)))
    }
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (
        volume, method = "ffp", *, tol = None, kernel = None, width = None, oversample = None,
        no_deapodize = false, no_crop = false, threshold = None, background = None, hu = None,
        memory = None, interp = "linear", slab = None, slab_mode = "mip", ray_step = None,
        band_limit = false, no_skip = false, depth_cue = None, light = None, shade = None,
        threads = None, memory_limit = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        volume: Py<PyVolume>,
        method: &str,
        tol: Option<f64>,
        kernel: Option<&str>,
        width: Option<usize>,
        oversample: Option<f64>,
        no_deapodize: bool,
        no_crop: bool,
        threshold: Option<f32>,
        background: Option<f32>,
        hu: Option<bool>,
        memory: Option<&Bound<'_, PyAny>>,
        interp: &str,
        slab: Option<f64>,
        slab_mode: &str,
        ray_step: Option<f64>,
        band_limit: bool,
        no_skip: bool,
        depth_cue: Option<f64>,
        light: Option<(f64, f64, f64)>,
        shade: Option<f64>,
        threads: Option<usize>,
        memory_limit: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let request = MethodRequest {
            method: method.parse::<MethodName>().map_err(py_err)?,
            tol,
            kernel: kernel
                .map(str::parse::<FfpKernel>)
                .transpose()
                .map_err(py_err)?,
            width,
            oversample,
            no_deapodize,
            no_crop,
            threshold,
            background,
            hu: hu == Some(true),
            no_hu: hu == Some(false),
            memory: memory.map(|m| bytes_of(m, "memory")).transpose()?,
            interp: interp.parse::<Interp>().map_err(py_err)?,
            slab,
            slab_mode: slab_mode.parse::<SlabMode>().map_err(py_err)?,
            ray_step,
            band_limit,
            no_skip,
            depth_cue,
            light: light.map(|(a, b, c)| [a, b, c]),
            shade,
        };
        let limits = limits_of(memory_limit, threads)?;
        let info: serde_json::Value = serde_json::from_str(&volume.get().info).unwrap_or_default();
        // A volume read from a CT file maps HU to attenuation for transparent methods unless
        // `hu=False`; an array made in Python is taken as it is.
        let ct = CtGuess {
            is_ct: info["ct"]["is_ct"].as_bool().unwrap_or(false),
            why: info["ct"]["why"]
                .as_str()
                .unwrap_or("an array: its values are taken as they are")
                .to_owned(),
        };
        let (request, hu) = request.for_volume(&ct);
        request.method(0.0, Spelling::Python).map_err(py_err)?;
        let cue = request
            .cue(volume.get().volume.spacing().min_mm(), Spelling::Python)
            .map_err(py_err)?;
        let name = request.method.name().to_owned();
        let input = info
            .get("source")
            .and_then(|s| s.as_str())
            .unwrap_or("array")
            .to_owned();
        let shared = Arc::clone(&volume.get().volume);
        let renderer = run_detached(py, move |control| {
            Renderer::prepare_request(shared, &request, 0.0, Spelling::Python, &limits, control)
        })?;
        Ok(Self {
            renderer: Arc::new(Mutex::new(renderer)),
            volume,
            method: name,
            last: Mutex::new(None),
            input,
            cue,
            hu,
        })
    }

    /// Renders one view: a float32 array of shape `(M2, M1)`, exactly `ffp render -o x.npy`.
    #[pyo3(signature = (rot = None, *, size = None, pixel = None, depth = 0.0))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        rot: Option<&Bound<'py, PyAny>>,
        size: Option<&Bound<'py, PyAny>>,
        pixel: Option<&Bound<'py, PyAny>>,
        depth: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let zero = (0.0f64, 0.0f64, 0.0f64).into_pyobject(py)?.into_any();
        let rot = rot.cloned().unwrap_or(zero);
        let Rendered {
            view,
            angles,
            data,
            report,
            ..
        } = self.render_one(py, &rot, size, pixel, depth)?;
        let [m1, m2] = view.lattice.size();
        let array = PyArray1::from_vec(py, data).reshape([m2, m1])?.into_any();
        *self
            .last
            .lock()
            .map_err(|_| PyRuntimeError::new_err("poisoned"))? = Some(Last::View {
            report,
            lattice: view.lattice,
            angles,
            depth,
            image: array.clone().unbind(),
        });
        Ok(array)
    }

    /// For the benchmark of Python's overhead: renders the view as `render` does but returns only
    /// the wall time, ms, of the engine's `Renderer::render_with` call (timed in Rust on the
    /// helper thread), the cost a Rust caller pays for the same image.
    #[pyo3(signature = (rot, *, size = None, pixel = None, depth = 0.0))]
    fn _engine_render_ms(
        &self,
        py: Python<'_>,
        rot: &Bound<'_, PyAny>,
        size: Option<&Bound<'_, PyAny>>,
        pixel: Option<&Bound<'_, PyAny>>,
        depth: f64,
    ) -> PyResult<f64> {
        Ok(self.render_one(py, rot, size, pixel, depth)?.engine_ms)
    }

    /// Renders several views on one lattice: a float32 array of shape `(K, M2, M1)`, exactly
    /// `ffp cine -o x.npy` for the same rotations.
    #[pyo3(signature = (rots, *, size = None, pixel = None, depth = 0.0))]
    fn render_many<'py>(
        &self,
        py: Python<'py>,
        rots: &Bound<'py, PyAny>,
        size: Option<&Bound<'py, PyAny>>,
        pixel: Option<&Bound<'py, PyAny>>,
        depth: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let rots: Vec<Bound<'py, PyAny>> = rots
            .try_iter()?
            .collect::<PyResult<_>>()
            .map_err(|_| value_error("rots must be an iterable of rotations"))?;
        if rots.is_empty() {
            return Err(value_error("rots is empty: give at least one rotation"));
        }
        let (views, angles) = self.views(py, &rots, size, pixel, depth)?;
        let lattice = views[0].lattice;
        let shared = Arc::clone(&self.renderer);
        let count = views.len();
        let (data, report) = run_detached(py, move |control| {
            let mut renderer = lock_engine(&shared)?;
            let per = lattice.len();
            let total = per
                .checked_mul(views.len())
                .ok_or_else(|| EngineError::Request("the stack's size overflows".to_owned()))?;
            let mut data = renderer
                .limits()
                .alloc_zeroed_f32("the stack of views", total)?;
            let mut times = Vec::with_capacity(views.len());
            for (k, (view, out)) in views.iter().zip(data.chunks_exact_mut(per)).enumerate() {
                let r = renderer.render_into(view, out, &control.part(k, views.len()))?;
                times.push(r.view_ms);
            }
            Ok((data, times))
        })?;
        *self
            .last
            .lock()
            .map_err(|_| PyRuntimeError::new_err("poisoned"))? = Some(Last::Stack {
            times: report,
            lattice,
            angles,
        });
        let [m1, m2] = lattice.size();
        Ok(PyArray1::from_vec(py, data)
            .reshape([count, m2, m1])?
            .into_any())
    }

    /// The account of the last render as a dict, with the keys of the command line's `--json`
    /// (None before the first render). A single view's `image` statistics are those of the
    /// array it returned, computed now.
    #[getter]
    fn last_report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let last = self
            .last
            .lock()
            .map_err(|_| PyRuntimeError::new_err("poisoned"))?;
        let Some(last) = last.as_ref() else {
            return Ok(py.None().into_bound(py));
        };
        let renderer = self.lock()?;
        let report = match last {
            Last::View {
                report,
                lattice,
                angles,
                depth,
                image,
            } => {
                let mut m = ffp_engine::json::view_account(
                    &renderer,
                    &self.method,
                    &self.input,
                    *angles,
                    *depth,
                    lattice,
                    report,
                );
                let image = image.bind(py).cast::<numpy::PyArray2<f32>>()?.readonly();
                let pixels = image
                    .as_slice()
                    .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
                m.insert("image".into(), ffp_engine::json::image_stats(pixels));
                m
            }
            Last::Stack {
                times,
                lattice,
                angles,
            } => ffp_engine::json::stack(
                &renderer,
                &self.method,
                &self.input,
                *angles,
                lattice,
                times,
                &self.cue,
            ),
        };
        drop(renderer);
        let mut report = report;
        report.insert(
            "hu".into(),
            serde_json::json!({"on": self.hu.on, "why": self.hu.why}),
        );
        json_to_py(py, &serde_json::Value::Object(report).to_string())
    }

    /// What preparation did (the `prepare` object of `--json`) and its time, ms.
    #[getter]
    fn prepare_report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let renderer = self.lock()?;
        let text = serde_json::json!({
            "method": self.method,
            "prepare_ms": renderer.prepare_report().prepare_ms,
            "prepare": ffp_engine::json::prepare(&renderer),
        })
        .to_string();
        drop(renderer);
        json_to_py(py, &text)
    }

    /// The method's name (`ffp`, `sum`, `mip`, `minip`, `mean`, `mpr`).
    #[getter]
    fn method(&self) -> String {
        self.method.clone()
    }

    /// The volume this renderer was prepared for.
    #[getter]
    fn volume(&self, py: Python<'_>) -> Py<PyVolume> {
        self.volume.clone_ref(py)
    }

    fn __repr__(&self) -> String {
        format!("ffp.Renderer(method='{}')", self.method)
    }
}

/// The lattice `render_many` would use: `(size, pixel)` for these rotations, so that a batch
/// split over workers renders every part on the same pixels.
#[pyfunction]
#[pyo3(signature = (volume, rots, *, size = None, pixel = None))]
fn lattice<'py>(
    py: Python<'py>,
    volume: &Bound<'py, PyVolume>,
    rots: &Bound<'py, PyAny>,
    size: Option<&Bound<'py, PyAny>>,
    pixel: Option<&Bound<'py, PyAny>>,
) -> PyResult<((usize, usize), (f64, f64))> {
    let rotations = rots
        .try_iter()?
        .map(|r| r.and_then(|r| rotation_of(&r, volume.get())).map(|p| p.0))
        .collect::<PyResult<Vec<_>>>()?;
    let size = pair_of::<usize>(size, "size")?;
    let pixel = pair_of::<f64>(pixel, "pixel")?;
    let v = Arc::clone(&volume.get().volume);
    let l = py
        .detach(|| ffp_engine::lattice_for(&v, &rotations, size, pixel))
        .map_err(py_err)?;
    let ([m1, m2], [p1, p2]) = (l.size(), l.pixel_mm());
    Ok(((m1, m2), (p1, p2)))
}

/// The native part of the `ffp` package.
#[pymodule]
fn _ffp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVolume>()?;
    m.add_class::<PyRenderer>()?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(lattice, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
