//! Unit tests of [`apply`]: no threads, events made by hand.

use std::sync::Arc;

use ffp_core::{ImageLattice, Rotation};
use ffp_fourier::{Cue, Light, Spectrum};
use ffp_raycast::RayMethod;

use crate::apply::{Command, Effect, JobEvent, apply};
use crate::arcball::StandardView;
use crate::cue::CueSettings;
use crate::display::{Preset, WindowSetting, WindowTarget};
use crate::source::Source;
use crate::state::{
    Compare, Frame, JobKind, Level, LiveMethod, MIN_PREVIEW_SCALE, Mode, MprPane,
    REFINE_PREVIEW_SCALE, State, adapt_preview_scale,
};

fn loaded_state() -> (State, Vec<Effect>) {
    loaded_of("phantom:shepp-logan:16")
}

fn loaded_of(source: &str) -> (State, Vec<Effect>) {
    let mut s = State::default();
    let fx = open_in(&mut s, source, |_| {});
    (s, fx)
}

/// Opens `source` in `s` as the loader would, after `edit` changed what the loader found.
fn open_in(
    s: &mut State,
    source: &str,
    edit: impl FnOnce(&mut crate::source::Loaded),
) -> Vec<Effect> {
    let fx = apply(s, Command::Open(Source::parse(source)));
    let Effect::Load { generation, source } = &fx[0] else {
        panic!("{fx:?}")
    };
    let mut loaded = crate::engine::load_for_window(
        source,
        &ffp_io::ReadOptions::default(),
        &ffp_core::Control::none(),
        &ffp_core::Limits::system(),
    )
    .unwrap();
    edit(&mut loaded);
    apply(
        s,
        Command::Job(JobEvent::Loaded {
            generation: *generation,
            result: Ok(Box::new(loaded)),
        }),
    )
}

/// A state with a volume and a spectrum, and the live request that the spectrum triggered.
fn ready_state() -> (State, u64) {
    let (mut s, fx) = loaded_state();
    let fx = prepare_as_asked(&mut s, &fx);
    let live = project_generation(&fx).expect("a live request once the spectrum is ready");
    (s, live)
}

/// Carries out the preparation `fx` asks for (which must be one) and applies its result.
fn prepare_as_asked(s: &mut State, fx: &[Effect]) -> Vec<Effect> {
    let (generation, settings, options) = fx
        .iter()
        .find_map(|e| match e {
            Effect::Prepare {
                generation,
                settings,
                options,
                ..
            } => Some((*generation, *settings, *options)),
            _ => None,
        })
        .expect("a preparation");
    let spectrum =
        Spectrum::prepare(s.volume().unwrap(), &options, &ffp_core::Control::none()).unwrap();
    apply(
        s,
        Command::Job(JobEvent::Prepared {
            generation,
            settings,
            result: Ok(Arc::new(spectrum)),
        }),
    )
}

fn prepares(fx: &[Effect]) -> usize {
    fx.iter()
        .filter(|e| matches!(e, Effect::Prepare { .. }))
        .count()
}

/// The cue of the live request in `fx`, and whether it is a preview.
fn live_cue(fx: &[Effect]) -> Option<(Cue, bool)> {
    fx.iter().find_map(|e| match e {
        Effect::Project { cue, preview, .. } => Some((*cue, *preview)),
        _ => None,
    })
}

fn project_generation(fx: &[Effect]) -> Option<u64> {
    fx.iter().find_map(|e| match e {
        Effect::Project { generation, .. } => Some(*generation),
        _ => None,
    })
}

fn fake_frame(s: &State, value: f32, preview: bool) -> Frame {
    let lattice = s.full_lattice().unwrap();
    Frame {
        data: vec![value; lattice.len()].into(),
        lattice,
        rotation: s.view.rotation(),
        method: "ffp".into(),
        target: WindowTarget::Projection,
        range: Some((0.0, value)),
        ms: 3.0,
        preview,
        skipped: String::new(),
        cue: Cue::none(),
    }
}

fn projected(generation: u64, frame: Frame) -> Command {
    Command::Job(JobEvent::Projected {
        generation,
        result: Ok(vec![frame]),
    })
}

#[test]
fn opening_loads_then_prepares_in_the_background() {
    let (s, fx) = loaded_state();
    assert!(s.loaded.is_some() && s.loading.is_none());
    assert!(fx.iter().any(|e| matches!(e, Effect::Prepare { .. })));
    // FFP is the live method: no image is asked for before the spectrum exists.
    assert!(project_generation(&fx).is_none());
    assert!(s.jobs.get(JobKind::Prepare).running);
}

#[test]
fn a_failed_load_is_a_message_not_a_crash() {
    let mut s = State::default();
    let fx = apply(&mut s, Command::Open(Source::parse("/no/such/file.nii")));
    let Effect::Load { generation, source } = &fx[0] else {
        panic!()
    };
    let err = source
        .load(&ffp_io::ReadOptions::default(), &ffp_core::Control::none())
        .unwrap_err();
    apply(
        &mut s,
        Command::Job(JobEvent::Loaded {
            generation: *generation,
            result: Err(Arc::new(err.into())),
        }),
    );
    assert!(s.loaded.is_none() && s.loading.is_none());
    assert!(s.messages.last().unwrap().text.contains("file.nii"));
}

/// A volume whose spacings lie so far apart that no image of its smallest spacing covers it
/// loads, says why nothing is shown, and asks for no view (it once searched for an FFT size
/// forever).
#[test]
fn a_volume_no_image_can_cover_is_a_message() {
    let mut s = State::default();
    let fx = apply(
        &mut s,
        Command::Open(Source::parse("phantom:blobs:8:1e10x1e-30x1")),
    );
    let Effect::Load { generation, source } = &fx[0] else {
        panic!("{fx:?}")
    };
    let loaded = source
        .load(&ffp_io::ReadOptions::default(), &ffp_core::Control::none())
        .unwrap();
    let fx = apply(
        &mut s,
        Command::Job(JobEvent::Loaded {
            generation: *generation,
            result: Ok(Box::new(loaded)),
        }),
    );
    assert!(s.base_lattice().is_none());
    assert!(project_generation(&fx).is_none());
    let last = &s.messages.last().unwrap().text;
    assert!(last.contains("more than 268435456 pixels"), "{last}");
}

#[test]
fn dragging_previews_and_release_renders_full_quality() {
    let (mut s, _) = ready_state();
    let fx = apply(
        &mut s,
        Command::Rotate {
            from: [0.0, 0.0],
            to: [0.2, 0.0],
        },
    );
    let full = s.full_lattice().unwrap();
    let Some(Effect::Project {
        preview, lattice, ..
    }) = fx.iter().find(|e| matches!(e, Effect::Project { .. }))
    else {
        panic!("{fx:?}")
    };
    assert!(*preview && s.view.dragging);
    assert!(lattice.size()[0] < full.size()[0], "preview is coarser");
    assert_ne!(s.view.angles, StandardView::Oblique.angles());
    let fx = apply(&mut s, Command::EndDrag);
    let Some(Effect::Project {
        preview, lattice, ..
    }) = fx.first()
    else {
        panic!("{fx:?}")
    };
    assert!(!*preview && *lattice == full && !s.view.dragging);
    // A second release does nothing.
    assert!(apply(&mut s, Command::EndDrag).is_empty());
}

#[test]
fn live_results_older_than_the_screen_are_dropped() {
    let (mut s, g0) = ready_state();
    let g1 =
        project_generation(&apply(&mut s, Command::StandardView(StandardView::Axial))).unwrap();
    let g2 =
        project_generation(&apply(&mut s, Command::StandardView(StandardView::Coronal))).unwrap();
    assert!(g0 < g1 && g1 < g2);
    // g1 arrives first (g2 superseded it in the mailbox, say): shown, though not the latest.
    let f = fake_frame(&s, 1.0, false);
    apply(&mut s, projected(g1, f));
    assert_eq!(s.images.live[0].range, Some((0.0, 1.0)));
    assert!(s.jobs.get(JobKind::Live).running, "g2 still to come");
    // g0 is older than what is shown: dropped.
    let f = fake_frame(&s, 9.0, false);
    apply(&mut s, projected(g0, f));
    assert_eq!(s.images.live[0].range, Some((0.0, 1.0)));
    assert_eq!(s.jobs.get(JobKind::Live).dropped, 1);
    let f = fake_frame(&s, 2.0, false);
    apply(&mut s, projected(g2, f));
    assert_eq!(s.images.live[0].range, Some((0.0, 2.0)));
    assert!(!s.jobs.get(JobKind::Live).running);
}

#[test]
fn a_new_method_makes_older_live_results_stale() {
    let (mut s, g0) = ready_state();
    let fx = apply(&mut s, Command::SetMethod(LiveMethod::Ray(RayMethod::Mip)));
    assert!(matches!(
        fx.first(),
        Some(Effect::Project {
            renderer: crate::Renderer::Ray(_, RayMethod::Mip),
            ..
        })
    ));
    let f = fake_frame(&s, 5.0, false);
    apply(&mut s, projected(g0, f));
    assert!(
        s.images.live.is_empty(),
        "an FFP image after switching to MIP is stale"
    );
}

#[test]
fn refine_is_pixel_aligned_and_turning_makes_it_stale() {
    let (mut s, g0) = ready_state();
    let f = fake_frame(&s, 1.0, false);
    apply(&mut s, projected(g0, f));
    let fx = apply(&mut s, Command::Refine);
    let Some(Effect::Refine {
        generation,
        views,
        lattice,
        method,
        ..
    }) = fx.first()
    else {
        panic!("{fx:?}")
    };
    assert_eq!(*method, RayMethod::Mip, "MIP by default");
    assert_eq!(*lattice, s.images.live[0].lattice);
    assert_eq!(views[0], s.images.live[0].rotation);
    let g = *generation;
    // The view turns before the ray caster finishes: the job is cancelled and its result dropped.
    let fx = apply(&mut s, Command::StandardView(StandardView::Sagittal));
    assert!(fx.iter().any(|e| matches!(
        e,
        Effect::Cancel {
            kind: JobKind::Refine,
            generation
        } if *generation == g
    )));
    let mut mip = fake_frame(&s, 3.0, false);
    mip.method = "mip".into();
    apply(
        &mut s,
        Command::Job(JobEvent::Refined {
            generation: g,
            result: Ok(vec![mip.clone()]),
        }),
    );
    assert!(s.images.refined.is_empty());
    assert_eq!(s.jobs.get(JobKind::Refine).dropped, 1);
    // Refined again at the new view, it is kept and shown side by side.
    let fx = apply(&mut s, Command::Refine);
    let Some(Effect::Refine { generation, .. }) = fx.first() else {
        panic!()
    };
    apply(
        &mut s,
        Command::Job(JobEvent::Refined {
            generation: *generation,
            result: Ok(vec![mip]),
        }),
    );
    assert_eq!(s.images.refined.len(), 1);
    assert_eq!(s.compare, Compare::SideBySide);
    apply(&mut s, Command::FlipCompare);
    assert_eq!(s.compare, Compare::Live);
}

/// The refine requests in `fx`: (generation, lattice, preview).
fn refines(fx: &[Effect]) -> Vec<(u64, ImageLattice, bool)> {
    fx.iter()
        .filter_map(|e| match e {
            Effect::Refine {
                generation,
                lattice,
                preview,
                ..
            } => Some((*generation, *lattice, *preview)),
            _ => None,
        })
        .collect()
}

fn refined(generation: u64, frame: Frame) -> Command {
    Command::Job(JobEvent::Refined {
        generation,
        result: Ok(vec![frame]),
    })
}

#[test]
fn the_refined_pane_follows_a_drag_at_half_resolution_and_sharpens_at_rest() {
    let (mut s, _) = ready_state();
    let full = s.full_lattice().unwrap();
    let (g0, lattice, preview) = refines(&apply(&mut s, Command::Refine))[0];
    assert!(lattice == full && !preview);
    let f = fake_frame(&s, 2.0, false);
    apply(&mut s, refined(g0, f));
    assert_eq!(
        s.compare,
        Compare::SideBySide,
        "the refined pane is on the screen"
    );

    // A drag while nothing runs: a preview refinement at half resolution, nothing cancelled.
    let drag = |to: f64| Command::Rotate {
        from: [0.0, 0.0],
        to: [to, 0.0],
    };
    let fx = apply(&mut s, drag(0.1));
    let [(g1, lattice, preview)] = refines(&fx)[..] else {
        panic!("{fx:?}")
    };
    assert!(preview && s.refine_preview);
    assert_eq!(lattice, full.scaled(REFINE_PREVIEW_SCALE).unwrap());
    assert!(!fx.iter().any(|e| matches!(e, Effect::Cancel { .. })));
    assert_eq!(
        s.images.refined.len(),
        1,
        "the last image stays until a newer one comes"
    );
    // The drag goes on before that preview is done: it is left to finish, and shown.
    let fx = apply(&mut s, drag(0.2));
    let [(g2, _, true)] = refines(&fx)[..] else {
        panic!("{fx:?}")
    };
    assert!(!fx.iter().any(|e| matches!(
        e,
        Effect::Cancel {
            kind: JobKind::Refine,
            ..
        }
    )));
    let mut first = fake_frame(&s, 3.0, true);
    first.lattice = lattice;
    apply(&mut s, refined(g1, first.clone()));
    assert!(s.images.refined[0].preview, "a finished preview is shown");
    // The drag rests: the full lattice, and the preview still running is not waited for.
    let fx = apply(&mut s, Command::EndDrag);
    let [(g3, lattice, false)] = refines(&fx)[..] else {
        panic!("{fx:?}")
    };
    assert_eq!(lattice, full);
    assert!(!s.refine_preview);
    // A drag during that long full render cancels it (its view is gone).
    let fx = apply(&mut s, drag(0.3));
    assert!(fx.iter().any(|e| matches!(
        e,
        Effect::Cancel {
            kind: JobKind::Refine,
            generation,
        } if *generation == g3
    )));
    let [(g4, _, true)] = refines(&fx)[..] else {
        panic!("{fx:?}")
    };
    // Results arrive out of order: each is shown only if newer than the one on the screen.
    apply(&mut s, refined(g4, first.clone()));
    apply(&mut s, refined(g2, first));
    assert_eq!(s.jobs.get(JobKind::Refine).shown, g4);
    assert!(s.jobs.get(JobKind::Refine).dropped >= 1);
    // The cine turns the view: the refined pane follows in preview, and at full quality when
    // the cine stops.
    apply(&mut s, Command::EndDrag);
    apply(&mut s, Command::PlayCine(true));
    let fx = apply(&mut s, Command::Tick { dt_s: 1.0 });
    assert!(matches!(refines(&fx)[..], [(_, _, true)]), "{fx:?}");
    let fx = apply(&mut s, Command::PlayCine(false));
    let [(_, lattice, false)] = refines(&fx)[..] else {
        panic!("{fx:?}")
    };
    assert_eq!(lattice, full);
    // With the refined pane hidden, turning makes it stale again.
    apply(&mut s, Command::SetCompare(Compare::Live));
    let fx = apply(&mut s, Command::StandardView(StandardView::Axial));
    assert!(refines(&fx).is_empty() && s.images.refined.is_empty());
}

#[test]
fn cancelling_preparation_drops_its_result_and_keeps_the_old_spectrum() {
    let (mut s, _) = ready_state();
    let old = Arc::clone(s.spectrum.as_ref().unwrap());
    let fx = apply(&mut s, Command::SetThreshold(Some(0.1)));
    let Some(Effect::Prepare {
        generation,
        settings,
        ..
    }) = fx.first()
    else {
        panic!("{fx:?}")
    };
    let (g, settings) = (*generation, *settings);
    assert_eq!(settings.threshold, Some(0.1));
    assert!(!s.spectrum_current());
    let fx = apply(&mut s, Command::Cancel(JobKind::Prepare));
    assert!(matches!(
        fx.first(),
        Some(Effect::Cancel {
            kind: JobKind::Prepare,
            generation
        }) if *generation == g
    ));
    assert!(!s.jobs.get(JobKind::Prepare).running);
    apply(
        &mut s,
        Command::Job(JobEvent::Prepared {
            generation: g,
            settings,
            result: Ok(Arc::clone(&old)),
        }),
    );
    assert!(Arc::ptr_eq(s.spectrum.as_ref().unwrap(), &old));
    assert_eq!(s.spectrum_info.as_ref().unwrap().settings.threshold, None);
    assert_eq!(s.jobs.get(JobKind::Prepare).dropped, 1);
    // Setting the same tolerance again is no change: no new preparation.
    let tol = s.ffp.tolerance;
    assert!(apply(&mut s, Command::SetTolerance(tol)).is_empty());
    assert!(matches!(
        apply(&mut s, Command::SetTolerance(1e-2)).first(),
        Some(Effect::Prepare { .. })
    ));
}

#[test]
fn window_level_drags_from_the_window_on_screen_and_presets_set_values() {
    let (mut s, g0) = ready_state();
    let f = fake_frame(&s, 10.0, false);
    apply(&mut s, projected(g0, f));
    apply(
        &mut s,
        Command::DragWindow {
            target: WindowTarget::Projection,
            dx: 0.0,
            dy: 40.0,
        },
    );
    // Auto was 0..10 (center 5, width 10); 40 px down raises the level by 40/200 of the width.
    let WindowSetting::Fixed(w) = s.projection_window else {
        panic!()
    };
    assert!((w.center - 7.0).abs() < 1e-9 && (w.width - 10.0).abs() < 1e-9);
    apply(&mut s, Command::ApplyPreset(Preset::Bone));
    let WindowSetting::Fixed(b) = s.value_window else {
        panic!()
    };
    assert_eq!((b.center, b.width), (400.0, 1800.0));
    apply(&mut s, Command::ApplyPreset(Preset::Auto));
    assert_eq!(s.value_window, WindowSetting::Auto);
}

#[test]
fn each_pane_has_its_own_automatic_window() {
    // Side by side, a Fourier view (value x mm) and a refined MIP (values) each take the auto
    // window of their own range; two MPR panes of one target too; a fixed window applies to its
    // target only.
    let (s, _) = ready_state();
    let live = fake_frame(&s, 500.0, false);
    let mip = Frame {
        method: "mip".into(),
        target: WindowTarget::Value,
        range: Some((-2.0, 3.0)),
        ..fake_frame(&s, 3.0, false)
    };
    let other_pane = Frame {
        range: Some((10.0, 20.0)),
        ..mip.clone()
    };
    let w = |f: &Frame| crate::apply::frame_window(&s, f);
    assert_eq!(w(&live), ffp_io::Window::from_range(0.0, 500.0));
    assert_eq!(w(&mip), ffp_io::Window::from_range(-2.0, 3.0));
    assert_eq!(w(&other_pane), ffp_io::Window::from_range(10.0, 20.0));
    let mut fixed = s;
    fixed.value_window = WindowSetting::Fixed(ffp_io::Window::from_range(0.0, 1.0));
    assert_eq!(
        crate::apply::frame_window(&fixed, &live),
        ffp_io::Window::from_range(0.0, 500.0),
        "the value window leaves the projection's alone"
    );
}

#[test]
fn mpr_panes_share_one_crosshair() {
    let (mut s, _) = ready_state();
    let fx = apply(&mut s, Command::SetMode(Mode::Mpr));
    let Some(Effect::Mpr { panes, slab, .. }) = fx.first() else {
        panic!("{fx:?}")
    };
    assert_eq!(panes.len(), 4);
    assert!(slab.is_none());
    // Scrolling the axial pane by 3 slices moves the crosshair 3 voxels (1 mm) along the third axis.
    apply(
        &mut s,
        Command::ScrollPane {
            pane: MprPane::Axial,
            steps: 3,
        },
    );
    assert_eq!(s.mpr.cursor_mm, [0.0, 0.0, 3.0]);
    // Pointing in the coronal pane (u = x1, v = -x3) keeps the depth x2 and moves x1 and x3.
    let fx = apply(
        &mut s,
        Command::PointInPane {
            pane: MprPane::Coronal,
            s_mm: [2.0, 4.0],
        },
    );
    assert_eq!(s.mpr.cursor_mm, [2.0, 0.0, -4.0]);
    let Some(Effect::Mpr { panes, .. }) = fx.first() else {
        panic!()
    };
    // Every pane's plane passes through the crosshair.
    for p in panes {
        let want = p
            .rotation
            .view_dir()
            .dot(glam::DVec3::from_array(s.mpr.cursor_mm));
        assert!((p.depth_mm - want).abs() < 1e-12, "{:?}", p.pane);
    }
    // Scrolling stops at the volume's edge (centres -8..7 mm for 16 voxels).
    apply(
        &mut s,
        Command::ScrollPane {
            pane: MprPane::Axial,
            steps: 100,
        },
    );
    assert_eq!(s.mpr.cursor_mm[2], 7.0);
    let fx = apply(&mut s, Command::SetSlab(6.0));
    assert!(matches!(
        fx.first(),
        Some(Effect::Mpr {
            slab: Some((t, RayMethod::Mip)),
            ..
        }) if *t == 6.0
    ));
}

#[test]
fn the_cine_turns_by_whole_frames() {
    let (mut s, _) = ready_state();
    apply(&mut s, Command::StandardView(StandardView::Axial));
    assert!(
        apply(&mut s, Command::Tick { dt_s: 1.0 }).is_empty(),
        "not playing"
    );
    apply(&mut s, Command::PlayCine(true));
    // 20 frames a second, 5 degrees a frame: 0.12 s is 2 frames and a remainder.
    let fx = apply(&mut s, Command::Tick { dt_s: 0.12 });
    assert_eq!(s.view.angles.beta_deg, 10.0);
    assert_eq!(
        fx.iter()
            .filter(|e| matches!(e, Effect::Project { .. }))
            .count(),
        1
    );
    apply(&mut s, Command::Tick { dt_s: 0.03 });
    assert_eq!(s.view.angles.beta_deg, 15.0);
    apply(&mut s, Command::PlayCine(false));
    apply(&mut s, Command::Tick { dt_s: 1.0 });
    assert_eq!(s.view.angles.beta_deg, 15.0);
}

#[test]
fn stereo_renders_two_eyes() {
    let (mut s, _) = ready_state();
    let fx = apply(&mut s, Command::SetStereo(true));
    let Some(Effect::Project { views, .. }) =
        fx.iter().find(|e| matches!(e, Effect::Project { .. }))
    else {
        panic!()
    };
    assert_eq!(views.len(), 2);
    let (l, r) = (views[0].view_dir(), views[1].view_dir());
    let angle = l.dot(r).clamp(-1.0, 1.0).acos().to_degrees();
    assert!((angle - 6.0).abs() < 1e-9, "{angle}");
}

#[test]
fn zoom_renders_finer_pixels_up_to_a_limit() {
    let (mut s, _) = ready_state();
    let base = s.base_lattice().unwrap();
    let fx = apply(&mut s, Command::Zoom(2.0));
    let Some(Effect::Project { lattice, .. }) =
        fx.iter().find(|e| matches!(e, Effect::Project { .. }))
    else {
        panic!()
    };
    assert!(lattice.pixel_mm()[0] < base.pixel_mm()[0]);
    // Zooming out renders the base lattice: nothing new to compute.
    apply(&mut s, Command::ResetZoom);
    apply(&mut s, Command::Zoom(0.25));
    assert!(apply(&mut s, Command::Zoom(0.5)).is_empty());
    apply(&mut s, Command::Pan([0.1, -0.2]));
    assert_eq!(s.view.pan, [0.1, -0.2]);
}

#[test]
fn preview_scale_adapts_to_the_budget() {
    // Four times over budget: the pixel count should fall by 4, the scale by 2.
    assert!((adapt_preview_scale(0.5, 100.0, 25.0) - 0.25).abs() < 1e-12);
    assert!((adapt_preview_scale(0.5, 5.0, 25.0) - 0.625).abs() < 1e-12);
    assert_eq!(adapt_preview_scale(0.5, 20.0, 25.0), 0.5);
    assert_eq!(adapt_preview_scale(1.0, 1.0, 25.0), 1.0);
    assert_eq!(adapt_preview_scale(0.13, 1e6, 25.0), MIN_PREVIEW_SCALE);
}

#[test]
fn export_without_an_image_says_so() {
    let mut s = State::default();
    let fx = apply(
        &mut s,
        Command::ExportPane {
            pane: crate::PaneId::Live,
            path: "x.png".into(),
        },
    );
    assert!(fx.is_empty());
    assert_eq!(s.messages.len(), 1);
}

#[test]
fn export_takes_the_hovered_or_chosen_mpr_pane() {
    use crate::PaneId;
    let mut s = State {
        mode: Mode::Mpr,
        ..State::default()
    };
    for chosen in MprPane::ALL {
        assert_eq!(PaneId::for_export(&s, None, chosen), PaneId::Mpr(chosen));
        // The pane under the mouse wins over the chosen one.
        assert_eq!(
            PaneId::for_export(&s, Some(MprPane::Coronal), chosen),
            PaneId::Mpr(MprPane::Coronal)
        );
    }
    assert_eq!(
        PaneId::Mpr(MprPane::Sagittal).export_file_name(&s),
        "ffp-mpr-sagittal.png"
    );
    s.mode = Mode::Projection;
    assert_eq!(
        PaneId::for_export(&s, Some(MprPane::Axial), MprPane::Axial),
        PaneId::Live,
        "no MPR pane outside MPR mode"
    );
}

#[test]
fn cue_commands_set_each_value_and_refuse_bad_ones_with_a_message() {
    let (mut s, _) = loaded_of("phantom:blobs:12:0.8x1.2x2");
    assert_eq!(s.cue, CueSettings::default());
    assert!(s.view_cue().is_plain(), "plain by default");
    apply(&mut s, Command::SetDepthCue(0.7));
    assert_eq!(s.cue.depth_cue, 0.7);
    apply(&mut s, Command::SetLight(true));
    // The default light: (1, 1, 1) normalized, of the smallest spacing, as `ffp render --light`.
    let cli = ffp_engine::MethodRequest {
        depth_cue: Some(0.7),
        light: Some(Light::DEFAULT_DIRECTION),
        ..ffp_engine::MethodRequest::new(ffp_engine::request::MethodName::Ffp)
    }
    .cue(0.8, ffp_engine::Spelling::Cli)
    .unwrap();
    let (ours, theirs) = (s.view_cue(), cli);
    assert_eq!(ours.depth_cue, theirs.depth_cue);
    let (ours, theirs) = (ours.light.unwrap(), theirs.light.unwrap());
    assert_eq!(ours.strength, theirs.strength);
    assert_eq!(ours.strength, 0.8, "the smallest spacing");
    assert!(
        (0..3).all(|a| (ours.direction[a] - theirs.direction[a]).abs() < 1e-15),
        "{ours:?} {theirs:?}"
    );
    apply(&mut s, Command::SetLightDirection([3.0, 0.0, -4.0]));
    assert_eq!(s.cue.direction, [0.6, 0.0, -0.8]);
    apply(&mut s, Command::SetShade(2.5));
    assert_eq!(s.view_cue().light.unwrap().strength, 2.5);
    let good = s.cue;
    for (bad, says) in [
        (Command::SetDepthCue(1.5), "between 0 and 1"),
        (Command::SetDepthCue(-0.1), "between 0 and 1"),
        (Command::SetDepthCue(f64::NAN), "between 0 and 1"),
        (Command::SetLightDirection([0.0; 3]), "nonzero"),
        (
            Command::SetLightDirection([f64::INFINITY, 0.0, 0.0]),
            "finite",
        ),
        (Command::SetShade(-1.0), "non-negative"),
        (Command::SetShade(f64::NAN), "non-negative"),
    ] {
        s.messages.clear();
        let fx = apply(&mut s, bad.clone());
        assert!(fx.is_empty(), "{bad:?}: {fx:?}");
        assert_eq!(s.cue, good, "{bad:?} changed the cue");
        let m = s.messages.last().expect("a message");
        assert!(
            m.level == Level::Error && m.text.contains(says),
            "{bad:?}: {m:?}"
        );
    }
}

#[test]
fn live_stereo_and_cine_views_carry_the_cue() {
    let (mut s, _) = ready_state();
    let fx = apply(&mut s, Command::SetDepthCue(0.7));
    assert_eq!(live_cue(&fx), Some((Cue::depth(0.7), false)));
    let fx = apply(&mut s, Command::SetLight(true));
    let (cue, _) = live_cue(&fx).unwrap();
    assert_eq!(cue, s.view_cue());
    assert!(cue.light.is_some() && cue.depth_cue == 0.7);
    // Both eyes of the stereo pair: one request, the same cue.
    let fx = apply(&mut s, Command::SetStereo(true));
    let Some(Effect::Project { views, cue: c, .. }) =
        fx.iter().find(|e| matches!(e, Effect::Project { .. }))
    else {
        panic!("{fx:?}")
    };
    assert_eq!((views.len(), *c), (2, cue));
    // Cine playback.
    apply(&mut s, Command::PlayCine(true));
    let fx = apply(&mut s, Command::Tick { dt_s: 0.05 });
    assert_eq!(live_cue(&fx).map(|c| c.0), Some(cue));
    // Cine export.
    let fx = apply(
        &mut s,
        Command::ExportCine {
            path: "turn.gif".into(),
            frames: 8,
        },
    );
    let Some(Effect::ExportCine { cue: c, views, .. }) = fx.last() else {
        panic!("{fx:?}")
    };
    assert_eq!((*c, views.len()), (cue, 8));
    // A live ray-cast sum takes the depth cue and the light, MIP neither.
    let fx = apply(&mut s, Command::SetMethod(LiveMethod::Ray(RayMethod::Sum)));
    assert_eq!(live_cue(&fx).map(|c| c.0), Some(cue));
    let fx = apply(&mut s, Command::SetMethod(LiveMethod::Ray(RayMethod::Mip)));
    assert_eq!(live_cue(&fx).map(|c| c.0), Some(Cue::none()));
    let status = crate::cue::status(&s).unwrap();
    assert!(status.contains("mip: plain"), "{status}");
}

#[test]
fn turning_the_cue_on_prepares_a_cued_spectrum_once_and_off_prepares_none() {
    let (mut s, _) = ready_state();
    let plain = Arc::clone(s.spectrum.as_ref().unwrap());
    assert!(!s.spectrum_cued());
    let fx = apply(&mut s, Command::SetDepthCue(0.5));
    assert_eq!(prepares(&fx), 1);
    let Some(Effect::Prepare {
        options, settings, ..
    }) = fx.iter().find(|e| matches!(e, Effect::Prepare { .. }))
    else {
        panic!()
    };
    assert!(options.depth_cue && settings.cued);
    // Meanwhile the views are cued and use the plain spectrum, and the status line says so.
    let Some(Effect::Project {
        renderer: crate::Renderer::Ffp(_, used),
        cue,
        ..
    }) = fx.iter().find(|e| matches!(e, Effect::Project { .. }))
    else {
        panic!("{fx:?}")
    };
    assert!(Arc::ptr_eq(used, &plain) && cue.depth_cue == 0.5);
    let status = crate::cue::status(&s).unwrap();
    assert!(
        status.contains("depth cue 0.50") && status.contains("plain spectrum until the cued"),
        "{status}"
    );
    // More cue while it prepares: no second preparation.
    assert_eq!(prepares(&apply(&mut s, Command::SetDepthCue(0.8))), 0);
    assert_eq!(prepares(&apply(&mut s, Command::SetLight(true))), 0);
    let fx = prepare_as_asked(&mut s, &fx);
    assert!(s.spectrum_cued() && s.spectrum_current());
    let Some(Effect::Project {
        renderer: crate::Renderer::Ffp(_, used),
        ..
    }) = fx.first()
    else {
        panic!("{fx:?}")
    };
    assert!(Arc::ptr_eq(used, s.spectrum.as_ref().unwrap()));
    assert!(crate::cue::status(&s).unwrap().contains("cued spectrum"));
    // Off prepares nothing (the cued spectrum serves plain views within the tolerance), and on
    // again needs nothing.
    assert_eq!(prepares(&apply(&mut s, Command::SetDepthCue(0.0))), 0);
    assert_eq!(prepares(&apply(&mut s, Command::SetLight(false))), 0);
    assert!(s.view_cue().is_plain() && crate::cue::status(&s).is_none());
    assert_eq!(prepares(&apply(&mut s, Command::SetDepthCue(0.3))), 0);
    // A preparation for another reason is for the cue now on; with the cue off, a plain one.
    let fx = apply(&mut s, Command::SetTolerance(1e-2));
    assert!(matches!(fx.first(), Some(Effect::Prepare { options, .. }) if options.depth_cue));
    apply(&mut s, Command::SetDepthCue(0.0));
    let fx = apply(&mut s, Command::SetTolerance(1e-3));
    assert!(
        fx.iter()
            .any(|e| matches!(e, Effect::Prepare { options, .. } if !options.depth_cue)),
        "{fx:?}"
    );
}

#[test]
fn a_cancelled_cued_preparation_starts_again_when_the_cue_comes_on_again() {
    let (mut s, _) = ready_state();
    assert_eq!(prepares(&apply(&mut s, Command::SetLight(true))), 1);
    assert_eq!(s.spectrum_freshness(), " (re-preparing)");
    apply(&mut s, Command::Cancel(JobKind::Prepare));
    assert_eq!(s.spectrum_freshness(), " (earlier settings)");
    let status = crate::cue::status(&s).unwrap();
    assert!(
        status.contains("cued views may miss the tolerance"),
        "{status}"
    );
    assert_eq!(prepares(&apply(&mut s, Command::SetDepthCue(0.4))), 0);
    apply(&mut s, Command::SetLight(false));
    apply(&mut s, Command::SetDepthCue(0.0));
    assert_eq!(prepares(&apply(&mut s, Command::SetDepthCue(0.4))), 1);
}

#[test]
fn the_refinement_renders_what_its_method_takes_and_says_what_it_left_out() {
    let (mut s, g) = ready_state();
    let f = fake_frame(&s, 1.0, false);
    apply(&mut s, projected(g, f));
    apply(&mut s, Command::SetDepthCue(0.7));
    apply(&mut s, Command::SetLight(true));
    let refine = |s: &mut State| {
        let fx = apply(s, Command::Refine);
        let Some(Effect::Refine {
            generation, cue, ..
        }) = fx.first()
        else {
            panic!("{fx:?}")
        };
        let mut f = fake_frame(s, 2.0, false);
        f.cue = *cue;
        apply(
            s,
            Command::Job(JobEvent::Refined {
                generation: *generation,
                result: Ok(vec![f]),
            }),
        );
        *cue
    };
    // MIP takes neither: rendered plain, and the status line says so (no error message).
    assert_eq!(refine(&mut s), Cue::none());
    assert_eq!(s.images.refined.len(), 1);
    assert!(s.messages.iter().all(|m| m.level != Level::Error));
    let status = crate::cue::status(&s).unwrap();
    assert!(status.contains("refined mip: plain"), "{status}");
    // The cue does not change a MIP: the refinement stays.
    apply(&mut s, Command::SetDepthCue(0.6));
    assert_eq!(s.images.refined.len(), 1);
    // The sum takes all of it, and says nothing is left out.
    apply(&mut s, Command::SetRefineMethod(RayMethod::Sum));
    assert_eq!(refine(&mut s), s.view_cue());
    assert!(s.view_cue().light.is_some());
    let status = crate::cue::status(&s).unwrap();
    assert!(!status.contains("refined sum"), "{status}");
    // Moving the light makes the shaded sum stale.
    apply(&mut s, Command::SetLightDirection([0.0, 1.0, 1.0]));
    assert!(s.images.refined.is_empty());
}

#[test]
fn a_drag_with_the_light_key_moves_the_light_not_the_volume() {
    let (mut s, _) = ready_state();
    let angles = s.view.angles;
    let before = s.cue.direction;
    let fx = apply(
        &mut s,
        Command::DragLight {
            from: [0.0, 0.0],
            to: [0.3, 0.0],
        },
    );
    assert_eq!(s.view.angles, angles);
    assert!(s.cue.light, "the drag switches the light on");
    assert_ne!(s.cue.direction, before);
    let (cue, preview) = live_cue(&fx).unwrap();
    assert!(preview && cue.light.unwrap().direction == s.cue.direction);
    let n: f64 = s.cue.direction.iter().map(|x| x * x).sum();
    assert!((n - 1.0).abs() < 1e-12);
    let (cue, preview) = live_cue(&apply(&mut s, Command::EndDrag)).unwrap();
    assert!(!preview && cue == s.view_cue());
    // A pointer position that is not a number is no drag.
    let d = s.cue.direction;
    let fx = apply(
        &mut s,
        Command::DragLight {
            from: [f64::NAN, 0.0],
            to: [0.3, 0.0],
        },
    );
    assert!(fx.is_empty() && s.cue.direction == d);
}

#[test]
fn a_ct_opens_with_hounsfield_mapping_and_its_sum_reads_the_mapped_voxels() {
    // The ct-head phantom is in HU; loaded as a file judged CT it would be, so judge it so.
    let mut s = State::default();
    let fx = open_in(&mut s, "phantom:ct-head:24", |loaded| {
        loaded.ct = ffp_engine::ct::CtGuess {
            is_ct: true,
            why: "DICOM Modality CT".to_owned(),
        };
    });
    assert!(s.ffp.hounsfield, "a CT starts with the mapping on");
    assert!(
        s.messages
            .iter()
            .any(|m| m.text.contains("a CT (DICOM Modality CT)")),
        "{:?}",
        s.messages
    );
    // The spectrum is prepared with the mapping.
    assert!(fx.iter().any(|e| matches!(
        e,
        Effect::Prepare { options, .. } if options.preprocess.hounsfield
    )));
    let raw = Arc::clone(s.volume().unwrap());
    let mip = s.ray_volume(RayMethod::Mip).unwrap();
    assert!(Arc::ptr_eq(&mip, &raw), "a MIP keeps HU");
    let sum = s.ray_volume(RayMethod::Sum).unwrap();
    let pre = ffp_fourier::Preprocess {
        hounsfield: true,
        ..ffp_fourier::Preprocess::default()
    };
    assert!(
        sum.data()
            .iter()
            .zip(raw.data())
            .all(|(m, r)| m.to_bits() == pre.apply(*r).to_bits()),
        "the sum reads the voxels the Fourier projector transforms"
    );
    assert!(
        Arc::ptr_eq(&sum, &s.ray_volume(RayMethod::Mean).unwrap()),
        "made once"
    );
    // Refining a sum ray-casts the mapped volume; unticking the mapping goes back to HU.
    s.refine_method = RayMethod::Sum;
    let fx = apply(&mut s, Command::Refine);
    assert!(fx.iter().any(|e| matches!(
        e,
        Effect::Refine { volume, .. } if Arc::ptr_eq(volume, &sum)
    )));
    apply(&mut s, Command::SetHounsfield(false));
    let fx = apply(&mut s, Command::Refine);
    assert!(fx.iter().any(|e| matches!(
        e,
        Effect::Refine { volume, .. } if Arc::ptr_eq(volume, &raw)
    )));
    // The next volume, not a CT, starts without the mapping and without the mapped copy.
    apply(&mut s, Command::SetHounsfield(true));
    open_in(&mut s, "phantom:shepp-logan:16", |_| {});
    assert!(!s.ffp.hounsfield && s.attenuation.is_none());
}

#[test]
fn a_volume_opens_zoomed_to_its_object_in_the_view_and_reset_zoom_refits() {
    use crate::state::{base_lattice, fit_zoom, object_box};
    let (mut s, _) = loaded_state();
    let v = Arc::clone(s.volume().unwrap());
    let fit = fit_zoom(
        &v,
        object_box(&v, &ffp_fourier::Preprocess::default()),
        &s.view.rotation(),
    );
    assert_eq!(s.view.zoom, fit, "opened at the fit");
    apply(&mut s, Command::Zoom(2.0));
    apply(&mut s, Command::ResetZoom);
    assert_eq!(s.view.zoom, fit, "reset returns to the fit");
    // A small slab-shaped object in a zero background: the fit to each view holds every corner
    // of its support's projection, and the farthest one lies on the edge (the pane is filled).
    let n = 40;
    let slab = ffp_core::Volume::from_fn(
        ffp_core::Dims::new([n, n, n]).unwrap(),
        ffp_core::Spacing::new([1.0, 0.5, 2.0]).unwrap(),
        |i| {
            let inside =
                (10..=30).contains(&i[0]) && (0..=39).contains(&i[1]) && (12..=26).contains(&i[2]);
            if inside { 1.0 } else { 0.0 }
        },
    )
    .unwrap();
    let object = object_box(&slab, &ffp_fourier::Preprocess::default());
    assert_eq!(object, ([10, 0, 12], [30, 39, 26]));
    let whole = base_lattice(&slab).unwrap();
    let d = slab.spacing().mm();
    let mut fits = Vec::new();
    for angles in [[0.0, 0.0, 0.0], [-90.0, 0.0, 0.0], [30.0, 20.0, 10.0]] {
        let r =
            Rotation::from_angles(ffp_core::Angles::new(angles[0], angles[1], angles[2]).unwrap());
        let fit = fit_zoom(&slab, object, &r);
        assert!(fit > 1.0 && fit < 8.0, "{fit}");
        // The half-side shown at this zoom: the radius of the sphere the base lattice covers
        // (about the centre, around the box's corners widened by a voxel), over the zoom.
        let radius = (0..3)
            .map(|k| {
                let e = (slab.position_mm([0; 3])[k] - d[k])
                    .abs()
                    .max((slab.position_mm([n - 1; 3])[k] + d[k]).abs());
                e * e
            })
            .sum::<f64>()
            .sqrt();
        assert!(whole.size()[0] as f64 * whole.pixel_mm()[0] >= 2.0 * radius);
        let shown = radius / fit;
        let mut far: f64 = 0.0;
        for c in 0..8usize {
            let x = [0, 1, 2].map(|k| {
                if c >> k & 1 == 0 {
                    slab.position_mm(object.0)[k] - d[k]
                } else {
                    slab.position_mm(object.1)[k] + d[k]
                }
            });
            let y = r.view_from_world(glam::DVec3::from_array(x));
            far = far.max(y.x.abs()).max(y.y.abs());
        }
        assert!(
            (far - shown).abs() < 1e-9 * shown,
            "{angles:?}: {far} vs {shown}"
        );
        fits.push(fit);
    }
    assert!(fits[0] != fits[1], "each view its own fit: {fits:?}");
    // A CT's air, mapped to 0 by the Hounsfield mapping, is not part of the object.
    let air = ffp_core::Volume::from_fn(
        ffp_core::Dims::new([n, n, n]).unwrap(),
        ffp_core::Spacing::isotropic_mm(1.0),
        |i| {
            let inside = i.iter().all(|&x| (14..=24).contains(&x));
            if inside { 40.0 } else { -1000.0 }
        },
    )
    .unwrap();
    let hu = ffp_fourier::Preprocess {
        hounsfield: true,
        ..ffp_fourier::Preprocess::default()
    };
    let axial = Rotation::identity();
    // Unmapped, the whole box is the object: the fit is the sphere's radius over the square's
    // half-side in this view, sqrt(3); mapped, only the tissue cube is.
    let plain = fit_zoom(
        &air,
        object_box(&air, &ffp_fourier::Preprocess::default()),
        &axial,
    );
    assert!((plain - 3f64.sqrt()).abs() < 1e-12, "{plain}");
    assert!(fit_zoom(&air, object_box(&air, &hu), &axial) > 2.0 * plain);
}

fn orientation_fixture(name: &str) -> String {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/fixtures/orientation/"
    )
    .to_owned()
        + name
}

#[test]
fn a_patient_scan_opens_on_the_anterior_view_in_ras_order_with_letters() {
    use ffp_core::anatomy::AnatomicalView;
    let (ras, _) = loaded_of(&orientation_fixture("ras.nii.gz"));
    for stored in ["lps.nii.gz", "las.nii.gz", "pir.nii.gz"] {
        let (s, _) = loaded_of(&orientation_fixture(stored));
        // The same voxels as the RAS file, in the same order.
        assert_eq!(
            s.volume().unwrap().data(),
            ras.volume().unwrap().data(),
            "{stored}"
        );
        let patient = s.patient().expect("an oriented file");
        assert_eq!(patient.code(), "RAS", "{stored}");
        let anterior =
            Rotation::from_rows([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]]).unwrap();
        assert_eq!(s.view.rotation(), anterior, "{stored}: first view anterior");
        let l = s.edge_letters(&s.view.rotation()).unwrap();
        assert_eq!([l.left, l.right, l.top, l.bottom], ["R", "L", "S", "I"]);
        assert!(
            s.messages.iter().any(|m| m.text.contains("stored"))
                && s.messages
                    .iter()
                    .any(|m| m.text.contains("first view anterior")),
            "{:?}",
            s.messages
        );
        // Radiological MPR panes: axial from the feet, coronal from the front, sagittal from
        // the patient's left.
        let pane = |p: MprPane| {
            let r = p.rotation(&s.view.rotation(), s.patient().as_ref());
            let l = s.edge_letters(&r).unwrap();
            format!("{}{}{}{}", l.left, l.right, l.top, l.bottom)
        };
        assert_eq!(pane(MprPane::Axial), "RLAP");
        assert_eq!(pane(MprPane::Coronal), "RLSI");
        assert_eq!(pane(MprPane::Sagittal), "APSI");
    }
    let (mut s, _) = loaded_of(&orientation_fixture("lps.nii.gz"));
    apply(&mut s, Command::AnatomicalView(AnatomicalView::Left));
    let l = s.edge_letters(&s.view.rotation()).unwrap();
    assert_eq!([l.left, l.right, l.top, l.bottom], ["A", "P", "S", "I"]);
}

#[test]
fn a_volume_without_orientation_keeps_array_views_and_names_no_sides() {
    use ffp_core::anatomy::AnatomicalView;
    let (mut s, _) = loaded_state();
    assert!(s.patient().is_none());
    let before = s.view.angles;
    assert_eq!(
        before,
        StandardView::Oblique.angles(),
        "array views as before"
    );
    assert!(s.edge_letters(&s.view.rotation()).is_none());
    apply(&mut s, Command::AnatomicalView(AnatomicalView::Anterior));
    assert_eq!(s.view.angles, before);
    assert!(
        s.messages
            .last()
            .is_some_and(|m| m.text.contains("no patient orientation")),
        "{:?}",
        s.messages
    );
    assert_eq!(
        MprPane::Axial.rotation(&s.view.rotation(), None),
        Rotation::from_angles(StandardView::Axial.angles())
    );
}
