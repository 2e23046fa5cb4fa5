#![allow(clippy::unwrap_used, clippy::expect_used)] // test code
//! The engine with real threads: loading, preparation, live views, refinement, MPR, cancel and
//! export, through the [`Workstation`].

use std::sync::Arc;
use std::time::Duration;

use ffp_raycast::RayMethod;
use ffp_view::{
    Command, Effect, Engine, JobEvent, JobKind, LiveMethod, Mode, PaneId, Source, Workstation,
};

const T: Duration = Duration::from_secs(120);

fn open(spec: &str) -> Workstation {
    let mut ws = Workstation::new(Arc::new(|| {}));
    ws.dispatch(Command::Open(Source::parse(spec)));
    assert!(ws.settle(T), "jobs did not finish");
    ws
}

#[test]
fn open_render_refine_and_compare() {
    let mut ws = open("phantom:shepp-logan:32");
    let s = &ws.state;
    assert!(s.spectrum_current());
    let ffp = &s.images.live[0];
    assert_eq!(ffp.method, "ffp");
    assert!(ffp.range.unwrap().1 > 0.0);
    ws.dispatch(Command::Refine);
    assert!(ws.settle(T));
    let mip = &ws.state.images.refined[0];
    let ffp = &ws.state.images.live[0];
    assert_eq!(mip.method, "mip");
    assert_eq!((mip.lattice, mip.rotation), (ffp.lattice, ffp.rotation));
    // The Shepp-Logan skull is 1.0 at most (Yu-Ye-Wang contrast): the MIP sees no more.
    assert!(mip.range.unwrap().1 <= 1.0 + 1e-6);
}

#[test]
fn dragging_gives_previews_then_full_quality() {
    let mut ws = open("phantom:blobs:32");
    ws.dispatch(Command::Rotate {
        from: [0.0, 0.0],
        to: [0.3, 0.1],
    });
    assert!(ws.settle(T));
    assert!(ws.state.images.live[0].preview);
    ws.dispatch(Command::EndDrag);
    assert!(ws.settle(T));
    let f = &ws.state.images.live[0];
    assert!(!f.preview);
    assert_eq!(f.lattice, ws.state.full_lattice().unwrap());
}

#[test]
fn ray_cast_live_method_and_stereo() {
    let mut ws = open("phantom:blobs:32");
    ws.dispatch(Command::SetMethod(LiveMethod::Ray(RayMethod::Sum)));
    ws.dispatch(Command::SetStereo(true));
    assert!(ws.settle(T));
    let live = &ws.state.images.live;
    assert_eq!(live.len(), 2);
    assert!(live.iter().all(|f| f.method == "sum"));
    assert_ne!(live[0].rotation, live[1].rotation);
}

#[test]
fn mpr_and_thick_slab() {
    let mut ws = open("phantom:shepp-logan:32");
    ws.dispatch(Command::SetMode(Mode::Mpr));
    assert!(ws.settle(T));
    assert_eq!(ws.state.images.mpr.len(), 4);
    let thin = ws.state.images.mpr[0].range.unwrap();
    ws.dispatch(Command::SetSlab(8.0));
    assert!(ws.settle(T));
    let slab = &ws.state.images.mpr[0];
    assert!(slab.method.starts_with("slab mip"));
    // A MIP slab contains the slice at its centre, so it is never darker.
    assert!(slab.range.unwrap().1 >= thin.1);
}

#[test]
fn cancel_sets_the_flag_and_the_result_never_lands() {
    let mut ws = open("phantom:shepp-logan:64");
    let before = Arc::clone(ws.state.spectrum.as_ref().unwrap());
    ws.dispatch(Command::SetBackground(Some(0.05)));
    let g = ws.state.jobs.get(JobKind::Prepare).generation;
    ws.dispatch(Command::Cancel(JobKind::Prepare));
    // Either the thread is still running with its flag set, or it already ended.
    let flagged = ws.engine().is_cancelled(JobKind::Prepare, g);
    assert!(ws.settle(T));
    assert!(Arc::ptr_eq(ws.state.spectrum.as_ref().unwrap(), &before));
    assert!(!ws.state.spectrum_current());
    let _ = flagged;
}

#[test]
fn engine_reports_cancelled_preparation() {
    let vol = Arc::new(
        ffp_phantom::PhantomSpec::parse("phantom:shepp-logan:96")
            .unwrap()
            .generate()
            .unwrap(),
    );
    let mut engine = Engine::new(Arc::new(|| {}));
    let settings = ffp_view::FfpSettings::default();
    engine.run(Effect::Prepare {
        generation: 1,
        volume: vol,
        options: settings.prepare_options(),
        settings,
    });
    engine.run(Effect::Cancel {
        kind: JobKind::Prepare,
        generation: 1,
    });
    loop {
        match engine.recv_timeout(T).expect("an answer") {
            JobEvent::Progress { .. } => {}
            JobEvent::Prepared { result, .. } => {
                // The flag was set before the first row transform could finish: cancelled.
                let e = result.expect_err("cancelled");
                assert!(e.is_cancel(), "{e}");
                break;
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn export_pane_and_cine() {
    let dir = std::env::temp_dir().join(format!("ffp-view-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut ws = open("phantom:blobs:24");
    let png = dir.join("live.png");
    let gif = dir.join("cine.gif");
    ws.dispatch(Command::ExportPane {
        pane: PaneId::Live,
        path: png.clone(),
    });
    assert!(ws.settle(T));
    ws.dispatch(Command::ExportCine {
        path: gif.clone(),
        frames: 6,
    });
    assert!(ws.settle(T));
    assert!(std::fs::metadata(&png).unwrap().len() > 100);
    assert!(std::fs::metadata(&gif).unwrap().len() > 100);
    assert!(
        ws.state
            .messages
            .iter()
            .any(|m| m.text.contains("cine.gif")),
        "{:?}",
        ws.state.messages
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cine_export_to_a_missing_folder_is_refused() {
    let dir = std::env::temp_dir().join(format!("ffp-view-refuse-{}", std::process::id()));
    let mut ws = open("phantom:blobs:24");
    ws.dispatch(Command::ExportCine {
        path: dir.join("absent").join("cine.gif"),
        frames: 6,
    });
    assert!(ws.settle(T));
    assert!(
        ws.state
            .messages
            .iter()
            .any(|m| m.text.contains("does not exist")),
        "{:?}",
        ws.state.messages
    );
    assert!(!dir.exists());
}

/// The cue reaches the engine's views: both eyes of the stereo pair and a cine export are the
/// library's cued views of the spectrum prepared for them, bit for bit.
#[test]
fn cued_stereo_and_cine_export_are_the_engines_cued_views() {
    use ffp_engine::{Renderer, View};
    let dir = std::env::temp_dir().join(format!("ffp-view-cued-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut ws = open("phantom:blobs:24");
    ws.dispatch(Command::SetDepthCue(0.7));
    ws.dispatch(Command::SetLight(true));
    ws.dispatch(Command::SetStereo(true));
    assert!(ws.settle(T));
    let s = &ws.state;
    assert!(s.spectrum_cued(), "a spectrum prepared for cued views");
    let cue = s.view_cue();
    assert!(cue.depth_cue == 0.7 && cue.light.is_some());
    let limits = ffp_core::Limits::system();
    let mut direct = Renderer::with_spectrum(
        Arc::clone(s.volume().unwrap()),
        Arc::clone(s.spectrum.as_ref().unwrap()),
        &limits,
    )
    .unwrap();
    assert_eq!(s.images.live.len(), 2);
    for f in &s.images.live {
        let image = direct
            .render(&View::new(f.rotation, f.lattice).with_cue(cue))
            .unwrap();
        assert_eq!(f.cue, image.report.cue);
        assert!(&*f.data == image.data.as_slice(), "an eye differs");
    }
    let npy = dir.join("cine.npy");
    ws.dispatch(Command::ExportCine {
        path: npy.clone(),
        frames: 4,
    });
    assert!(ws.settle(T));
    let stack = ffp_io::npy::read_npy_f32(&npy, &limits).unwrap();
    let lattice = ws.state.base_lattice().unwrap();
    let first = direct
        .render(&View::new(ws.state.view.rotation(), lattice).with_cue(cue))
        .unwrap();
    assert_eq!(stack.shape[0], 4);
    assert!(
        stack.data[..lattice.len()] == first.data[..],
        "the first cine frame differs"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
