//! The report without the `ffp` binary (for when the app does not build):
//! `cargo run --release -p ffp-report --example report -- [--quick] [--max-size N] [--peers FILE] [--out FILE]`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a developer tool

use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut opts = ffp_report::ReportOptions::new("docs/REPORT.md");
    opts.data_dir = Some(PathBuf::from("../shared/data"));
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => opts.quick = true,
            "--max-size" => opts.max_size = it.next().expect("--max-size N").parse().expect("N"),
            "--peers" => opts.peers = Some(PathBuf::from(it.next().expect("--peers FILE"))),
            "--out" => opts.out = PathBuf::from(it.next().expect("--out FILE")),
            other => panic!("unknown argument {other}"),
        }
    }
    opts.command = format!("ffp report {}", args.join(" ")).trim().to_owned();
    match ffp_report::run(&opts, &|m| eprintln!("{m}")) {
        Ok(s) => {
            for h in &s.headlines {
                println!("{h}");
            }
            eprintln!("wrote {} in {:.0} s", s.out.display(), s.total_s);
        }
        Err(e) => {
            eprintln!("ffp report: {e}");
            std::process::exit(1);
        }
    }
}
