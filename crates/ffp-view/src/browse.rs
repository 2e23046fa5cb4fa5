//! The in-app file browser's state: a folder, what in it can be opened, and the selection. Plain
//! data and plain functions (listing, filtering, sorting), so the window only draws them.

use std::path::{Path, PathBuf};

/// File name endings the readers open (matched without regard to case).
pub const VOLUME_SUFFIXES: [&str; 8] = [
    ".nii", ".nii.gz", ".nrrd", ".nhdr", ".mha", ".mhd", ".tif", ".tiff",
];

/// How many entries of a folder are looked at to call it a DICOM folder (a series folder can hold
/// thousands of files; the first few tell).
const DICOM_PROBE: usize = 64;

/// What a listed entry is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EntryKind {
    /// A folder to go into.
    Folder,
    /// A folder that looks like a DICOM series (holds `.dcm` files or a `DICOMDIR`): opened whole.
    DicomFolder,
    /// A folder of TIFF slices (its files mostly TIFFs): opened whole, as one stack.
    StackFolder,
    /// An OME-Zarr store (a `.zarr` folder, or one holding Zarr metadata): opened whole, at the
    /// level the reader picks (its notes say which).
    ZarrStore,
    /// A volume file of a known format.
    Volume,
}

/// One row of the listing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The file or folder name.
    pub name: String,
    /// Its full path.
    pub path: PathBuf,
    /// What it is.
    pub kind: EntryKind,
}

impl Entry {
    /// Whether opening this entry loads a volume (rather than going into a folder).
    #[must_use]
    pub fn is_openable(&self) -> bool {
        self.kind != EntryKind::Folder
    }
}

/// Whether `name` ends in one of [`VOLUME_SUFFIXES`].
#[must_use]
pub fn is_volume_name(name: &str) -> bool {
    let lower = name.to_lowercase();
    VOLUME_SUFFIXES.iter().any(|s| lower.ends_with(s))
}

/// Whether a file name marks a DICOM folder.
fn is_dicom_name(name: &str) -> bool {
    let lower = name.to_lowercase();
    lower.ends_with(".dcm") || lower == "dicomdir"
}

/// Whether `dir` looks like a DICOM series folder (among its first entries a `.dcm` file or a
/// `DICOMDIR`). An unreadable folder is not one.
#[must_use]
pub fn is_dicom_folder(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|it| {
        it.take(DICOM_PROBE).flatten().any(|e| {
            e.file_type().is_ok_and(|t| t.is_file())
                && is_dicom_name(&e.file_name().to_string_lossy())
        })
    })
}

/// Sorts folders (plain and DICOM) before volume files, each group by name without regard to case.
pub fn sort_entries(entries: &mut [Entry]) {
    entries.sort_by_cached_key(|e| (e.kind == EntryKind::Volume, e.name.to_lowercase()));
}

/// The openable contents of `dir`: subfolders (hidden ones, starting with `.`, left out) and volume
/// files, sorted by [`sort_entries`].
///
/// # Errors
/// The folder cannot be read (missing, not a folder, no permission): the message names it.
pub fn list_dir(dir: &Path) -> Result<Vec<Entry>, String> {
    let it = std::fs::read_dir(dir).map_err(|e| format!("cannot read {}: {e}", dir.display()))?;
    let mut entries = Vec::new();
    for e in it.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') {
            continue;
        }
        let path = e.path();
        // Follow links: a link to a folder is a folder.
        let kind = if path.is_dir() {
            if ffp_io::zarr::is_store(&path) {
                EntryKind::ZarrStore
            } else if is_dicom_folder(&path) {
                EntryKind::DicomFolder
            } else if ffp_io::tiff_read::is_stack_folder(&path) {
                EntryKind::StackFolder
            } else {
                EntryKind::Folder
            }
        } else if is_volume_name(&name) {
            EntryKind::Volume
        } else {
            continue;
        };
        entries.push(Entry { name, path, kind });
    }
    sort_entries(&mut entries);
    Ok(entries)
}

/// The file browser: the folder shown, its listing (or why it could not be read), the path field
/// and the selected entry.
#[derive(Debug, Clone, Default)]
pub struct FileBrowser {
    /// The folder shown.
    pub dir: PathBuf,
    /// The path field (edited by the user; Enter goes there).
    pub path_text: String,
    /// The folder's openable contents.
    pub entries: Vec<Entry>,
    /// Why the folder could not be read, if it could not.
    pub error: Option<String>,
    /// The selected entry's path.
    pub selected: Option<PathBuf>,
}

impl FileBrowser {
    /// A browser showing `dir`.
    #[must_use]
    pub fn new(dir: &Path) -> Self {
        let mut b = Self::default();
        b.go(dir);
        b
    }

    /// Shows `dir` (listing it again) and clears the selection.
    pub fn go(&mut self, dir: &Path) {
        self.dir = dir.to_path_buf();
        self.path_text = dir.display().to_string();
        self.selected = None;
        match list_dir(dir) {
            Ok(e) => {
                self.entries = e;
                self.error = None;
            }
            Err(m) => {
                self.entries.clear();
                self.error = Some(m);
            }
        }
    }

    /// Goes to the parent folder (nothing at the root).
    pub fn up(&mut self) {
        if let Some(p) = self.dir.parent().map(Path::to_path_buf) {
            self.go(&p);
        }
    }

    /// What the path field asks for: a folder to show (`Ok(None)` after showing it) or a file or
    /// DICOM folder to open (`Ok(Some(path))`).
    pub fn submit_path(&mut self) -> Option<PathBuf> {
        let p = PathBuf::from(self.path_text.trim());
        if p.is_dir() && !is_dicom_folder(&p) {
            self.go(&p);
            None
        } else {
            Some(p)
        }
    }

    /// Activates (double-click) an entry: goes into a plain folder (`None`), or returns the path
    /// to open.
    pub fn activate(&mut self, entry: &Entry) -> Option<PathBuf> {
        if entry.is_openable() {
            Some(entry.path.clone())
        } else {
            self.go(&entry.path);
            None
        }
    }

    /// What "Open" opens: the selected entry if it is openable.
    #[must_use]
    pub fn open_target(&self) -> Option<PathBuf> {
        let sel = self.selected.as_ref()?;
        self.entries
            .iter()
            .find(|e| &e.path == sel && e.is_openable())
            .map(|e| e.path.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ffp-browse-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn volume_names_are_matched_without_case() {
        for n in [
            "a.nii",
            "a.NII.GZ",
            "b.nrrd",
            "b.nhdr",
            "c.mha",
            "c.MHD",
            "d.tif",
            "e.ome.TIFF",
        ] {
            assert!(is_volume_name(n), "{n}");
        }
        for n in ["a.gz", "a.png", "nii", "a.nii.bak", "readme"] {
            assert!(!is_volume_name(n), "{n}");
        }
    }

    #[test]
    fn listing_puts_folders_first_and_keeps_only_what_opens() {
        let d = scratch("list");
        for f in ["b.nii.gz", "A.mha", "notes.txt", ".hidden.nii", "c.png"] {
            std::fs::write(d.join(f), b"x").unwrap();
        }
        for sub in [
            "zeta",
            "Alpha",
            ".git",
            "series",
            "sheet",
            "cells.zarr",
            "v3",
        ] {
            std::fs::create_dir(d.join(sub)).unwrap();
        }
        std::fs::write(d.join("v3").join("zarr.json"), b"{}").unwrap();
        std::fs::write(d.join("series").join("IM0001.dcm"), b"x").unwrap();
        for f in ["z_1.tif", "z_2.tif", "notes.txt"] {
            std::fs::write(d.join("sheet").join(f), b"x").unwrap();
        }
        let got: Vec<(String, EntryKind)> = list_dir(&d)
            .unwrap()
            .into_iter()
            .map(|e| (e.name, e.kind))
            .collect();
        let want = [
            ("Alpha", EntryKind::Folder),
            ("cells.zarr", EntryKind::ZarrStore),
            ("series", EntryKind::DicomFolder),
            ("sheet", EntryKind::StackFolder),
            ("v3", EntryKind::ZarrStore),
            ("zeta", EntryKind::Folder),
            ("A.mha", EntryKind::Volume),
            ("b.nii.gz", EntryKind::Volume),
        ]
        .map(|(n, k)| (n.to_owned(), k));
        assert_eq!(got, want);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn unreadable_folder_is_an_error_line_and_navigation_works() {
        let d = scratch("nav");
        std::fs::create_dir(d.join("sub")).unwrap();
        std::fs::write(d.join("sub").join("v.nrrd"), b"x").unwrap();
        let mut b = FileBrowser::new(&d.join("missing"));
        assert!(b.error.as_deref().unwrap().contains("cannot read"));
        assert!(b.entries.is_empty());
        b.path_text = d.display().to_string();
        assert_eq!(b.submit_path(), None);
        assert_eq!(b.dir, d);
        assert!(b.error.is_none());
        let sub = b.entries[0].clone();
        assert_eq!(b.activate(&sub), None, "a plain folder is entered");
        assert_eq!(b.entries[0].name, "v.nrrd");
        b.selected = Some(b.entries[0].path.clone());
        assert_eq!(b.open_target(), Some(d.join("sub").join("v.nrrd")));
        b.up();
        assert_eq!(b.dir, d);
        assert_eq!(
            b.open_target(),
            None,
            "going elsewhere clears the selection"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
