//! The image panes and their mouse handling.
//!
//! Projection pane: left drag turns the arcball, Ctrl (the command key) + left drag moves the
//! light instead, shift + left drag or middle drag pans, the wheel zooms, right drag sets
//! window/level. MPR panes: left click or drag moves the crosshair, the
//! wheel scrolls slices, right drag sets window/level; in the oblique pane left drag turns the view.

use std::time::Instant;

use egui::{
    Align2, Color32, FontId, MouseWheelUnit, PointerButton, Pos2, Rect, Sense, Stroke, Vec2, pos2,
    vec2,
};

use ffp_core::ImageLattice;
use ffp_view::{Command, Compare, Frame, MprPane, WindowTarget};

use super::app::{CAPTION, STILL_AFTER, WorkstationApp, window_of};
use super::theme;

/// Where a lattice's image lands in `rect` at `zoom` and `pan` (fractions of the fitted size),
/// keeping its physical aspect ratio.
#[must_use]
pub fn image_rect(rect: Rect, lattice: &ImageLattice, zoom: f64, pan: [f64; 2]) -> Rect {
    let [m1, m2] = lattice.size();
    let [p1, p2] = lattice.pixel_mm();
    let (w_mm, h_mm) = (m1 as f64 * p1, m2 as f64 * p2);
    let fit = (f64::from(rect.width()) / w_mm).min(f64::from(rect.height()) / h_mm);
    let fitted = vec2((w_mm * fit) as f32, (h_mm * fit) as f32);
    let centre = rect.center() + vec2(pan[0] as f32 * fitted.x, pan[1] as f32 * fitted.y);
    Rect::from_center_size(centre, fitted * zoom as f32)
}

/// Screen position of image coordinates `(s1, s2)` mm.
#[must_use]
pub fn screen_of(img: Rect, lattice: &ImageLattice, s: [f64; 2]) -> Pos2 {
    let [m1, m2] = lattice.size();
    let [p1, p2] = lattice.pixel_mm();
    let c = lattice.centre();
    let u = s[0] / p1 + c[0] as f64 + 0.5;
    let v = s[1] / p2 + c[1] as f64 + 0.5;
    pos2(
        img.min.x + (u / m1 as f64) as f32 * img.width(),
        img.min.y + (v / m2 as f64) as f32 * img.height(),
    )
}

/// Image coordinates `(s1, s2)` mm under a screen position.
#[must_use]
pub fn image_of(img: Rect, lattice: &ImageLattice, p: Pos2) -> [f64; 2] {
    let [m1, m2] = lattice.size();
    let [p1, p2] = lattice.pixel_mm();
    let c = lattice.centre();
    let u = f64::from((p.x - img.min.x) / img.width()) * m1 as f64 - 0.5;
    let v = f64::from((p.y - img.min.y) / img.height()) * m2 as f64 - 0.5;
    [(u - c[0] as f64) * p1, (v - c[1] as f64) * p2]
}

/// Wheel motion this frame in lines (positive: away from the user).
fn wheel_lines(ui: &egui::Ui) -> f32 {
    ui.input(|i| {
        i.events
            .iter()
            .map(|e| match e {
                egui::Event::MouseWheel { unit, delta, .. } => match unit {
                    MouseWheelUnit::Line => delta.y,
                    MouseWheelUnit::Point => delta.y / 40.0,
                    MouseWheelUnit::Page => delta.y * 10.0,
                },
                _ => 0.0,
            })
            .sum()
    })
}

fn draw_frame(
    app: &mut WorkstationApp,
    ui: &egui::Ui,
    slot: &'static str,
    f: &Frame,
    img: Rect,
    clip: Rect,
) {
    let window = window_of(app, f);
    let lut = app.ws.state.lut;
    let tex = app.textures.get(ui.ctx(), slot, f, window, lut);
    let uv = Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0));
    ui.painter_at(clip).image(tex.id(), img, uv, Color32::WHITE);
}

fn caption(ui: &egui::Ui, rect: Rect, text: &str) {
    ui.painter_at(rect).text(
        rect.min + vec2(8.0, 6.0),
        Align2::LEFT_TOP,
        text,
        FontId::proportional(13.0),
        CAPTION,
    );
}

/// The orientation letters of a patient scan at the four edges of an image (inside `clip`, at
/// the middle of each edge of the image or of the pane, whichever is nearer the centre), as
/// clinical viewers show them.
fn edge_letters(app: &WorkstationApp, ui: &egui::Ui, f: &Frame, img: Rect, clip: Rect) {
    let Some(l) = app.ws.state.edge_letters(&f.rotation) else {
        return;
    };
    let r = img.intersect(clip.shrink(6.0));
    if r.width() <= 0.0 || r.height() <= 0.0 {
        return;
    }
    let p = ui.painter_at(clip);
    let font = FontId::proportional(16.0);
    let c = r.center();
    for (text, at, align) in [
        (&l.left, pos2(r.left() + 4.0, c.y), Align2::LEFT_CENTER),
        (&l.right, pos2(r.right() - 4.0, c.y), Align2::RIGHT_CENTER),
        (&l.top, pos2(c.x, r.top() + 22.0), Align2::CENTER_TOP),
        (
            &l.bottom,
            pos2(c.x, r.bottom() - 4.0),
            Align2::CENTER_BOTTOM,
        ),
    ] {
        p.text(at, align, text, font.clone(), theme::LETTERS);
    }
}

fn centred_note(ui: &egui::Ui, rect: Rect, text: &str) {
    ui.painter_at(rect).text(
        rect.center(),
        Align2::CENTER_CENTER,
        text,
        FontId::proportional(15.0),
        theme::DIM,
    );
}

fn frame_caption(f: &Frame, title: &str) -> String {
    let [m1, m2] = f.lattice.size();
    format!(
        "{title}  {}  {:.1} ms  {m1}x{m2}{}",
        f.method.to_uppercase(),
        f.ms,
        if f.preview { "  preview" } else { "" }
    )
}

/// The arcball position of `p` in `rect`: the unit circle fits the pane.
fn ball(rect: Rect, p: Pos2) -> [f64; 2] {
    let r = 0.5 * rect.width().min(rect.height()).max(1.0);
    let d = (p - rect.center()) / r;
    [f64::from(d.x), f64::from(d.y)]
}

/// Arcball (of the volume, or with the command key of the light), pan, window/level and "the
/// mouse stopped" on one response. `pan_allowed`: the projection pane, which also moves the light.
fn view_drag(
    app: &mut WorkstationApp,
    ui: &egui::Ui,
    resp: &egui::Response,
    area: Rect,
    target: WindowTarget,
    fitted: Vec2,
    pan_allowed: bool,
) {
    let (shift, command) = ui.input(|i| (i.modifiers.shift, i.modifiers.command));
    let delta = resp.drag_delta();
    let moved = delta != Vec2::ZERO;
    let pan_drag = pan_allowed && shift;
    let light_drag = pan_allowed && command;
    if resp.dragged_by(PointerButton::Primary) && !pan_drag {
        if moved {
            if let Some(p) = resp.interact_pointer_pos() {
                let from = ball(area, p - delta);
                let to = ball(area, p);
                app.send(if light_drag {
                    Command::DragLight { from, to }
                } else {
                    Command::Rotate { from, to }
                });
            }
            app.drag.last_move = Some(Instant::now());
        } else if app.ws.state.view.dragging
            && app
                .drag
                .last_move
                .is_some_and(|t| t.elapsed() >= STILL_AFTER)
        {
            // The mouse rests: the full-quality pass, as the seed paper's two-pass display.
            app.send(Command::EndDrag);
        }
        ui.ctx().request_repaint_after(STILL_AFTER);
    }
    let panning = resp.dragged_by(PointerButton::Middle)
        || (resp.dragged_by(PointerButton::Primary) && pan_drag);
    if panning && moved && pan_allowed {
        app.send(Command::Pan([
            f64::from(delta.x / fitted.x.max(1.0)),
            f64::from(delta.y / fitted.y.max(1.0)),
        ]));
    }
    if resp.dragged_by(PointerButton::Secondary) && moved {
        app.send(Command::DragWindow {
            target,
            dx: f64::from(delta.x),
            dy: f64::from(delta.y),
        });
    }
    if resp.drag_stopped() {
        app.drag.last_move = None;
        app.send(Command::EndDrag);
    }
}

/// The projection view: live, refined, both side by side, or a stereo pair.
pub fn projection(app: &mut WorkstationApp, ui: &mut egui::Ui) {
    let area = ui.available_rect_before_wrap();
    let resp = ui.interact(
        area,
        ui.scope_id().with("projection"),
        Sense::click_and_drag(),
    );
    let s = &app.ws.state;
    let compare = if s.images.refined.is_empty() {
        Compare::Live
    } else {
        s.compare
    };
    let shown: Vec<(&'static str, Frame, &str)> = match compare {
        Compare::Live => s
            .images
            .live
            .iter()
            .zip([("live0", "Live"), ("live1", "Right eye")])
            .map(|(f, (slot, t))| {
                (
                    slot,
                    f.clone(),
                    if s.images.live.len() > 1 && t == "Live" {
                        "Left eye"
                    } else {
                        t
                    },
                )
            })
            .collect(),
        Compare::Refined => s
            .images
            .refined
            .iter()
            .zip(["ref0", "ref1"])
            .map(|(f, slot)| (slot, f.clone(), "Refined"))
            .collect(),
        Compare::SideBySide => s
            .images
            .live
            .first()
            .map(|f| ("live0", f.clone(), "Live"))
            .into_iter()
            .chain(
                s.images
                    .refined
                    .first()
                    .map(|f| ("ref0", f.clone(), "Refined")),
            )
            .collect(),
    };
    let (zoom, pan) = (s.view.zoom, s.view.pan);
    if shown.is_empty() {
        let note = if s.loading.is_some() {
            "opening the volume..."
        } else if s.loaded.is_none() {
            "no volume: open a phantom or a file"
        } else if s.jobs.get(ffp_view::JobKind::Prepare).running {
            "preparing the spectrum..."
        } else {
            "rendering..."
        };
        centred_note(ui, area, note);
        return;
    }
    let w = area.width() / shown.len() as f32;
    let mut target = WindowTarget::Projection;
    let mut fitted = area.size();
    for (k, (slot, f, title)) in shown.iter().enumerate() {
        let sub = Rect::from_min_size(area.min + vec2(w * k as f32, 0.0), vec2(w, area.height()));
        let img = image_rect(sub, &f.lattice, zoom, pan);
        draw_frame(app, ui, slot, f, img, sub);
        edge_letters(app, ui, f, img, sub);
        caption(ui, sub, &frame_caption(f, title));
        if k > 0 {
            ui.painter().vline(
                sub.min.x,
                sub.y_range(),
                Stroke::new(1.0, Color32::from_gray(60)),
            );
        }
        if k == 0 {
            target = f.target;
            fitted = image_rect(sub, &f.lattice, 1.0, [0.0, 0.0]).size();
        }
    }
    // Zoom with the wheel over the view.
    if resp.hovered() {
        let lines = wheel_lines(ui);
        if lines != 0.0 {
            app.send(Command::Zoom(f64::from(lines * 0.15).exp()));
        }
    }
    view_drag(app, ui, &resp, area, target, fitted, true);
}

/// Four MPR panes: axial, coronal, sagittal and the oblique one following the projection.
pub fn mpr(app: &mut WorkstationApp, ui: &mut egui::Ui) {
    let area = ui.available_rect_before_wrap();
    let half = area.size() * 0.5;
    app.hovered_mpr = None;
    for pane in MprPane::ALL {
        let i = pane.index();
        let rect = Rect::from_min_size(
            area.min + vec2((i % 2) as f32 * half.x, (i / 2) as f32 * half.y),
            half,
        )
        .shrink(1.0);
        let resp = ui.interact(
            rect,
            ui.scope_id().with(("mpr", i)),
            Sense::click_and_drag(),
        );
        if resp.hovered() {
            app.hovered_mpr = Some(pane);
        }
        let Some(f) = app.ws.state.images.mpr.get(i).cloned() else {
            centred_note(ui, rect, pane.name());
            continue;
        };
        let img = image_rect(rect, &f.lattice, 1.0, [0.0, 0.0]);
        const SLOTS: [&str; 4] = ["mpr0", "mpr1", "mpr2", "mpr3"];
        draw_frame(app, ui, SLOTS[i], &f, img, rect);
        edge_letters(app, ui, &f, img, rect);
        // The crosshair: where the shared point lies in this pane's plane.
        let c = f
            .rotation
            .view_from_world(app.ws.state.mpr.cursor_mm.into());
        let (s, depth) = ([c.x, c.y], c.z);
        let at = screen_of(img, &f.lattice, s);
        let p = ui.painter_at(rect);
        let stroke = Stroke::new(1.0, theme::CROSSHAIR);
        p.hline(rect.x_range(), at.y, stroke);
        p.vline(at.x, rect.y_range(), stroke);
        caption(
            ui,
            rect,
            &format!(
                "{}  depth {depth:.1} mm  {}  {:.1} ms",
                pane.name(),
                f.method,
                f.ms
            ),
        );
        ui.painter().rect_stroke(
            rect,
            0.0,
            Stroke::new(1.0, Color32::from_gray(50)),
            egui::StrokeKind::Inside,
        );

        if resp.hovered() {
            let lines = wheel_lines(ui);
            if lines != 0.0 {
                let steps = lines.round() as i32;
                let steps = if steps == 0 {
                    lines.signum() as i32
                } else {
                    steps
                };
                app.send(Command::ScrollPane { pane, steps });
            }
        }
        let oblique = pane == MprPane::Oblique;
        let point = resp.clicked_by(PointerButton::Primary)
            || (!oblique && resp.dragged_by(PointerButton::Primary));
        if point && let Some(pos) = resp.interact_pointer_pos() {
            let s_mm = image_of(img, &f.lattice, pos);
            app.send(Command::PointInPane { pane, s_mm });
        }
        if oblique {
            view_drag(app, ui, &resp, rect, WindowTarget::Value, img.size(), false);
        } else if resp.dragged_by(PointerButton::Secondary) {
            let d = resp.drag_delta();
            if d != Vec2::ZERO {
                app.send(Command::DragWindow {
                    target: f.target,
                    dx: f64::from(d.x),
                    dy: f64::from(d.y),
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn screen_and_image_coordinates_invert() {
        let l = ImageLattice::new([64, 48], [0.5, 0.75]).unwrap();
        let img = Rect::from_min_size(pos2(10.0, 20.0), vec2(320.0, 360.0));
        for s in [[0.0, 0.0], [-7.5, 3.0], [15.0, -17.25]] {
            let back = image_of(img, &l, screen_of(img, &l, s));
            // f32 screen positions of a few hundred points: 1e-3 mm is far above their rounding.
            assert!(
                (back[0] - s[0]).abs() < 1e-3 && (back[1] - s[1]).abs() < 1e-3,
                "{s:?} {back:?}"
            );
        }
        // The image origin is the centre of pixel (32, 24).
        let o = screen_of(img, &l, [0.0, 0.0]);
        assert!((o.x - (10.0 + 32.5 / 64.0 * 320.0)).abs() < 1e-3);
    }

    #[test]
    fn images_keep_their_aspect_and_zoom_about_the_centre() {
        let l = ImageLattice::new([100, 50], [1.0, 1.0]).unwrap();
        let area = Rect::from_min_size(pos2(0.0, 0.0), vec2(400.0, 400.0));
        let r = image_rect(area, &l, 1.0, [0.0, 0.0]);
        assert_eq!(r.size(), vec2(400.0, 200.0));
        let z = image_rect(area, &l, 2.0, [0.0, 0.0]);
        assert_eq!(z.center(), r.center());
        assert_eq!(z.size(), vec2(800.0, 400.0));
    }
}
