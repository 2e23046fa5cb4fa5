//! The OME-Zarr reader beyond the fixtures' values (those are in `fixtures.rs`): the level rule
//! and its errors, selections, progress and cancellation per chunk, and that the metadata alone
//! describes a store.

// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use ffp_core::{Control, Limits};
use ffp_io::{IoError, ReadOptions, read_volume};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/fixtures")
        .join(name)
}

fn with_memory(bytes: u64) -> ReadOptions {
    ReadOptions {
        limits: Limits::system().with_memory(bytes),
        ..ReadOptions::default()
    }
}

fn error(path: &Path, opts: &ReadOptions) -> IoError {
    match read_volume(path, opts, &Control::none()) {
        Ok(v) => panic!("{} read as {}", path.display(), v.volume.dims()),
        Err(e) => e,
    }
}

#[test]
fn the_default_level_is_the_finest_within_the_budget() {
    let store = fixture("zarr_v05_sharded_u8.zarr");
    // Level k needs its f32 volume and two decoded shards of 4 x 6 x 6 bytes (288).
    let need = [
        5 * 6 * 7 * 4 + 288,
        3 * 3 * 4 * 4 + 288,
        2 * 2 * 2 * 4 + 288,
    ];
    for (budget, want) in [
        (need[0], 0),
        (need[0] - 1, 1),
        (need[1], 1),
        (need[1] - 1, 2),
    ] {
        let info = ffp_io::zarr::describe(&store, &with_memory(budget)).unwrap();
        assert_eq!(info.level, want, "budget {budget}: {:?}", info.notes);
        let v = read_volume(&store, &with_memory(budget), &Control::none()).unwrap();
        assert_eq!(v.volume.dims().get(), info.levels[want].dims);
        let note = v.notes.iter().find(|n| n.starts_with("level ")).unwrap();
        assert!(note.starts_with(&format!("level {want} of 3")), "{note}");
    }
    // No level fits: the coarsest's bytes are named.
    let e = error(&store, &with_memory(need[2] - 1));
    assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("level 2 of 3") && msg.contains("320"), "{msg}");
}

#[test]
fn an_explicit_level_is_checked() {
    let store = fixture("zarr_v05_sharded_u8.zarr");
    let asked = |level, memory| ReadOptions {
        level: Some(level),
        ..with_memory(memory)
    };
    let e = error(&store, &asked(3, 1 << 30));
    assert!(matches!(e, IoError::BadArgument { .. }), "{e}");
    assert!(
        e.to_string()
            .ends_with("level 3 does not exist: the store has 3 levels (0 to 2)"),
        "{e}"
    );
    let e = error(&store, &asked(0, 1000));
    assert!(matches!(e, IoError::TooLarge { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("level 0 of 3") && msg.contains("1128") && !msg.contains('\n'),
        "{msg}"
    );
    let v = read_volume(&store, &asked(2, 1 << 30), &Control::none()).unwrap();
    assert_eq!(v.volume.dims().get(), [2, 2, 2]);
    assert!(
        v.notes.iter().any(|n| n == "level 2 of 3 (asked for)"),
        "{:?}",
        v.notes
    );
}

#[test]
fn selections_outside_the_store_are_the_callers_error() {
    let store = fixture("zarr_v04_blosc_i16_tczyx.zarr");
    for (opts, want) in [
        (
            ReadOptions {
                channel: Some(3),
                ..ReadOptions::default()
            },
            "channel 3 does not exist: the store has 3 channels (0 to 2)",
        ),
        (
            ReadOptions {
                time: Some(2),
                ..ReadOptions::default()
            },
            "time point 2 does not exist: the store has 2 time points (0 to 1)",
        ),
        (
            ReadOptions {
                series: Some("labels".to_owned()),
                ..ReadOptions::default()
            },
            "no multiscales image 'labels'",
        ),
    ] {
        let e = error(&store, &opts);
        assert!(matches!(e, IoError::BadArgument { .. }), "{e}");
        assert!(e.to_string().contains(want), "{e}");
    }
}

#[test]
fn progress_is_reported_per_chunk_and_cancel_stops_the_read() {
    // Level 0, channel 0, time 0: chunks (1, 1, 4, 3, 3) over (7, 6, 5) are 2 x 2 x 2 = 8.
    let store = fixture("zarr_v04_blosc_i16_tczyx.zarr");
    let calls = Arc::new(AtomicUsize::new(0));
    let control = Control::with_progress({
        let calls = Arc::clone(&calls);
        move |_| {
            calls.fetch_add(1, Ordering::Relaxed);
        }
    });
    read_volume(&store, &ReadOptions::default(), &control).unwrap();
    assert_eq!(calls.load(Ordering::Relaxed), 1 + 8);
    let control = Control::none();
    control.cancel();
    let e = read_volume(&store, &ReadOptions::default(), &control).unwrap_err();
    assert!(matches!(e, IoError::Cancelled { .. }), "{e}");
}

/// Copies a store, leaving out its chunks (the files not named like metadata).
fn copy_metadata(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        if e.file_type().unwrap().is_dir() {
            copy_metadata(&e.path(), &to.join(&name));
        } else if [".zattrs", ".zgroup", ".zarray", "zarr.json"].contains(&name.as_str()) {
            std::fs::copy(e.path(), to.join(&name)).unwrap();
        }
    }
}

#[test]
fn the_metadata_alone_describes_a_store() {
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("ffp-io-zarr-metadata");
    let _ = std::fs::remove_dir_all(&scratch);
    for name in ["zarr_v04_zstd_u16.zarr", "zarr_v05_sharded_u8.zarr"] {
        let full = ffp_io::zarr::describe(&fixture(name), &ReadOptions::default()).unwrap();
        let bare = scratch.join(name);
        copy_metadata(&fixture(name), &bare);
        let info = ffp_io::zarr::describe(&bare, &ReadOptions::default()).unwrap();
        assert_eq!(info, full, "{name}");
        // Reading the voxels of such a store gives the fill value (0) everywhere.
        let v = read_volume(&bare, &ReadOptions::default(), &Control::none()).unwrap();
        assert!(v.volume.data().iter().all(|&x| x == 0.0), "{name}");
    }
    let info = ffp_io::zarr::describe(&fixture("zarr_v04_zstd_u16.zarr"), &ReadOptions::default())
        .unwrap();
    assert_eq!(info.format, "OME-Zarr 0.4");
    assert_eq!(info.zarr_format, 2);
    let names: Vec<&str> = info.axes.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["z", "y", "x"]);
    assert_eq!(info.levels.len(), 2);
    assert_eq!(info.levels[1].shape, [7, 3, 2]);
    assert_eq!(info.levels[0].chunks, [4, 3, 3]);
    let _ = std::fs::remove_dir_all(&scratch);
}
