//! The strip across the top of the window that says the robot on screen is simulated in the page,
//! so nobody takes the demo for a robot on a bench.

use egui::{Color32, RichText};

/// What the banner says.
pub const BANNER: &str = "Offline demo: a simulation running in this page, no robot connected";

/// The banner's background: amber, as the panel's "connecting" (something to notice, not an error).
const FILL: Color32 = Color32::from_rgb(0x6b, 0x4e, 0x10);

/// Draws the banner as a top panel of `ui`; call it before the other panels, so it spans them.
pub fn show_banner(ui: &mut egui::Ui) {
    egui::Panel::top("offline_demo_banner")
        .resizable(false)
        .frame(egui::Frame::new().fill(FILL).inner_margin(6.0))
        .show(ui, |ui| {
            ui.vertical_centered(|ui| {
                ui.label(RichText::new(BANNER).color(Color32::WHITE).strong());
            });
        });
}
