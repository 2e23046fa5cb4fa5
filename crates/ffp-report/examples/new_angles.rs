//! Section 10 of the report alone (Fourier projection at new angles), printed as markdown:
//! `cargo run --release -p ffp-report --example new_angles -- [N...]` (default 256).
#![allow(clippy::unwrap_used)] // a developer tool

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let sizes = if sizes.is_empty() { vec![256] } else { sizes };
    let progress = |m: &str| eprintln!("{m}");
    let ctx = ffp_report::Context::new(false, &progress);
    let r = ffp_report::newangle::run(&ctx, &sizes).unwrap();
    let (md, _) = ffp_report::newangle::section(&r, None);
    println!("{md}");
}
