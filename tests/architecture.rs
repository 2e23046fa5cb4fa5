//! ARCHITECTURE.md's table of packages and dependencies is the truth: every package of the
//! workspace is a row, and each row lists exactly the dependencies `cargo metadata` reports.

// Test code: a failed unwrap is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

type Deps = (BTreeSet<String>, BTreeSet<String>);

fn names(cell: &str) -> BTreeSet<String> {
    cell.split(',')
        .map(|s| s.trim().trim_matches('`').to_owned())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The table's rows: package -> (normal, dev-only).
fn documented(root: &Path) -> BTreeMap<String, Deps> {
    let text = std::fs::read_to_string(root.join("ARCHITECTURE.md")).unwrap();
    let start = text
        .find("| package | path | purpose | depends on | dev-only |")
        .expect("ARCHITECTURE.md has the dependency table");
    text[start..]
        .lines()
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            assert_eq!(cells.len(), 5, "row of five cells: {l}");
            let name = cells[0].trim_matches('`').to_owned();
            (name, (names(cells[3]), names(cells[4])))
        })
        .collect()
}

/// What cargo says: package -> (normal, dev-only).
fn declared(root: &Path) -> BTreeMap<String, Deps> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root)
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let mut deps: Deps = Default::default();
            for d in p["dependencies"].as_array().unwrap() {
                let name = d["name"].as_str().unwrap().to_owned();
                match d["kind"].as_str() {
                    None => deps.0.insert(name),
                    Some("dev") => deps.1.insert(name),
                    Some(_) => false,
                };
            }
            (p["name"].as_str().unwrap().to_owned(), deps)
        })
        .collect()
}

#[test]
fn architecture_table_lists_every_package_and_dependency() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = documented(root);
    let real = declared(root);
    let mut wrong = Vec::new();
    for (name, deps) in &real {
        match doc.get(name) {
            None => wrong.push(format!("{name}: no row in ARCHITECTURE.md")),
            Some(d) if d != deps => wrong.push(format!(
                "{name}: ARCHITECTURE.md says {:?} / dev {:?}, Cargo.toml says {:?} / dev {:?}",
                d.0, d.1, deps.0, deps.1
            )),
            Some(_) => {}
        }
    }
    for name in doc.keys().filter(|n| !real.contains_key(*n)) {
        wrong.push(format!("{name}: a row for a package that does not exist"));
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
