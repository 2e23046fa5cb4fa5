//! UI tests: drive the real widgets by label with egui_kittest and check the model's state.

use std::time::{Duration, Instant};

use egui::accesskit::Role;
use egui::{Event, Modifiers, PointerButton, Pos2, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use ffp_view::{Compare, JobKind, Mode, Preset, StandardView, WindowSetting};

use super::WorkstationApp;
use super::app::status_line;

const TIMEOUT: Duration = Duration::from_secs(120);

fn harness(input: &str) -> Harness<'static, WorkstationApp> {
    let ctx = egui::Context::default();
    let app = WorkstationApp::with_limits(&ctx, Some(input), ffp_core::Limits::system());
    let mut h = Harness::builder()
        .with_size([1280.0, 1100.0]) // tall enough for the whole side panel
        .build_ui_state(|ui, app: &mut WorkstationApp| app.ui(ui), app);
    settle(&mut h);
    h
}

/// Steps the UI until no background job runs (they report on their own threads).
fn settle(h: &mut Harness<'static, WorkstationApp>) {
    let end = Instant::now() + TIMEOUT;
    loop {
        h.step();
        if !h.state().ws.state.jobs.busy() {
            break;
        }
        assert!(Instant::now() < end, "jobs did not finish");
        std::thread::sleep(Duration::from_millis(5));
    }
    h.run_steps(2);
}

fn view_centre(h: &Harness<'static, WorkstationApp>) -> Pos2 {
    // The projection view fills the window left of the 310-point side panel, between the bars.
    let _ = h;
    pos2(480.0, 400.0)
}

fn drag(h: &mut Harness<'static, WorkstationApp>, button: PointerButton, from: Pos2, to: Pos2) {
    drag_with(h, button, from, to, Modifiers::NONE);
}

/// A drag with `modifiers` held from the press to the release.
fn drag_with(
    h: &mut Harness<'static, WorkstationApp>,
    button: PointerButton,
    from: Pos2,
    to: Pos2,
    modifiers: Modifiers,
) {
    h.event(Event::ModifiersChanged(modifiers));
    h.event(Event::PointerMoved(from));
    h.event(Event::PointerButton {
        pos: from,
        button,
        pressed: true,
        modifiers,
    });
    h.step();
    for k in 1..=5 {
        let t = k as f32 / 5.0;
        h.event(Event::PointerMoved(from + (to - from) * t));
        h.step();
    }
    h.event(Event::PointerButton {
        pos: to,
        button,
        pressed: false,
        modifiers,
    });
    h.event(Event::ModifiersChanged(Modifiers::NONE));
    h.step();
}

#[test]
fn opens_a_phantom_typed_into_the_input_field() {
    let mut h = harness("phantom:blobs:24");
    assert_eq!(h.state().ws.state.images.live.len(), 1);
    let field = h.get_by_role_and_label(Role::TextInput, "Input");
    field.focus();
    h.step();
    h.key_combination_modifiers(Modifiers::COMMAND, &[egui::Key::A]);
    h.get_by_role_and_label(Role::TextInput, "Input")
        .type_text("phantom:shepp-logan:32");
    h.step();
    h.get_by_label("Open").click();
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    let l = s.loaded.as_ref().expect("loaded");
    assert_eq!(l.volume.dims().get(), [32, 32, 32], "{:?}", l.source);
    assert!(s.spectrum.is_some());
    assert!(!s.images.live.is_empty());
}

#[test]
fn a_bad_input_is_shown_in_the_window() {
    let mut h = harness("/no/such/volume.nii");
    h.run_steps(2);
    let s = &h.state().ws.state;
    assert!(s.loaded.is_none());
    assert!(s.messages.iter().any(|m| m.text.contains("volume.nii")));
    // The message is on the screen, and the window still works.
    let _ = h.get_by_label_contains("volume.nii");
    h.get_by_label("Dismiss").click();
    h.run_steps(2);
    assert!(h.state().ws.state.messages.is_empty());
}

#[test]
fn dragging_rotates_and_the_release_renders_full_quality() {
    let mut h = harness("phantom:blobs:32");
    let before = h.state().ws.state.view.angles;
    let c = view_centre(&h);
    drag(
        &mut h,
        PointerButton::Primary,
        c,
        c + egui::vec2(80.0, 30.0),
    );
    settle(&mut h);
    let s = &h.state().ws.state;
    assert_ne!(s.view.angles, before);
    assert!(!s.view.dragging);
    assert!(!s.images.live[0].preview, "full quality after the release");
    assert_eq!(s.images.live[0].rotation, s.view.rotation());
}

#[test]
fn standard_view_buttons_and_keys() {
    let mut h = harness("phantom:blobs:24");
    h.get_by_label("Sagittal (S)").click();
    h.step();
    assert_eq!(
        h.state().ws.state.view.angles,
        StandardView::Sagittal.angles()
    );
    h.key_press(egui::Key::A);
    h.step();
    assert_eq!(h.state().ws.state.view.angles, StandardView::Axial.angles());
}

#[test]
fn refine_shows_the_ray_cast_beside_the_fourier_image() {
    let mut h = harness("phantom:shepp-logan:32");
    h.get_by_label("Refine (R)").click();
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    assert_eq!(s.images.refined.len(), 1);
    assert_eq!(s.images.refined[0].method, "mip");
    assert_eq!(s.images.refined[0].lattice, s.images.live[0].lattice);
    assert_eq!(s.compare, Compare::SideBySide);
    h.get_by_label("Refined").click();
    h.step();
    assert_eq!(h.state().ws.state.compare, Compare::Refined);
    h.key_press(egui::Key::F);
    h.step();
    assert_eq!(h.state().ws.state.compare, Compare::SideBySide);
}

#[test]
fn the_refined_pane_follows_a_drag_in_preview_and_sharpens_on_release() {
    let mut h = harness("phantom:shepp-logan:32");
    h.get_by_label("Refine (R)").click();
    h.step();
    settle(&mut h);
    let full = h.state().ws.state.images.refined[0].lattice;
    // Press and move, without releasing: both panes follow in preview.
    let c = view_centre(&h);
    h.event(Event::PointerMoved(c));
    h.event(Event::PointerButton {
        pos: c,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    for k in 1..=4 {
        h.event(Event::PointerMoved(c + egui::vec2(15.0 * k as f32, 5.0)));
        h.step();
    }
    settle(&mut h);
    let s = &h.state().ws.state;
    assert!(s.view.dragging);
    let f = &s.images.refined[0];
    assert!(f.preview, "the refined pane follows in preview");
    assert_eq!(f.rotation, s.view.rotation());
    assert_eq!(
        f.lattice,
        full.scaled(ffp_view::state::REFINE_PREVIEW_SCALE).unwrap()
    );
    let line = status_line(&h.state().ws, 0.0);
    assert!(
        line.contains("refined mip") && line.contains("(preview)"),
        "{line}"
    );
    h.event(Event::PointerButton {
        pos: c + egui::vec2(60.0, 5.0),
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    let f = &s.images.refined[0];
    assert!(
        !f.preview && f.lattice == full,
        "full quality when the drag rests"
    );
    assert_eq!(f.rotation, s.view.rotation());
}

#[test]
fn switching_to_mpr_renders_four_linked_panes() {
    let mut h = harness("phantom:shepp-logan:32");
    h.get_by_label("MPR").click();
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    assert_eq!(s.mode, Mode::Mpr);
    assert_eq!(s.images.mpr.len(), 4);
    // A click in the axial pane (top left) moves the shared crosshair.
    let before = s.mpr.cursor_mm;
    h.get_by_label("Thick slab").click();
    h.step();
    settle(&mut h);
    assert!(h.state().ws.state.images.mpr[0].method.starts_with("slab"));
    let p = pos2(250.0, 250.0);
    h.event(Event::PointerMoved(p));
    h.event(Event::PointerButton {
        pos: p,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.event(Event::PointerButton {
        pos: p,
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    settle(&mut h);
    assert_ne!(h.state().ws.state.mpr.cursor_mm, before);
}

#[test]
fn window_level_by_preset_and_by_right_drag() {
    let mut h = harness("phantom:blobs:32");
    h.get_by_label("Bone").click();
    h.step();
    let WindowSetting::Fixed(w) = h.state().ws.state.value_window else {
        panic!("the preset fixes the value window")
    };
    assert_eq!(
        (w.center, w.width),
        Preset::Bone.window().map(|w| (w.center, w.width)).unwrap()
    );
    let c = view_centre(&h);
    drag(
        &mut h,
        PointerButton::Secondary,
        c,
        c + egui::vec2(60.0, 20.0),
    );
    assert!(matches!(
        h.state().ws.state.projection_window,
        WindowSetting::Fixed(_)
    ));
    h.get_by_label("Auto window").click();
    h.step();
    assert_eq!(h.state().ws.state.projection_window, WindowSetting::Auto);
}

#[test]
fn a_running_preparation_can_be_cancelled() {
    // 128^3 at 1e-6 takes long enough (hundreds of ms) for the click on Cancel to come first.
    let mut h = harness("phantom:shepp-logan:128");
    let old = h.state().ws.state.spectrum_info.clone().expect("prepared");
    h.get_by_label("Tolerance").click();
    h.run_steps(3);
    h.get_by_label("1e-6").click();
    h.step();
    assert!(h.state().ws.state.jobs.get(JobKind::Prepare).running);
    h.step();
    // The status bar grows a row for the job: let its layout settle before clicking.
    h.run_steps(2);
    h.get_by_label("Cancel preparing spectrum").click();
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    assert!(!s.jobs.get(JobKind::Prepare).running);
    assert_eq!(s.ffp.tolerance, 1e-6);
    assert_eq!(
        s.spectrum_info.as_ref().unwrap().settings,
        old.settings,
        "old spectrum kept"
    );
    assert!(s.messages.iter().any(|m| m.text.contains("cancelled")));
}

#[test]
fn mpr_export_takes_the_chosen_pane_or_the_one_under_the_mouse() {
    let dir = std::env::temp_dir().join(format!("ffp-gui-mpr-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut h = harness("phantom:shepp-logan:32");
    h.state_mut().export_dir = dir.display().to_string();
    h.get_by_label("MPR").click();
    h.step();
    settle(&mut h);
    h.get_by_label("sagittal").click();
    h.step();
    h.get_by_label("Export pane PNG").click();
    h.step();
    settle(&mut h);
    assert!(dir.join("ffp-mpr-sagittal.png").is_file());
    assert!(!dir.join("ffp-mpr-oblique.png").exists());
    // E with the mouse over the axial pane (top left) exports that one.
    h.event(Event::PointerMoved(pos2(250.0, 250.0)));
    h.step();
    assert_eq!(h.state().hovered_mpr, Some(ffp_view::MprPane::Axial));
    h.key_press(egui::Key::E);
    h.step();
    settle(&mut h);
    assert!(dir.join("ffp-mpr-axial.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_open_dialog_browses_to_a_volume_file_and_loads_it() {
    use ffp_core::{Dims, Spacing, Volume};
    let dir = std::env::temp_dir().join(format!("ffp-gui-browse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("notes.txt"), b"not a volume").unwrap();
    let volume = Volume::from_fn(
        Dims::new([20, 18, 16]).unwrap(),
        Spacing::isotropic_mm(1.0),
        |i| {
            let r2: f64 = i.iter().map(|&x| (x as f64 - 9.0).powi(2)).sum();
            (-r2 / 20.0).exp() as f32
        },
    )
    .unwrap();
    let file = dir.join("ball.nii.gz");
    ffp_io::write_volume(&file, &volume).unwrap();

    let mut h = harness("phantom:blobs:24");
    h.state_mut().open_text = dir.display().to_string();
    h.get_by_label("Open…").click();
    h.step();
    h.step();
    assert!(h.state().browser.is_some());
    let _ = h.get_by_label("sub/");
    assert!(
        h.query_by_label("notes.txt").is_none(),
        "only volumes are listed"
    );
    h.get_by_label("ball.nii.gz").click();
    h.step();
    h.get_by_label("Open selected").click();
    h.step();
    settle(&mut h);
    assert!(h.state().browser.is_none(), "opening closes the dialog");
    let s = &h.state().ws.state;
    let l = s.loaded.as_ref().expect("loaded");
    assert_eq!(l.source, ffp_view::Source::File(file));
    assert_eq!(l.volume.dims().get(), [20, 18, 16]);
    // Ctrl+O opens it too (and is not also O, the oblique view); Esc closes it.
    let angles = s.view.angles;
    h.key_combination_modifiers(Modifiers::COMMAND, &[egui::Key::O]);
    h.step();
    assert!(h.state().browser.is_some());
    assert_eq!(h.state().ws.state.view.angles, angles);
    h.key_press(egui::Key::Escape);
    h.step();
    assert!(h.state().browser.is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_depth_cue_slider_and_the_light_cue_the_live_view() {
    let mut h = harness("phantom:blobs:24");
    let plain = h.state().ws.state.images.live[0].data.clone();
    h.get_by_role_and_label(Role::Slider, "Depth cue")
        .set_value_accesskit(0.7);
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    assert!((s.cue.depth_cue - 0.7).abs() < 1e-9, "{:?}", s.cue);
    assert!(s.spectrum_cued(), "a spectrum for cued views was prepared");
    let f = &s.images.live[0];
    assert_eq!(f.cue.depth_cue, s.cue.depth_cue);
    assert_eq!(f.data.len(), plain.len());
    let changed = f
        .data
        .iter()
        .zip(plain.iter())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        changed > f.data.len() / 4,
        "{changed} of {} pixels differ",
        f.data.len()
    );
    let _ = h.get_by_label_contains("depth cue 0.70 · cued spectrum");

    h.get_by_role_and_label(Role::CheckBox, "Light").click();
    h.step();
    settle(&mut h);
    let s = &h.state().ws.state;
    assert!(s.cue.light && s.images.live[0].cue.light.is_some());
    let line = status_line(&h.state().ws, 0.0);
    assert!(line.contains("light (0.58, 0.58, 0.58) 1.00 mm"), "{line}");

    // Ctrl + drag moves the light, not the volume.
    let (angles, direction) = (s.view.angles, s.cue.direction);
    let c = view_centre(&h);
    drag_with(
        &mut h,
        PointerButton::Primary,
        c,
        c + egui::vec2(60.0, 0.0),
        Modifiers::COMMAND,
    );
    settle(&mut h);
    let s = &h.state().ws.state;
    assert_eq!(s.view.angles, angles);
    assert_ne!(s.cue.direction, direction);
    let f = &s.images.live[0];
    let shown = f.cue.light.unwrap().direction;
    assert!(!f.preview);
    assert!(
        (0..3).all(|a| (shown[a] - s.cue.direction[a]).abs() < 1e-12),
        "{shown:?} {:?}",
        s.cue.direction
    );
}
