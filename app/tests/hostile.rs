//! Hostile requests to the `ffp` binary, as an adversarial user would make them: each must end
//! within seconds with either a finite picture (exit 0) or one clear line on standard error and a
//! non-zero exit, never a hang, a panic, an abort or a file left behind. The table holds the cases
//! of the "hostile input" issue and variants of them (other spacings, methods and sizes).

// Test helpers panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a request must give.
#[derive(Debug, Clone, Copy)]
enum Want {
    /// Exit 0 and an image of finite values (with `--json`: its `max` is a number).
    Picture,
    /// Exit 1 (the request) and a one-line error containing this text.
    Refused(&'static str),
    /// Exit 2 (the command line) and a one-line error containing this text.
    Usage(&'static str),
}

/// Every request must be answered within this (the slowest honest ones take well under a second).
const DEADLINE: Duration = Duration::from_secs(60);

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ffp-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

struct Outcome {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    elapsed: Duration,
}

/// Runs `ffp` in `dir` with a memory budget of `memory` (the env override the CLI maps to its
/// limit), killing it at the deadline.
fn run(dir: &Path, args: &[&str], memory: &str) -> Outcome {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ffp"))
        .args(args)
        .current_dir(dir)
        .env("FFP_MEMORY_LIMIT", memory)
        .env("RUST_BACKTRACE", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn ffp");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("ffp {} did not end within {DEADLINE:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Outcome {
        code: status.code(),
        stdout: reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
        elapsed: start.elapsed(),
    }
}

/// The float32 values of an `.npy` written by ffp (header, then little-endian f32).
fn npy_values(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY", "{}", path.display());
    let header_len = usize::from(u16::from_le_bytes([bytes[8], bytes[9]]));
    bytes[10 + header_len..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// Checks one request against what it must give; returns a failure message or `None`.
fn check(dir: &Path, args: &[&str], want: Want, memory: &str) -> Option<String> {
    // The output named in the case, or out.npy.
    let mut full: Vec<&str> = args.to_vec();
    let out_name = match args.iter().position(|a| *a == "-o") {
        Some(i) => args[i + 1],
        None => {
            full.extend(["-o", "out.npy"]);
            "out.npy"
        }
    };
    let out_path = dir.join(out_name);
    let _ = std::fs::remove_file(&out_path);
    let o = run(dir, &full, memory);
    let line = full.join(" ");
    let err = o.stderr.trim_end();
    if err.contains("panicked") || err.contains("memory allocation") {
        return Some(format!("{line}: crashed: {err}"));
    }
    match want {
        Want::Picture => {
            if o.code != Some(0) {
                return Some(format!("{line}: exit {:?}, want 0: {err}", o.code));
            }
            if !out_path.exists() {
                return Some(format!("{line}: wrote no {out_name}"));
            }
            if out_name.ends_with(".npy") {
                let values = npy_values(&out_path);
                if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                    return Some(format!("{line}: wrote a non-finite pixel {bad}"));
                }
            }
            if full.contains(&"--json") {
                let json = o.stdout.trim();
                if json.contains("\"max\":null") || json.contains("\"min\":null") {
                    return Some(format!("{line}: JSON has a null extremum: {json}"));
                }
            }
            None
        }
        Want::Refused(text) | Want::Usage(text) => {
            let code = if matches!(want, Want::Usage(_)) { 2 } else { 1 };
            if o.code != Some(code) {
                return Some(format!("{line}: exit {:?}, want {code}: {err}", o.code));
            }
            if err.lines().count() != 1 || !err.starts_with("ffp: error: ") {
                return Some(format!("{line}: not one error line: {err:?}"));
            }
            if err.len() > 320 {
                return Some(format!("{line}: error of {} characters: {err}", err.len()));
            }
            if !err.contains(text) {
                return Some(format!("{line}: error lacks '{text}': {err}"));
            }
            if out_path.exists() {
                return Some(format!("{line}: left {out_name} behind"));
            }
            if o.elapsed > Duration::from_secs(20) {
                return Some(format!("{line}: took {:?} to refuse", o.elapsed));
            }
            None
        }
    }
}

fn run_table(dir: &Path, table: &[(&[&str], Want)], memory: &str) {
    let failures: Vec<String> = table
        .iter()
        .filter_map(|(args, want)| check(dir, args, *want, memory))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} hostile requests failed:\n{}",
        failures.len(),
        table.len(),
        failures.join("\n")
    );
}

/// Sizes and spacings that once hung (a pixel count saturating to usize::MAX, then an endless
/// search for an FFT size) or aborted (an allocation of petabytes), and their variants.
#[test]
fn absurd_geometry_is_refused_or_rendered_never_hangs_or_aborts() {
    let dir = scratch_dir("geometry");
    let pixels = Want::Refused("pixels");
    let table: &[(&[&str], Want)] = &[
        // A tiny field of view at an explicit size: ray casting and MPR can honour it; the Fourier
        // view must cover the projected support, which at 1e-30 mm pixels no image can.
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-30",
                "--size",
                "64x64",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-30",
                "--size",
                "64x64",
                "--method",
                "mip",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-30",
                "--size",
                "64x64",
                "--method",
                "mpr",
            ],
            Want::Picture,
        ),
        // Default sizes at absurd pixels, every method.
        (
            &["render", "phantom:shepp-logan:32", "--pixel", "1e-6"],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-6",
                "--kernel",
                "linear",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-6",
                "--method",
                "mpr",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-6",
                "--method",
                "mip",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "1e-300",
                "--method",
                "sum",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--pixel",
                "5e-324",
                "--method",
                "minip",
            ],
            pixels,
        ),
        (
            &["render", "phantom:shepp-logan:32", "--pixel", "1e-5x1e-1"],
            pixels,
        ),
        // Spacings far apart in one volume: the default pixel is the smallest.
        (&["render", "phantom:shepp-logan:32:1e10x1e-30x1"], pixels),
        (
            &[
                "render",
                "phantom:shepp-logan:32:1e10x1e-30x1",
                "--method",
                "mip",
            ],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32:1e10x1e-30x1",
                "--method",
                "mpr",
            ],
            pixels,
        ),
        (&["render", "phantom:blobs:16:1e6x1e-6x1"], pixels),
        (
            &[
                "render",
                "phantom:blobs:16:1e6x1e-6x1",
                "--rot",
                "30,20,10",
                "--method",
                "mean",
            ],
            pixels,
        ),
        // A needle of a volume seen obliquely.
        (
            &["render", "phantom:blobs:1x1x1000000", "--rot", "45,30,0"],
            pixels,
        ),
        (
            &[
                "render",
                "phantom:blobs:1x1x1000000",
                "--rot",
                "45,30,0",
                "--method",
                "mip",
            ],
            pixels,
        ),
        // A huge but allowed lattice: the Fourier view widens it to cover the support.
        (
            &["render", "phantom:shepp-logan:32", "--size", "1x268435456"],
            pixels,
        ),
        (
            &["render", "phantom:shepp-logan:32", "--size", "1x268435457"],
            Want::Refused("2^28"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--size",
                "99999999999999999999",
            ],
            Want::Refused("whole number"),
        ),
        // Uniform extreme spacings render, scaled, where float32 holds the answer.
        (
            &["render", "phantom:shepp-logan:32:1e24", "--json"],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32:1e24",
                "--method",
                "sum",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &["render", "phantom:shepp-logan:32:1e-30", "--json"],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32:1e-30",
                "--method",
                "sum",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16:1e-40"],
            Want::Refused("subnormal"),
        ),
        (
            &["render", "phantom:blobs:16:1e-40", "--method", "sum"],
            Want::Refused("subnormal"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16:1e-40",
                "--method",
                "mip",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16:1e-35", "--json"],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16:1e37", "--json"],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16:1e38"],
            Want::Refused("float32"),
        ),
        (
            &["render", "phantom:blobs:16:1e38", "--method", "sum"],
            Want::Refused("float32"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16:1e38",
                "--method",
                "mean",
                "--json",
            ],
            Want::Picture,
        ),
        // Angles far from [0, 360).
        (
            &[
                "render",
                "phantom:blobs:16",
                "--rot",
                "1e300,-1e300,7e15",
                "--json",
            ],
            Want::Picture,
        ),
    ];
    run_table(&dir, table, "2G");
    // Lattices allowed but larger than the memory budget: every buffer is checked, bytes named.
    let table: &[(&[&str], Want)] = &[
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--size",
                "268435456x1",
                "--method",
                "mpr",
            ],
            Want::Refused("bytes"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--size",
                "1x268435456",
                "--method",
                "mip",
            ],
            Want::Refused("bytes"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--size",
                "16384",
                "--method",
                "sum",
            ],
            Want::Refused("bytes"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--size",
                "16384x8192",
                "--pixel",
                "0.01",
            ],
            Want::Refused("bytes"),
        ),
    ];
    run_table(&dir, table, "256M");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Ray steps: the total work of a request is bounded, not only one ray's, and a step longer than
/// the volume still gives the integral over the path inside it.
#[test]
fn ray_steps_are_bounded_and_integrate_the_path() {
    let dir = scratch_dir("steps");
    let table: &[(&[&str], Want)] = &[
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "mip",
                "--ray-step",
                "1e-6",
            ],
            Want::Refused("samples"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "1e-7",
            ],
            Want::Refused("samples"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:64",
                "--method",
                "mean",
                "--ray-step",
                "1e-5",
                "--size",
                "512",
            ],
            Want::Refused("samples"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "mip",
                "--ray-step",
                "1e39",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "1e39",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "1e308",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "mpr",
                "--slab",
                "10",
                "--ray-step",
                "1e39",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "0",
            ],
            Want::Usage("positive"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "-1",
            ],
            Want::Usage("positive"),
        ),
        (
            &[
                "render",
                "phantom:shepp-logan:32",
                "--method",
                "sum",
                "--ray-step",
                "NaN",
            ],
            Want::Usage("number"),
        ),
    ];
    run_table(&dir, table, "2G");

    // A step of 100 mm through a volume 34 mm across: every pixel is at most the largest voxel
    // times the longest chord, never that times the step.
    let o = run(
        &dir,
        &[
            "render",
            "phantom:blobs:32",
            "--method",
            "sum",
            "--ray-step",
            "100",
            "--json",
            "-o",
            "s.npy",
        ],
        "2G",
    );
    assert_eq!(o.code, Some(0), "{}", o.stderr);
    let fine = run(
        &dir,
        &[
            "render",
            "phantom:blobs:32",
            "--method",
            "sum",
            "--json",
            "-o",
            "f.npy",
        ],
        "2G",
    );
    assert_eq!(fine.code, Some(0), "{}", fine.stderr);
    let coarse = npy_values(&dir.join("s.npy"));
    let joseph = npy_values(&dir.join("f.npy"));
    let max = |v: &[f32]| v.iter().fold(0.0f32, |m, &x| m.max(x.abs()));
    // The blobs' values lie in [0, 1]; the box is 35 mm along its diagonal at most 61 mm.
    assert!(max(&coarse) <= 61.0, "step 100: max {}", max(&coarse));
    assert!(
        max(&coarse) <= 2.0 * max(&joseph),
        "{} vs {}",
        max(&coarse),
        max(&joseph)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every number on the command line is validated: NaN and infinities are refused, never turned
/// into an all-zero picture or an infinite header field.
#[test]
fn every_number_is_validated() {
    let dir = scratch_dir("numbers");
    let table: &[(&[&str], Want)] = &[
        (
            &["render", "phantom:blobs:16", "--depth-cue", "1.5"],
            Want::Refused("--depth-cue"),
        ),
        (
            &["render", "phantom:blobs:16", "--depth-cue", "NaN"],
            Want::Usage("number"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mip",
                "--depth-cue",
                "0.5",
            ],
            Want::Refused("--depth-cue"),
        ),
        (
            &["render", "phantom:blobs:16", "--light", "0,0,0"],
            Want::Refused("--light"),
        ),
        (
            &["render", "phantom:blobs:16", "--light", "1,2"],
            Want::Refused("--light"),
        ),
        (
            &["render", "phantom:blobs:16", "--shade", "-1"],
            Want::Usage("--shade"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "sum",
                "--light",
                "1,0,0",
                "--depth-cue",
                "0.5",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mip",
                "--light",
                "1,0,0",
            ],
            Want::Refused("--light"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "sum",
                "--ray-step",
                "0.5",
                "--interp",
                "cubic",
                "--shade",
                "2",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "sum",
                "--band-limit",
                "--shade",
                "1",
            ],
            Want::Refused("--band-limit"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--depth-cue",
                "0.7",
                "--light",
                "1,1,1",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "sum",
                "--depth-cue",
                "1",
            ],
            Want::Picture,
        ),
        (
            &[
                "cine",
                "phantom:blobs:16",
                "--frames",
                "3",
                "--depth-cue",
                "0.5",
                "--shade",
                "2",
            ],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16", "--background", "NaN"],
            Want::Usage("number"),
        ),
        (
            &["render", "phantom:blobs:16", "--background", "inf"],
            Want::Usage("finite"),
        ),
        (
            &["render", "phantom:blobs:16", "--threshold", "1e39"],
            Want::Usage("float32"),
        ),
        (
            &["render", "phantom:blobs:16", "--threshold", "-nan"],
            Want::Usage("number"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--depth",
                "NaN",
            ],
            Want::Usage("number"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--depth",
                "inf",
            ],
            Want::Usage("finite"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--depth",
                "-inf",
            ],
            Want::Usage("finite"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--slab",
                "inf",
            ],
            Want::Usage("finite"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--slab",
                "-2",
            ],
            Want::Usage("at least 0"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--method",
                "mpr",
                "--slab",
                "1e300",
                "--json",
            ],
            Want::Picture,
        ),
        (
            &["render", "phantom:blobs:16", "--tol", "NaN"],
            Want::Usage("number"),
        ),
        (
            &["render", "phantom:blobs:16", "--tol", "0"],
            Want::Usage("positive"),
        ),
        (
            &["render", "phantom:blobs:16", "--tol", "1e-30"],
            Want::Refused("tolerance"),
        ),
        (
            &["render", "phantom:blobs:16", "--oversample", "NaN"],
            Want::Usage("number"),
        ),
        (
            &["render", "phantom:blobs:16", "--oversample", "1e300"],
            Want::Refused("oversampling"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--kernel",
                "es",
                "--width",
                "100000",
            ],
            Want::Refused("kernel"),
        ),
        (
            &["render", "phantom:blobs:16", "--memory", "1"],
            Want::Refused("bytes"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--memory",
                "99999999999999999999G",
            ],
            Want::Refused("--memory"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--window",
                "1e308,1e308",
                "-o",
                "w.png",
            ],
            Want::Picture,
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--window",
                "1.7e308,1e308",
                "-o",
                "w.png",
            ],
            Want::Refused("--window"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--window",
                "NaN,1",
                "-o",
                "w.png",
            ],
            Want::Refused("--window"),
        ),
        (
            &[
                "render",
                "phantom:blobs:16",
                "--window",
                "0,-1",
                "-o",
                "w.png",
            ],
            Want::Refused("--window"),
        ),
        (
            &["render", "phantom:blobs:16", "--percentiles", "0,inf"],
            Want::Refused("--percentiles"),
        ),
        (
            &["render", "phantom:blobs:16", "--rot", "nan,0,0"],
            Want::Refused("--rot"),
        ),
        (
            &["render", "phantom:blobs:16", "--pixel", "inf"],
            Want::Refused("pixel"),
        ),
        (
            &["render", "phantom:blobs:16", "--pixel", "-1"],
            Want::Refused("pixel"),
        ),
        (
            &["render", "phantom:blobs:16:NaN"],
            Want::Refused("spacing"),
        ),
        (
            &["render", "phantom:blobs:16:inf"],
            Want::Refused("spacing"),
        ),
        (&["render", "phantom:blobs:0"], Want::Refused("size")),
        (
            &["render", "phantom:shepp-logan:100000"],
            Want::Refused("bytes"),
        ),
        (
            &["cine", "phantom:blobs:16", "--frames", "4", "--step", "inf"],
            Want::Usage("finite"),
        ),
        (
            &["cine", "phantom:blobs:16", "--frames", "0"],
            Want::Refused("--frames"),
        ),
        (
            &[
                "phantom",
                "blobs",
                "--size",
                "8",
                "--spacing",
                "1e39",
                "-o",
                "p.nii",
            ],
            Want::Refused("spacing"),
        ),
        (
            &[
                "phantom",
                "blobs",
                "--size",
                "8",
                "--spacing",
                "1e-50",
                "-o",
                "p.nii.gz",
            ],
            Want::Refused("spacing"),
        ),
    ];
    run_table(&dir, table, "2G");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Raw volumes of extreme values and spacings: sums that float32 cannot hold are refused with
/// the reason, values it can are rendered.
#[test]
fn extreme_values_are_refused_or_rendered_finite() {
    let dir = scratch_dir("values");
    let write = |name: &str, value: f32| {
        let bytes: Vec<u8> = (0..8 * 8 * 8).flat_map(|_| value.to_le_bytes()).collect();
        std::fs::write(dir.join(name), bytes).unwrap();
    };
    write("big.raw", 1e38);
    write("one.raw", 1.0);
    let raw = |name: &'static str, spacing: &'static str| -> Vec<&'static str> {
        vec![
            name,
            "--raw-dims",
            "8x8x8",
            "--raw-type",
            "f32",
            "--raw-spacing",
            spacing,
        ]
    };
    let big = raw("big.raw", "1");
    let far = raw("one.raw", "1e25");
    let cases: Vec<(Vec<&str>, Want)> = vec![
        (
            [&["render"][..], &big, &["--method", "sum"]].concat(),
            Want::Refused("float32"),
        ),
        (
            [&["render"][..], &big, &["--method", "ffp"]].concat(),
            Want::Refused("float32"),
        ),
        (
            [
                &["render"][..],
                &big,
                &["--method", "mpr", "--slab", "5", "--slab-mode", "sum"],
            ]
            .concat(),
            Want::Refused("float32"),
        ),
        (
            [&["render"][..], &big, &["--method", "mip", "--json"]].concat(),
            Want::Picture,
        ),
        (
            [&["render"][..], &big, &["--method", "mean", "--json"]].concat(),
            Want::Picture,
        ),
        (
            [&["render"][..], &big, &["--method", "mpr", "--json"]].concat(),
            Want::Picture,
        ),
        (
            [&["render"][..], &far, &["--method", "ffp", "--json"]].concat(),
            Want::Picture,
        ),
        (
            [&["render"][..], &far, &["--method", "sum", "--json"]].concat(),
            Want::Picture,
        ),
    ];
    let table: Vec<(&[&str], Want)> = cases.iter().map(|(a, w)| (a.as_slice(), *w)).collect();
    run_table(&dir, &table, "2G");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Fourier view of a volume at 1e24 mm spacing is the 1 mm view times 1e24 (value x mm), to
/// float precision: the scaling is exact in powers of two up to the last rounding.
#[test]
fn huge_spacings_scale_the_projection() {
    let dir = scratch_dir("scale");
    for (input, name) in [
        ("phantom:shepp-logan:32", "a.npy"),
        ("phantom:shepp-logan:32:1e24", "b.npy"),
    ] {
        let o = run(
            &dir,
            &[
                "render", input, "--rot", "30,20,10", "--size", "64", "-o", name,
            ],
            "2G",
        );
        assert_eq!(o.code, Some(0), "{}", o.stderr);
    }
    let a = npy_values(&dir.join("a.npy"));
    let b = npy_values(&dir.join("b.npy"));
    assert_eq!(a.len(), b.len());
    let norm = a.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (f64::from(*y) / 1e24 - f64::from(*x)).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(diff <= 1e-5 * norm, "relative difference {}", diff / norm);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A file whose spacing is stored as float32 (NIfTI's `pixdim`: 0.7 becomes 0.69999999) or
/// written as that float32's decimal (MetaImage, NRRD), sliced and ray-cast along an array axis at
/// its native size with pixels of exactly 0.7 mm: the edge voxels' centres land a hair outside
/// the box of centres and must still be read, not filled with the minimum or missed.
#[test]
fn float32_spacings_of_every_reader_keep_the_edge_columns() {
    let dir = scratch_dir("f32-spacing");
    let n = [12usize, 10, 3];
    // Every voxel above the minimum except one, so a filled pixel shows.
    let values: Vec<f32> = (0..n[0] * n[1] * n[2])
        .map(|i| if i == 0 { -6.0 } else { 1.0 + (i % 7) as f32 })
        .collect();
    let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    // NIfTI-1: a 348-byte header, 4 extension bytes, then the samples.
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (k, d) in [3i16, 12, 10, 3, 1, 1, 1, 1].iter().enumerate() {
        h[40 + 2 * k..42 + 2 * k].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&16i16.to_le_bytes());
    h[72..74].copy_from_slice(&32i16.to_le_bytes());
    for (k, p) in [1.0f32, 0.7, 0.7, 0.7, 1.0, 1.0, 1.0, 1.0]
        .iter()
        .enumerate()
    {
        h[76 + 4 * k..80 + 4 * k].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[112..116].copy_from_slice(&1f32.to_le_bytes());
    h[123] = 2; // xyzt_units: mm
    h[344..348].copy_from_slice(b"n+1\0");
    std::fs::write(dir.join("v.nii"), [h, data.clone()].concat()).unwrap();
    let d32 = f64::from(0.7f32);
    let meta = format!(
        "ObjectType = Image\nNDims = 3\nDimSize = 12 10 3\nElementSpacing = {d32} {d32} {d32}\nElementType = MET_FLOAT\nElementByteOrderMSB = False\nElementDataFile = LOCAL\n"
    );
    std::fs::write(
        dir.join("v.mha"),
        [meta.into_bytes(), data.clone()].concat(),
    )
    .unwrap();
    let nrrd = format!(
        "NRRD0004\ntype: float\ndimension: 3\nsizes: 12 10 3\nspacings: {d32} {d32} {d32}\nencoding: raw\nendian: little\n\n"
    );
    std::fs::write(dir.join("v.nrrd"), [nrrd.into_bytes(), data].concat()).unwrap();
    for file in ["v.nii", "v.mha", "v.nrrd"] {
        for method in ["mpr", "mip", "mean"] {
            let o = run(
                &dir,
                &[
                    "render", file, "--method", method, "--rot", "0,0,0", "--pixel", "0.7",
                    "--size", "12x10", "-o", "s.npy",
                ],
                "2G",
            );
            assert_eq!(o.code, Some(0), "{file} {method}: {}", o.stderr);
            let img = npy_values(&dir.join("s.npy"));
            // A missed ray or a filled pixel shows the minimum (-6, at voxel 0 of the first
            // slice, which neither the middle slice nor any ray's maximum or mean reaches) or,
            // for `mean`, 0.
            let bad: Vec<usize> = (0..img.len())
                .filter(|&i| img[i] <= -6.0 + 1e-3 || (method == "mean" && img[i] == 0.0))
                .collect();
            assert!(
                bad.is_empty(),
                "{file} {method}: filled or missed pixels {bad:?}"
            );
            if method == "mpr" {
                // The middle slice (depth 0 is slice 1) at the edge columns reads the voxels.
                for v in 0..10 {
                    for u in [0, 11] {
                        let want = values[u + 12 * (v + 10)];
                        let got = img[u + 12 * v];
                        assert!(
                            (got - want).abs() < 1e-3,
                            "{file} pixel ({u},{v}): {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
