//! The window's background: cleared, not painted.
//!
//! egui's panels each fill their rectangle with the panel colour, and on a CPU renderer (Mesa's
//! lavapipe, the browser's SwiftShader) every filled pixel costs a texture sample and a blend: the
//! panels of a 1280×800 window are about half a million of them, each frame. A window clears its
//! surface to a colour for free before egui draws, so the app's panels are see-through and the
//! window is cleared to the panel colour instead ([`clear_color`]); the picture is the same.
//!
//! An offscreen render (egui_kittest, for the golden images and `--snapshot`) clears to
//! transparent and cannot be told otherwise, so there the app paints the panel colour once under
//! everything ([`Backdrop::Painted`]).

/// How the background behind the panels gets its colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backdrop {
    /// The surface is cleared to [`clear_color`] before egui draws (a window, native or web).
    Cleared,
    /// The app paints it, for a renderer that clears to transparent (offscreen).
    Painted,
}

/// The colour a window clears to before egui draws: the panels' own.
pub fn clear_color(visuals: &egui::Visuals) -> [f32; 4] {
    visuals.panel_fill.to_normalized_gamma_f32()
}

/// A panel's frame with its margins but no fill: the background shows through.
pub fn panel_frame(style: &egui::Style) -> egui::Frame {
    egui::Frame::side_top_panel(style).fill(egui::Color32::TRANSPARENT)
}

/// Paints the background under everything if `backdrop` says the app must.
pub fn paint(ctx: &egui::Context, backdrop: Backdrop) {
    if backdrop == Backdrop::Painted {
        let fill = ctx.global_style().visuals.panel_fill;
        ctx.layer_painter(egui::LayerId::background())
            .rect_filled(ctx.content_rect(), 0.0, fill);
    }
}
