//! The side panel: every control reads the state and emits commands (nothing here changes the state
//! directly).

use std::path::PathBuf;

use egui::{RichText, Ui};

use ffp_io::Window;
use ffp_raycast::RayMethod;
use ffp_view::{
    AnatomicalView, Command, Compare, LiveMethod, LutKind, Mode, PaneId, Preset, StandardView,
    WindowSetting, WindowTarget, shown_window,
};

use super::app::WorkstationApp;
use super::theme;

/// Tolerances offered (relative L2 error against the exact discrete answer).
pub const TOLERANCES: [f64; 6] = [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6];

fn heading(ui: &mut Ui, text: &str) {
    ui.add_space(6.0);
    ui.label(RichText::new(text).heading().color(theme::ACCENT));
}

/// A labelled number field; returns the new value when the user changed it.
fn number(ui: &mut Ui, label: &str, value: f64, speed: f64, suffix: &str) -> Option<f64> {
    let mut v = value;
    let changed = ui
        .horizontal(|ui| {
            let l = ui.label(label);
            ui.add(egui::DragValue::new(&mut v).speed(speed).suffix(suffix))
                .labelled_by(l.id)
                .changed()
        })
        .inner;
    (changed && v.is_finite()).then_some(v)
}

/// The "Depth and light" group: the depth cue, the light, its strength and direction.
fn depth_and_light(s: &ffp_view::State, ui: &mut Ui, cmds: &mut Vec<Command>) {
    heading(ui, "Depth and light");
    let mut c = s.cue.depth_cue;
    if ui
        .add(egui::Slider::new(&mut c, 0.0..=1.0).text("Depth cue"))
        .on_hover_text(
            "Near points weigh 1, the farthest 1 - C: a transparent projection shows what is in \
             front (ffp and the ray-cast sum)",
        )
        .changed()
    {
        cmds.push(Command::SetDepthCue(c));
    }
    let mut light = s.cue.light;
    if ui
        .checkbox(&mut light, "Light")
        .on_hover_text(
            "Directional shading (ffp). The light is fixed in view coordinates, so it follows \
             the camera as the volume turns; Ctrl + drag in the view moves it.",
        )
        .changed()
    {
        cmds.push(Command::SetLight(light));
    }
    if s.cue.light {
        let shade = s.volume().map_or(1.0, |v| s.cue.shade_mm(v));
        if let Some(v) = number(ui, "shade", shade, 0.01, " mm") {
            cmds.push(Command::SetShade(v.max(0.0)));
        }
        ui.horizontal(|ui| {
            let [a, b, d] = s.cue.direction;
            ui.label(
                RichText::new(format!("direction ({a:.2}, {b:.2}, {d:.2})"))
                    .small()
                    .color(theme::DIM),
            );
            if ui
                .small_button("Reset light")
                .on_hover_text("from the upper left and the viewer's side, (1, 1, 1)")
                .clicked()
            {
                cmds.push(Command::SetLightDirection(
                    ffp_view::cue::default_direction(),
                ));
            }
        });
    }
    if let Some(note) = ffp_view::cue::spectrum_note(s) {
        ui.label(RichText::new(note).small().color(theme::DIM));
    }
}

/// The side panel's controls.
pub fn controls(app: &mut WorkstationApp, ui: &mut Ui) {
    let mut cmds = Vec::new();
    let s = &app.ws.state;

    heading(ui, "View");
    ui.horizontal_wrapped(|ui| {
        for (v, key) in [
            (StandardView::Axial, "A"),
            (StandardView::Coronal, "C"),
            (StandardView::Sagittal, "S"),
            (StandardView::Oblique, "O"),
        ] {
            if ui
                .button(format!("{} ({key})", v.name()))
                .on_hover_text(format!("{} view", v.name()))
                .clicked()
            {
                cmds.push(Command::StandardView(v));
            }
        }
    });
    if s.patient().is_some() {
        // A patient scan: the six sides of the patient (the viewer stands there).
        ui.horizontal_wrapped(|ui| {
            for v in AnatomicalView::ALL {
                let name = v.name();
                let label = format!("{}{}", name[..1].to_uppercase(), &name[1..]);
                if ui
                    .button(label)
                    .on_hover_text(format!("the view from the patient's {name} side"))
                    .clicked()
                {
                    cmds.push(Command::AnatomicalView(v));
                }
            }
        });
    }
    let a = s.view.angles;
    let mut angles = a.to_array();
    let mut changed = false;
    egui::Grid::new("angles").num_columns(2).show(ui, |ui| {
        for (k, name) in ["alpha", "beta", "gamma"].iter().enumerate() {
            let l = ui.label(*name);
            changed |= ui
                .add(
                    egui::DragValue::new(&mut angles[k])
                        .speed(0.5)
                        .suffix(" deg"),
                )
                .labelled_by(l.id)
                .changed();
            ui.end_row();
        }
    });
    if changed && let Ok(a) = ffp_core::Angles::new(angles[0], angles[1], angles[2]) {
        cmds.push(Command::SetAngles(a));
    }
    ui.horizontal(|ui| {
        ui.label(format!("zoom {:.2}", s.view.zoom));
        if ui.button("Reset zoom (0)").clicked() {
            cmds.push(Command::ResetZoom);
        }
    });

    heading(ui, "Method");
    let methods = [
        LiveMethod::Ffp,
        LiveMethod::Ray(RayMethod::Sum),
        LiveMethod::Ray(RayMethod::Mip),
        LiveMethod::Ray(RayMethod::Minip),
        LiveMethod::Ray(RayMethod::Mean),
    ];
    egui::ComboBox::from_label("Live method")
        .selected_text(s.method.name())
        .show_ui(ui, |ui| {
            for m in methods {
                if ui.selectable_label(s.method == m, m.name()).clicked() {
                    cmds.push(Command::SetMethod(m));
                }
            }
        });
    egui::ComboBox::from_label("Tolerance")
        .selected_text(format!("{:.0e}", s.ffp.tolerance))
        .show_ui(ui, |ui| {
            for t in TOLERANCES {
                if ui
                    .selectable_label(s.ffp.tolerance == t, format!("{t:.0e}"))
                    .clicked()
                {
                    cmds.push(Command::SetTolerance(t));
                }
            }
        });
    if let Some(i) = &s.spectrum_info {
        ui.label(
            RichText::new(format!(
                "{} w{} oversampling {:.2}{}",
                i.report.kernel,
                i.report.width,
                i.report.sigma,
                s.spectrum_freshness()
            ))
            .small()
            .color(theme::DIM),
        );
    }

    depth_and_light(s, ui, &mut cmds);

    heading(ui, "Refine");
    ui.horizontal_wrapped(|ui| {
        if ui
            .button("Refine (R)")
            .on_hover_text(
                "ray-cast this view in the background, pixel-aligned with the live image",
            )
            .clicked()
        {
            cmds.push(Command::Refine);
        }
        egui::ComboBox::from_label("Ray method")
            .selected_text(s.refine_method.name())
            .show_ui(ui, |ui| {
                for m in RayMethod::ALL {
                    if ui
                        .selectable_label(s.refine_method == m, m.name())
                        .clicked()
                    {
                        cmds.push(Command::SetRefineMethod(m));
                    }
                }
            });
    });
    ui.add_enabled_ui(!s.images.refined.is_empty(), |ui| {
        ui.horizontal(|ui| {
            for (c, name) in [
                (Compare::Live, "Live"),
                (Compare::Refined, "Refined"),
                (Compare::SideBySide, "Side by side"),
            ] {
                if ui.selectable_label(s.compare == c, name).clicked() {
                    cmds.push(Command::SetCompare(c));
                }
            }
        });
        ui.label(
            RichText::new("F flips between them")
                .small()
                .color(theme::DIM),
        );
    });
    if let (Some(l), Some(r)) = (s.images.live.first(), s.images.refined.first()) {
        let ratio = if l.ms > 0.0 { r.ms / l.ms } else { 0.0 };
        ui.label(format!(
            "{} {:.1} ms vs {} {:.1} ms ({ratio:.0}x)",
            l.method, l.ms, r.method, r.ms
        ));
    }

    heading(ui, "Display");
    let target = if s.mode == Mode::Mpr {
        WindowTarget::Value
    } else {
        s.images
            .live
            .first()
            .map_or(s.method.window_target(), |f| f.target)
    };
    let w = shown_window(s, target);
    ui.label(
        RichText::new(format!(
            "window ({}): level {:.4}, width {:.4}{}",
            match target {
                WindowTarget::Projection => "projection",
                WindowTarget::Value => "values",
            },
            w.center,
            w.width,
            if matches!(s.window(target), WindowSetting::Auto) {
                " auto"
            } else {
                ""
            }
        ))
        .small(),
    );
    if let Some(c) = number(ui, "Level", w.center, (w.width * 0.005).max(1e-6), "") {
        cmds.push(Command::SetWindow {
            target,
            setting: WindowSetting::Fixed(Window { center: c, ..w }),
        });
    }
    if let Some(wd) = number(ui, "Width", w.width, (w.width * 0.005).max(1e-6), "") {
        cmds.push(Command::SetWindow {
            target,
            setting: WindowSetting::Fixed(Window {
                width: wd.max(0.0),
                ..w
            }),
        });
    }
    ui.horizontal_wrapped(|ui| {
        if ui.button("Auto window").clicked() {
            cmds.push(Command::SetWindow {
                target,
                setting: WindowSetting::Auto,
            });
        }
        for p in Preset::ALL.iter().skip(1) {
            if ui
                .button(p.name())
                .on_hover_text("CT window (Hounsfield units) for MIP, MinIP, mean and MPR")
                .clicked()
            {
                cmds.push(Command::ApplyPreset(*p));
            }
        }
    });
    ui.label(
        RichText::new("right drag: window/level")
            .small()
            .color(theme::DIM),
    );
    egui::ComboBox::from_label("LUT")
        .selected_text(s.lut.name())
        .show_ui(ui, |ui| {
            for l in LutKind::ALL {
                if ui.selectable_label(s.lut == l, l.name()).clicked() {
                    cmds.push(Command::SetLut(l));
                }
            }
        });

    heading(ui, "Before the transform");
    let range = s.loaded.as_ref().and_then(|l| l.range);
    let default_level = range.map_or(0.0, |(lo, hi)| lo + 0.1 * (hi - lo));
    let speed = range.map_or(0.01, |(lo, hi)| f64::from(hi - lo) * 0.002);
    let mut on = s.ffp.threshold.is_some();
    if ui.checkbox(&mut on, "Threshold").changed() {
        cmds.push(Command::SetThreshold(on.then_some(default_level)));
    }
    if let Some(t) = s.ffp.threshold
        && let Some(v) = number(ui, "below", f64::from(t), speed, "")
    {
        cmds.push(Command::SetThreshold(Some(v as f32)));
    }
    let mut on = s.ffp.background.is_some();
    if ui.checkbox(&mut on, "Background removal").changed() {
        cmds.push(Command::SetBackground(on.then_some(default_level)));
    }
    if let Some(b) = s.ffp.background
        && let Some(v) = number(ui, "level", f64::from(b), speed, "")
    {
        cmds.push(Command::SetBackground(Some(v as f32)));
    }
    let mut hu = s.ffp.hounsfield;
    if ui
        .checkbox(&mut hu, "Hounsfield to attenuation")
        .on_hover_text(
            "ffp, sum and mean project max(HU + 1000, 0) / 1000 (air and padding 0, water 1); \
             on from the start for a CT, MIP, MinIP and MPR keep HU",
        )
        .changed()
    {
        cmds.push(Command::SetHounsfield(hu));
    }

    heading(ui, "Stereo and cine");
    let mut stereo = s.stereo.on;
    if ui.checkbox(&mut stereo, "Stereo pair").changed() {
        cmds.push(Command::SetStereo(stereo));
    }
    if s.stereo.on
        && let Some(v) = number(ui, "eye separation", s.stereo.separation_deg, 0.1, " deg")
    {
        cmds.push(Command::SetStereoSeparation(v));
    }
    ui.horizontal_wrapped(|ui| {
        let label = if s.cine.playing {
            "Stop cine (Space)"
        } else {
            "Play cine (Space)"
        };
        if ui.button(label).clicked() {
            cmds.push(Command::PlayCine(!s.cine.playing));
        }
        egui::ComboBox::from_label("Axis")
            .selected_text(["alpha", "beta", "gamma"][usize::from(s.cine.axis.clamp(1, 3) - 1)])
            .show_ui(ui, |ui| {
                for (k, n) in ["alpha", "beta", "gamma"].iter().enumerate() {
                    let axis = k as u8 + 1;
                    if ui.selectable_label(s.cine.axis == axis, *n).clicked() {
                        cmds.push(Command::SetCineAxis(axis));
                    }
                }
            });
    });
    if let Some(v) = number(ui, "step", s.cine.step_deg, 0.1, " deg") {
        cmds.push(Command::SetCineStep(v));
    }

    heading(ui, "Slices (MPR)");
    let mut slab = s.mpr.slab_mm > 0.0;
    if ui.checkbox(&mut slab, "Thick slab").changed() {
        cmds.push(Command::SetSlab(if slab { 10.0 } else { 0.0 }));
    }
    if s.mpr.slab_mm > 0.0 {
        if let Some(v) = number(ui, "thickness", s.mpr.slab_mm, 0.2, " mm") {
            cmds.push(Command::SetSlab(v.max(0.1)));
        }
        egui::ComboBox::from_label("Slab mode")
            .selected_text(s.mpr.slab_mode.name())
            .show_ui(ui, |ui| {
                for m in RayMethod::ALL {
                    if ui
                        .selectable_label(s.mpr.slab_mode == m, m.name())
                        .clicked()
                    {
                        cmds.push(Command::SetSlabMode(m));
                    }
                }
            });
    }
    let c = s.mpr.cursor_mm;
    ui.label(
        RichText::new(format!(
            "crosshair {:.1}, {:.1}, {:.1} mm",
            c[0], c[1], c[2]
        ))
        .small()
        .color(theme::DIM),
    );

    heading(ui, "Export");
    ui.horizontal(|ui| {
        let l = ui.label("Folder");
        ui.add(egui::TextEdit::singleline(&mut app.export_dir).desired_width(180.0))
            .labelled_by(l.id);
    });
    if app.ws.state.mode == Mode::Mpr {
        ui.horizontal_wrapped(|ui| {
            ui.label("Pane");
            for pane in ffp_view::MprPane::ALL {
                ui.selectable_value(&mut app.export_mpr, pane, pane.name().to_lowercase());
            }
        });
        ui.label(
            RichText::new("E over a pane exports that pane")
                .small()
                .color(theme::DIM),
        );
    }
    let s = &app.ws.state;
    let dir = PathBuf::from(&app.export_dir);
    let mut export_pane = false;
    ui.horizontal_wrapped(|ui| {
        if ui.button("Export pane PNG").clicked() {
            // The mouse is on this button, so no pane is hovered: the chosen MPR pane.
            export_pane = true;
        }
        if ui.button("Export refined PNG").clicked() && !s.images.refined.is_empty() {
            cmds.push(Command::ExportPane {
                pane: PaneId::Refined,
                path: dir.join(format!("ffp-refined-{}.png", s.refine_method.name())),
            });
        }
        if ui.button("Export cine GIF").clicked() {
            let frames = (360.0 / s.cine.step_deg.abs()).round().clamp(1.0, 3600.0) as usize;
            cmds.push(Command::ExportCine {
                path: dir.join("ffp-cine.gif"),
                frames,
            });
        }
    });

    for c in cmds {
        app.send(c);
    }
    if export_pane {
        app.export_pane(None);
    }
}
