//! The real `ffp` binary never loses an existing output: killed while it writes or renders, the
//! previous file stays byte for byte; outputs it cannot write are refused before the work.
//!
//! A process killed with SIGKILL cannot remove its temporary: at most one
//! `.<name>.ffp-tmp-<pid>-<n>` may stay beside the target, and the next write to that target
//! removes it once it is older than `ffp_io::output::STALE_AFTER` (its lock died with the
//! process).

#![cfg(unix)]
#![allow(clippy::unwrap_used, clippy::expect_used)] // test code

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant, SystemTime};

const FFP: &str = env!("CARGO_BIN_EXE_ffp");
/// The signal `Child::kill` sends on Unix.
const SIGKILL: i32 = 9;

/// A fresh folder for one test.
fn folder(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("ffp-atomic-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The temporaries of `target` in `dir`.
fn temporaries(dir: &Path, target: &str) -> Vec<PathBuf> {
    let prefix = format!(".{target}.ffp-tmp-");
    names(dir)
        .into_iter()
        .filter(|n| n.starts_with(&prefix))
        .map(|n| dir.join(n))
        .collect()
}

/// A previous output that must survive: bytes no run of ffp writes.
fn previous(path: &Path) -> Vec<u8> {
    let bytes: Vec<u8> = (0..4096u32).map(|i| (i * 7 % 251) as u8).collect();
    std::fs::write(path, &bytes).unwrap();
    bytes
}

fn ffp(args: &[&str]) -> Output {
    Command::new(FFP).args(args).output().unwrap()
}

#[test]
fn killed_while_writing_a_cine_keeps_the_previous_file() {
    let dir = folder("kill-write");
    let target = dir.join("cine.npy");
    let before = previous(&target);
    // 25 frames of 1024x1024 floats: 100 MiB to write, rendered in a fraction of a second (MPR
    // of a small volume).
    let (frames, side) = (25, 1024);
    let mut child = Command::new(FFP)
        .args(["cine", "phantom:blobs:16", "--method", "mpr"])
        .args(["--frames", &frames.to_string()])
        .args(["--size", &format!("{side}x{side}")])
        .arg("-o")
        .arg(&target)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill as soon as the temporary holds data: the write has begun and is far from done.
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("ffp ended ({status}) before it could be killed while writing");
        }
        let writing = temporaries(&dir, "cine.npy")
            .iter()
            .any(|t| std::fs::metadata(t).is_ok_and(|m| m.len() > 0));
        if writing {
            child.kill().unwrap();
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            child.kill().unwrap();
            panic!("ffp never started writing");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(SIGKILL), "{status}");
    assert!(
        std::fs::read(&target).unwrap() == before,
        "the previous file changed"
    );
    let temps = temporaries(&dir, "cine.npy");
    assert_eq!(temps.len(), 1, "{:?}", names(&dir));
    assert_eq!(names(&dir).len(), 2, "{:?}", names(&dir));
    let full = 128 + 4 * frames * side * side;
    let partial = std::fs::metadata(&temps[0]).unwrap().len();
    assert!(partial < full as u64, "the temporary is {partial} bytes");

    // The killed writer's lock is gone with it: once the temporary is old enough, the next
    // write to the same target removes it.
    let old = SystemTime::now() - ffp_io::output::STALE_AFTER - Duration::from_secs(1);
    std::fs::File::options()
        .write(true)
        .open(&temps[0])
        .unwrap()
        .set_modified(old)
        .unwrap();
    let target_arg = target.to_str().unwrap();
    let out = ffp(&[
        "cine",
        "phantom:blobs:16",
        "--method",
        "mpr",
        "--frames",
        "2",
        "--size",
        "8x4",
        "-o",
        target_arg,
    ]);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(names(&dir), ["cine.npy"]);
    let back = ffp_io::npy::read_npy_f32(&target, &ffp_core::Limits::system()).unwrap();
    assert_eq!(back.shape, vec![2, 4, 8]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn killed_while_rendering_leaves_the_previous_file_and_no_temporary() {
    let dir = folder("kill-render");
    let target = dir.join("turn.npy");
    let before = previous(&target);
    // Seconds of ray casting; killed after a few tenths.
    let mut child = Command::new(FFP)
        .args(["cine", "phantom:blobs:64", "--method", "mip"])
        .args(["--frames", "2000", "--size", "256x256", "-o"])
        .arg(&target)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "ffp ended before it could be killed while rendering"
    );
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(SIGKILL), "{status}");
    assert!(std::fs::read(&target).unwrap() == before);
    // The output is created only once the frames are rendered (the check before the rendering
    // removes its probe at once).
    assert_eq!(names(&dir), ["turn.npy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn outputs_that_cannot_be_written_are_refused_before_the_work() {
    let dir = folder("refuse");
    std::fs::create_dir(dir.join("taken.npy")).unwrap();
    let keep = dir.join("keep.npy");
    let before = previous(&keep);
    let at = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    // Requests that would render for a long time if they were not refused first.
    let long_cine = |out: &str| -> Vec<String> {
        [
            "cine",
            "phantom:blobs:64",
            "--method",
            "mip",
            "--frames",
            "2000",
            "--size",
            "256x256",
            "-o",
            out,
        ]
        .map(str::to_owned)
        .to_vec()
    };
    let missing = at("absent/c.npy");
    let folder_target = at("taken.npy");
    let png = at("c.png");
    // 100000 frames of 4096x4096 floats: a 6.7 TB .npy, more than the disk holds.
    let huge: Vec<String> = [
        "cine",
        "phantom:blobs:16",
        "--method",
        "mpr",
        "--frames",
        "100000",
        "--size",
        "4096x4096",
        "-o",
        &at("huge.npy"),
    ]
    .map(str::to_owned)
    .to_vec();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (long_cine(&missing), "does not exist"),
        (long_cine(&folder_target), "is a folder"),
        (long_cine(&png), "unknown file type"),
        (
            [
                "render",
                "phantom:blobs:16",
                "--method",
                "mip",
                "-o",
                &missing,
            ]
            .map(str::to_owned)
            .to_vec(),
            "does not exist",
        ),
        (
            ["phantom", "blobs", "--size", "16", "-o", &folder_target]
                .map(str::to_owned)
                .to_vec(),
            "is a folder",
        ),
        (
            [
                "phantom",
                "blobs",
                "--size",
                "40000x2x2",
                "-o",
                &at("v.nii"),
            ]
            .map(str::to_owned)
            .to_vec(),
            "at most 32767",
        ),
        (huge, "free on its file system"),
    ];
    for (args, expect) in &cases {
        let out = Command::new(FFP).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("ffp: error: "), "{args:?}: {err}");
    }
    assert!(std::fs::read(&keep).unwrap() == before);
    assert_eq!(names(&dir), ["keep.npy", "taken.npy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
