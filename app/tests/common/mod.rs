//! Helpers the command line's integration tests share: a scratch folder and a run of the `ffp`
//! binary.

use std::path::{Path, PathBuf};
use std::process::Command;

/// An empty folder of its own for a test (`name` tells tests apart; the process id runs apart).
#[must_use]
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ffp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Runs `ffp args...` in `dir`: exit code (-1 when killed), standard output, standard error.
#[must_use]
pub fn ffp(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ffp"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("spawn ffp");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
