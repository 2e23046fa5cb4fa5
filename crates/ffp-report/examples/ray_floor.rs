//! Section 11 of the report alone (the ray caster against the memory floor), printed as
//! markdown: `cargo run --release -p ffp-report --example ray_floor -- [N...]` (default 256), with
//! RTK's times from `docs/report/peers.json` when it is there.
#![allow(clippy::unwrap_used)] // a developer tool

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let sizes = if sizes.is_empty() { vec![256] } else { sizes };
    let progress = |m: &str| eprintln!("{m}");
    let ctx = ffp_report::Context::new(false, &progress);
    let peers = std::path::Path::new("docs/report/peers.json");
    let peers = peers
        .exists()
        .then(|| ffp_report::peers::read(peers).unwrap());
    let r = ffp_report::raycast::run(&ctx, &sizes, peers.as_ref()).unwrap();
    let (md, _) = ffp_report::raycast::section(&r, peers.as_ref());
    println!("{md}");
}
