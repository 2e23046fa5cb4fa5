//! The data file a header names (MetaImage `ElementDataFile`, NRRD `data file`) must lie inside
//! the header's folder, after `..` and symbolic links are resolved, unless the caller allows
//! otherwise (`ReadOptions::allow_outside_data`, `ffp --allow-outside-data`).

// Test helpers outside #[test] functions panic on failure by design, like the tests themselves.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use ffp_io::{IoError, ReadOptions, read_volume};

/// A fresh folder `root/headers/` for the headers, with `root/outside.raw` beside it and
/// `root/headers/sub/inside.raw` under it, both 2x2x2 u8 samples 1..=8.
fn layout(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("ffp-io-outside")
        .join(name);
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(root.join("headers/sub")).unwrap();
    let samples: Vec<u8> = (1..=8).collect();
    std::fs::write(root.join("outside.raw"), &samples).unwrap();
    std::fs::write(root.join("headers/sub/inside.raw"), &samples).unwrap();
    root
}

fn mhd(root: &Path, data_file: &str) -> PathBuf {
    let p = root.join("headers/v.mhd");
    std::fs::write(
        &p,
        format!(
            "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n\
             ElementDataFile = {data_file}\n"
        ),
    )
    .unwrap();
    p
}

fn nhdr(root: &Path, data_file: &str) -> PathBuf {
    let p = root.join("headers/v.nhdr");
    std::fs::write(
        &p,
        format!(
            "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\
             data file: {data_file}\n\n"
        ),
    )
    .unwrap();
    p
}

fn read(header: &Path, allow: bool) -> ffp_io::Result<f32> {
    let opts = ReadOptions {
        allow_outside_data: allow,
        ..ReadOptions::default()
    };
    read_volume(header, &opts, &ffp_core::Control::none()).map(|v| v.volume.at([1, 1, 1]))
}

fn assert_refused(header: &Path, shown: &str) {
    let e = read(header, false).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, IoError::BadFile { .. }), "{msg}");
    assert!(msg.starts_with(&header.display().to_string()), "{msg}");
    assert!(
        msg.contains(shown) && msg.contains("outside") && msg.contains("--allow-outside-data"),
        "{msg}"
    );
    assert!(!msg.contains('\n'), "{msg}");
    // Allowed, the same header reads the file.
    assert_eq!(read(header, true).unwrap(), 8.0, "{}", header.display());
}

#[test]
fn paths_that_climb_out_or_are_absolute_are_refused_unless_allowed() {
    let root = layout("climb");
    let outside = root.join("outside.raw");
    for header in [
        mhd(&root, "../outside.raw"),
        nhdr(&root, "../outside.raw"),
        nhdr(&root, "sub/../../outside.raw"),
    ] {
        assert_refused(&header, "outside.raw");
    }
    for header in [
        mhd(&root, &outside.display().to_string()),
        nhdr(&root, &outside.display().to_string()),
    ] {
        assert_refused(&header, &outside.display().to_string());
    }
}

#[test]
fn paths_inside_the_folder_are_read() {
    let root = layout("inside");
    for name in [
        "sub/inside.raw",
        "./sub/inside.raw",
        "sub/../sub/inside.raw",
    ] {
        assert_eq!(read(&mhd(&root, name), false).unwrap(), 8.0, "{name}");
        assert_eq!(read(&nhdr(&root, name), false).unwrap(), 8.0, "{name}");
    }
    // A header opened by a relative path resolves its data file the same way.
    let header = mhd(&root, "sub/inside.raw");
    let cwd = std::env::current_dir().unwrap();
    let relative = pathdiff(&header, &cwd);
    assert_eq!(
        read(&relative, false).unwrap(),
        8.0,
        "{}",
        relative.display()
    );
}

/// `path` relative to `base`, both absolute (enough `..` to climb from `base` to `/`).
fn pathdiff(path: &Path, base: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for _ in base.components().skip(1) {
        out.push("..");
    }
    out.join(path.strip_prefix("/").unwrap())
}

#[test]
fn a_missing_data_file_inside_is_reported_missing() {
    let root = layout("missing");
    let e = read(&mhd(&root, "sub/absent.raw"), false).unwrap_err();
    assert!(e.to_string().contains("missing"), "{e}");
}

#[cfg(unix)]
#[test]
fn a_symbolic_link_out_of_the_folder_is_refused() {
    let root = layout("symlink");
    std::os::unix::fs::symlink(root.join("outside.raw"), root.join("headers/link.raw")).unwrap();
    std::os::unix::fs::symlink(root.as_path(), root.join("headers/up")).unwrap();
    assert_refused(&mhd(&root, "link.raw"), "outside.raw");
    assert_refused(&nhdr(&root, "up/outside.raw"), "outside.raw");
    // A link that stays inside is fine.
    std::os::unix::fs::symlink(
        root.join("headers/sub/inside.raw"),
        root.join("headers/near.raw"),
    )
    .unwrap();
    assert_eq!(read(&mhd(&root, "near.raw"), false).unwrap(), 8.0);
}
