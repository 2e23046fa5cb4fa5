//! A calm dark theme: dark neutral grays, one muted blue accent, slightly larger type.

use egui::{Color32, FontFamily, FontId, TextStyle};

/// The accent colour (selection, crosshair of the active pane).
pub const ACCENT: Color32 = Color32::from_rgb(92, 148, 214);
/// Crosshair lines.
pub const CROSSHAIR: Color32 = Color32::from_rgba_premultiplied(220, 180, 60, 200);
/// Errors.
pub const ERROR: Color32 = Color32::from_rgb(232, 110, 100);
/// Secondary text.
pub const DIM: Color32 = Color32::from_gray(150);
/// Behind the images.
pub const VIEW_BG: Color32 = Color32::from_gray(12);
/// The orientation letters at the panes' edges (R/L, A/P, S/I), as clinical viewers colour them.
pub const LETTERS: Color32 = Color32::from_rgb(240, 200, 90);

/// Applies the theme to `ctx`.
pub fn apply(ctx: &egui::Context) {
    ctx.set_theme(egui::Theme::Dark);
    ctx.style_mut_of(egui::Theme::Dark, |style| {
        style.text_styles = [
            (
                TextStyle::Heading,
                FontId::new(16.0, FontFamily::Proportional),
            ),
            (TextStyle::Body, FontId::new(13.5, FontFamily::Proportional)),
            (
                TextStyle::Button,
                FontId::new(13.5, FontFamily::Proportional),
            ),
            (
                TextStyle::Small,
                FontId::new(11.5, FontFamily::Proportional),
            ),
            (
                TextStyle::Monospace,
                FontId::new(12.5, FontFamily::Monospace),
            ),
        ]
        .into();
        style.spacing.item_spacing = egui::vec2(8.0, 6.0);
        style.spacing.button_padding = egui::vec2(8.0, 3.0);
        let v = &mut style.visuals;
        v.panel_fill = Color32::from_gray(27);
        v.window_fill = Color32::from_gray(30);
        v.extreme_bg_color = Color32::from_gray(18);
        v.selection.bg_fill = ACCENT.linear_multiply(0.6);
        v.hyperlink_color = ACCENT;
    });
}
