//! The replay timeline: a strip above the current plots while the server replays a recording
//! (`delta-server replay FILE.mcap`), with play/pause, the position as a slider over the whole
//! recording, the position and length as text, and the playback speeds.
//!
//! The slider follows the server's position, except while it is being dragged: then it shows where
//! the person is dragging to, and the seek goes out once, when it is let go (or at once for a click
//! on the track or a typed value), so a drag is one seek and the replay does not stutter through
//! every position on the way.

use delta_core::protocol::{ClientMessage, ReplayControl, ReplayStatus};
use egui::{Align, Button, Layout, RichText, Slider, Ui};

use crate::panel::{committed, hint};
use crate::status::AMBER;

/// The playback speeds offered (the server takes 0.05-20).
pub const SPEEDS: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
/// Height of the strip, points.
pub const HEIGHT: f32 = 36.0;

/// The slider's state between frames.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scrub {
    /// Where the slider is being dragged to, s, while it is.
    held: Option<f64>,
}

/// "0.25×", "1×".
pub fn speed_label(speed: f64) -> String {
    format!("{speed}×")
}

/// `seconds` as mm:ss.s ("01:23.4"); minutes go past 59 rather than adding hours. Anything not a
/// finite number reads "--:--.-"; negative times read as zero.
pub fn clock(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "--:--.-".to_owned();
    }
    // Round once, to tenths, so 59.96 s reads 01:00.0 rather than 00:60.0 (saturates far out).
    let tenths = (seconds.max(0.0) * 10.0).round() as u64;
    let (minutes, rest) = (tenths / 600, tenths % 600);
    format!("{minutes:02}:{:02}.{}", rest / 10, rest % 10)
}

/// Draws the strip for `replay`; `enabled` is false while the replay cannot be steered from here
/// (not connected, or someone else holds control, as `locked` says). Returns the commands asked for.
pub fn show(
    ui: &mut Ui,
    replay: &ReplayStatus,
    enabled: bool,
    locked: Option<&str>,
    scrub: &mut Scrub,
) -> Vec<ClientMessage> {
    let mut commands = Vec::new();
    let duration = if replay.duration.is_finite() {
        replay.duration.max(0.0)
    } else {
        0.0
    };
    let position = if replay.position.is_finite() {
        replay.position.clamp(0.0, duration)
    } else {
        0.0
    };
    ui.horizontal_centered(|ui| {
        ui.label(RichText::new("Replay").strong());
        let (label, command) = if replay.paused {
            ("Play", ReplayControl::Play { speed: None })
        } else {
            ("Pause", ReplayControl::Pause)
        };
        let toggle = Button::new(label).min_size(egui::vec2(56.0, 24.0));
        if ui.add_enabled(enabled, toggle).clicked() {
            commands.push(ClientMessage::Replay(command));
        }
        // The speeds and the time from the right; the slider takes what is left between.
        ui.with_layout(Layout::right_to_left(Align::Center), |ui| {
            for speed in SPEEDS.iter().rev().copied() {
                let selected = (replay.speed - speed).abs() < 1e-6;
                let button = Button::selectable(selected, speed_label(speed));
                let response = ui
                    .add_enabled(enabled, button)
                    .on_hover_text("Play at this speed");
                if response.clicked() {
                    commands.push(ClientMessage::Replay(ReplayControl::Play {
                        speed: Some(speed),
                    }));
                }
            }
            if !SPEEDS.iter().any(|s| (replay.speed - s).abs() < 1e-6) {
                hint(ui, &format!("at {:.2}×", replay.speed));
            }
            if let Some(reason) = locked {
                ui.label(RichText::new(reason).color(AMBER));
            }
            let shown = scrub.held.unwrap_or(position);
            ui.monospace(format!("{} / {}", clock(shown), clock(duration)));
            commands.extend(seek_slider(
                ui,
                enabled && duration > 0.0,
                position,
                duration,
                scrub,
            ));
        });
    });
    commands
}

/// The position slider over `[0, duration]`: the seek to send, once the person has let go.
fn seek_slider(
    ui: &mut Ui,
    enabled: bool,
    position: f64,
    duration: f64,
    scrub: &mut Scrub,
) -> Option<ClientMessage> {
    ui.spacing_mut().slider_width = (ui.available_width() - 8.0).max(40.0);
    let mut value = scrub.held.unwrap_or(position);
    let slider = Slider::new(&mut value, 0.0..=duration)
        .show_value(false)
        // The part played so far, filled: where in the recording one is, at a glance.
        .trailing_fill(true)
        .clamping(egui::SliderClamping::Always);
    let response = ui
        .add_enabled(enabled, slider)
        .accessible_name("position")
        .on_hover_text("Drag to seek; the replay jumps there when let go");
    if committed(&response) {
        scrub.held = None;
        return value
            .is_finite()
            .then_some(ClientMessage::Replay(ReplayControl::Seek {
                position: value,
            }));
    }
    scrub.held = response.dragged().then_some(value);
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clocks_read_minutes_seconds_and_tenths() {
        assert_eq!(clock(0.0), "00:00.0");
        assert_eq!(clock(83.44), "01:23.4");
        assert_eq!(clock(59.96), "01:00.0");
        assert_eq!(clock(3600.0), "60:00.0");
        assert_eq!(clock(-3.0), "00:00.0");
        assert_eq!(clock(f64::NAN), "--:--.-");
        assert_eq!(clock(f64::INFINITY), "--:--.-");
        assert!(clock(1e30).len() > 7, "far out, not a panic");
        assert_eq!(speed_label(0.25), "0.25×");
        assert_eq!(speed_label(1.0), "1×");
    }
}
