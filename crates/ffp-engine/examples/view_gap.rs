//! Wall time of `Renderer::render` against the engine's own `view_ms` (where a view's time goes
//! outside the renderer): `cargo run --release -p ffp-engine --example view_gap -- 256 64`.

use std::time::Instant;

use ffp_engine::{Control, Limits, Method, Renderer, Source, View};

fn main() -> Result<(), ffp_engine::EngineError> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(256);
    let frames: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(64);
    let volume = Source::parse(&format!("phantom:shepp-logan:{n}"))
        .load(&Default::default(), &Control::none())?
        .volume;
    let mut r = Renderer::prepare(
        volume.clone(),
        Method::ffp(1e-3),
        &Limits::system(),
        &Control::none(),
    )?;
    let views = View::turntable(&volume, frames)?;
    r.render(&views[1])?;
    let mut gaps = Vec::new();
    let mut walls = Vec::new();
    for v in &views {
        let t = Instant::now();
        let img = r.render(v)?;
        let wall = t.elapsed().as_secs_f64() * 1e3;
        gaps.push(wall - img.report.view_ms);
        walls.push(wall);
    }
    // The same views, each rendered on a new thread (as a caller that hands each view to a
    // fresh thread would).
    let mut fresh = Vec::new();
    for v in &views {
        let t = Instant::now();
        let img = std::thread::scope(|s| s.spawn(|| r.render(v)).join())
            .map_err(|_| ffp_engine::EngineError::Request("panicked".into()))??;
        let _ = img.report.view_ms;
        fresh.push(t.elapsed().as_secs_f64() * 1e3);
    }
    fresh.sort_by(f64::total_cmp);
    println!(
        "render on a new thread each view: wall median {:.3} ms",
        fresh[fresh.len() / 2]
    );
    gaps.sort_by(f64::total_cmp);
    walls.sort_by(f64::total_cmp);
    println!(
        "render: wall median {:.3} ms, wall - view_ms median {:.3} ms",
        walls[walls.len() / 2],
        gaps[gaps.len() / 2]
    );
    Ok(())
}
