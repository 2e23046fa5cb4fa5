//! Unit tests of [`apply`]: no threads, events made by hand.

use std::sync::Arc;

use ffp_fourier::Spectrum;
use ffp_raycast::RayMethod;

use crate::apply::{Command, Effect, JobEvent, apply};
use crate::arcball::StandardView;
use crate::display::{Preset, WindowSetting, WindowTarget};
use crate::source::Source;
use crate::state::{
    Compare, Frame, JobKind, LiveMethod, MIN_PREVIEW_SCALE, Mode, MprPane, State,
    adapt_preview_scale,
};

fn loaded_state() -> (State, Vec<Effect>) {
    let mut s = State::default();
    let fx = apply(
        &mut s,
        Command::Open(Source::parse("phantom:shepp-logan:16")),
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
    (s, fx)
}

/// A state with a volume and a spectrum, and the live request that the spectrum triggered.
fn ready_state() -> (State, u64) {
    let (mut s, fx) = loaded_state();
    let (generation, settings) = fx
        .iter()
        .find_map(|e| match e {
            Effect::Prepare {
                generation,
                settings,
                ..
            } => Some((*generation, *settings)),
            _ => None,
        })
        .unwrap();
    let spectrum = Spectrum::prepare(
        s.volume().unwrap(),
        &settings.prepare_options(),
        &ffp_core::Control::none(),
    )
    .unwrap();
    let fx = apply(
        &mut s,
        Command::Job(JobEvent::Prepared {
            generation,
            settings,
            result: Ok(Arc::new(spectrum)),
        }),
    );
    let live = project_generation(&fx).expect("a live request once the spectrum is ready");
    (s, live)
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
