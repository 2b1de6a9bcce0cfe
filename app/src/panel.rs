//! The side panel: link, readouts and controls, top to bottom. It shows what it is given and
//! returns the commands the person asked for; sending them is the app's business.
//!
//! Units: the protocol is SI; the panel shows millimetres, degrees and amperes.

use delta_core::protocol::{ClientMessage, JointStatus, State};
use egui::{Button, Color32, Grid, RichText, Ui};

use crate::connection::LinkStatus;
use crate::jog::{self, DIRECTIONS, STEPS_MM};
use crate::view3d::scene::status_color;

/// What the panel shows.
pub struct PanelModel<'a> {
    /// The link's status.
    pub status: LinkStatus,
    /// True when rendering a snapshot (no server at all).
    pub snapshot: bool,
    /// The server URL, when live.
    pub url: Option<&'a str>,
    /// The robot's name and the server's driver, once known.
    pub robot: Option<(&'a str, &'a str)>,
    /// The latest state, once known.
    pub state: Option<&'a State>,
    /// The outcome of the last command, for people.
    pub note: Option<&'a Note>,
}

/// The outcome of the last command or a notice from the server.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// What happened.
    pub text: String,
    /// True when something was refused or could not be sent.
    pub is_error: bool,
}

const AMBER: Color32 = Color32::from_rgb(255, 176, 0);
const RED: Color32 = Color32::from_rgb(232, 56, 56);
const GREEN: Color32 = Color32::from_rgb(110, 200, 120);

/// Draws the panel into `ui`; `step_mm` is the selected jog step, which the selector may change.
/// Returns the commands to send, in the order they were asked for.
pub fn show(ui: &mut Ui, model: &PanelModel<'_>, step_mm: &mut f64) -> Vec<ClientMessage> {
    let mut commands = Vec::new();
    ui.heading("delta-teleop");
    link(ui, model);
    ui.separator();
    match model.state {
        Some(state) => {
            positions(ui, state);
            ui.add_space(6.0);
            joints(ui, state);
            alarms(ui, state);
        }
        None => {
            ui.label(RichText::new("no state yet").color(Color32::GRAY));
        }
    }
    ui.separator();
    let can_send = matches!(model.status, LinkStatus::Connected | LinkStatus::Offline);
    jogging(ui, can_send, step_mm, &mut commands);
    ui.separator();
    actions(ui, can_send, &mut commands);
    if let Some(note) = model.note {
        ui.add_space(4.0);
        let colour = if note.is_error { RED } else { Color32::GRAY };
        ui.label(RichText::new(&note.text).color(colour));
    }
    commands
}

fn link(ui: &mut Ui, model: &PanelModel<'_>) {
    Grid::new("link").num_columns(2).show(ui, |ui| {
        ui.label("Link");
        let (text, colour) = match (model.snapshot, model.status) {
            (true, _) => ("snapshot", Color32::GRAY),
            (false, LinkStatus::Connected) => ("connected", GREEN),
            (false, LinkStatus::Connecting) => ("connecting", AMBER),
            (false, LinkStatus::Disconnected) => ("disconnected, retrying", RED),
            (false, LinkStatus::Offline) => ("offline", Color32::GRAY),
        };
        ui.label(RichText::new(text).color(colour).strong());
        ui.end_row();
        if let Some(url) = model.url {
            ui.label("Server");
            ui.label(url);
            ui.end_row();
        }
        if let Some((robot, driver)) = model.robot {
            ui.label("Robot");
            ui.label(format!("{robot} ({driver})"));
            ui.end_row();
        }
    });
}

fn positions(ui: &mut Ui, state: &State) {
    Grid::new("positions")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            ui.label("mm");
            for axis in ["X", "Y", "Z"] {
                ui.label(RichText::new(axis).strong());
            }
            ui.end_row();
            for (name, p) in [("End effector", &state.ee), ("Target", &state.target)] {
                ui.label(name);
                for c in p {
                    ui.monospace(fixed(c * 1e3, 3));
                }
                ui.end_row();
            }
        });
}

fn joints(ui: &mut Ui, state: &State) {
    Grid::new("joints")
        .num_columns(5)
        .striped(true)
        .show(ui, |ui| {
            for title in ["Joint", "θ (°)", "θ target (°)", "I / limit (A)", "Status"] {
                ui.label(RichText::new(title).strong());
            }
            ui.end_row();
            for (i, joint) in state.joints.iter().enumerate() {
                ui.label(format!("{}", i + 1));
                ui.monospace(fixed(joint.theta.to_degrees(), 2));
                ui.monospace(fixed(joint.theta_target.to_degrees(), 2));
                ui.monospace(format!(
                    "{} / {}",
                    fixed(joint.current, 2),
                    fixed(joint.current_limit, 1)
                ));
                ui.label(
                    RichText::new(status_label(joint.status)).color(status_color(joint.status)),
                );
                ui.end_row();
            }
        });
}

fn alarms(ui: &mut Ui, state: &State) {
    if state.estop {
        ui.add_space(4.0);
        ui.label(
            RichText::new("E-STOP LATCHED: coils unpowered, Reset to resume")
                .color(RED)
                .strong(),
        );
    }
    if let Some(fault) = &state.fault {
        ui.add_space(4.0);
        ui.label(RichText::new(format!("Fault: {fault}")).color(RED).strong());
    }
}

fn jogging(ui: &mut Ui, enabled: bool, step_mm: &mut f64, commands: &mut Vec<ClientMessage>) {
    ui.label(RichText::new("Jog").strong());
    ui.horizontal(|ui| {
        ui.label("Step");
        for step in STEPS_MM {
            ui.selectable_value(step_mm, step, jog::step_label(step));
        }
    });
    Grid::new("jog buttons").num_columns(3).show(ui, |ui| {
        // Top row +X +Y +Z, bottom row -X -Y -Z: each axis in its own column.
        for row in [[0, 2, 4], [1, 3, 5]] {
            for i in row {
                let direction = &DIRECTIONS[i];
                let button = Button::new(RichText::new(direction.label).monospace())
                    .min_size(egui::vec2(56.0, 28.0));
                if ui.add_enabled(enabled, button).clicked() {
                    commands.push(direction.jog(*step_mm));
                }
            }
            ui.end_row();
        }
    });
    ui.label(
        RichText::new("Keys: arrows jog X and Y, Page Up / Page Down jog Z")
            .small()
            .color(Color32::GRAY),
    );
}

fn actions(ui: &mut Ui, enabled: bool, commands: &mut Vec<ClientMessage>) {
    ui.horizontal(|ui| {
        let size = egui::vec2(72.0, 32.0);
        if ui
            .add_enabled(enabled, Button::new("Home").min_size(size))
            .clicked()
        {
            commands.push(ClientMessage::Home);
        }
        // Always clickable: if it cannot be sent the note says so, rather than a greyed button.
        let estop = Button::new(RichText::new("E-stop").strong().color(Color32::WHITE))
            .fill(Color32::from_rgb(176, 32, 32))
            .min_size(size);
        if ui.add(estop).clicked() {
            commands.push(ClientMessage::Estop);
        }
        let reset = Button::new("Reset").min_size(size);
        if ui
            .add_enabled(enabled, reset)
            .on_hover_text("Clear a latched e-stop or fault")
            .clicked()
        {
            commands.push(ClientMessage::Reset);
        }
    });
}

/// The word for a joint status, as the protocol spells it.
pub fn status_label(status: JointStatus) -> &'static str {
    match status {
        JointStatus::Tracking => "tracking",
        JointStatus::Limiting => "limiting",
        JointStatus::Saturated => "saturated",
        JointStatus::Estop => "estop",
        JointStatus::Fault => "fault",
    }
}

/// `value` with `decimals` places, without a "-0.000" for values that round to zero, and with a
/// leading space for positive values so columns of mixed signs line up in a monospace font.
pub fn fixed(value: f64, decimals: usize) -> String {
    if !value.is_finite() {
        return format!("{value}");
    }
    let text = format!("{value:.decimals$}");
    let zero = text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.');
    if zero || !text.starts_with('-') {
        format!(" {}", text.trim_start_matches('-'))
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::fixed;

    #[test]
    fn fixed_has_no_negative_zero() {
        assert_eq!(fixed(-1e-9, 3), " 0.000");
        assert_eq!(fixed(-1.5, 1), "-1.5");
        assert_eq!(fixed(160.0, 3), " 160.000");
        assert_eq!(fixed(f64::NAN, 3), "NaN");
    }
}
