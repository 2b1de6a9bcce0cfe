//! The side panel: link, readouts and controls, top to bottom. It shows what it is given and
//! returns the commands the person asked for; sending them is the app's business.
//!
//! Units: the protocol is SI; the panel shows millimetres, degrees, amperes and newtons.

use delta_core::protocol::{ClientMessage, JointStatus, State};
use egui::{Button, Color32, DragValue, Grid, RichText, Ui};

use crate::connection::LinkStatus;
use crate::jog::{self, DIRECTIONS, STEPS_MM};
use crate::push::{self, PANEL_RANGE_N, PANEL_STEP_N};
use crate::view3d::forces::MIN_ARROW_FORCE_N;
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

/// What the person has set in the panel, kept between frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controls {
    /// The selected jog step, mm.
    pub step_mm: f64,
    /// The force the `Push` button sends, N, robot frame.
    pub push_n: [f64; 3],
}

impl Default for Controls {
    fn default() -> Self {
        Self {
            step_mm: jog::DEFAULT_STEP_MM,
            push_n: [0.0; 3],
        }
    }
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

/// Draws the panel into `ui`; `controls` are the jog step and push force, which the panel's
/// selectors change. Returns the commands to send, in the order they were asked for.
pub fn show(ui: &mut Ui, model: &PanelModel<'_>, controls: &mut Controls) -> Vec<ClientMessage> {
    let mut commands = Vec::new();
    ui.heading("delta-teleop");
    link(ui, model);
    ui.separator();
    match model.state {
        Some(state) => {
            positions(ui, state);
            ui.add_space(6.0);
            joints(ui, state);
            ui.add_space(6.0);
            drive(ui, state);
            alarms(ui, state);
        }
        None => {
            ui.label(RichText::new("no state yet").color(Color32::GRAY));
        }
    }
    ui.separator();
    let can_send = matches!(model.status, LinkStatus::Connected | LinkStatus::Offline);
    jogging(ui, can_send, &mut controls.step_mm, &mut commands);
    ui.separator();
    pushing(
        ui,
        can_send,
        &mut controls.push_n,
        model.state,
        &mut commands,
    );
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

/// Where each joint is and what it is doing: angle, target, encoder counts, status.
fn joints(ui: &mut Ui, state: &State) {
    Grid::new("joints")
        .num_columns(5)
        .striped(true)
        .show(ui, |ui| {
            for title in ["Joint", "θ (°)", "θ target (°)", "Encoder", "Status"] {
                ui.label(RichText::new(title).strong());
            }
            ui.end_row();
            for (i, joint) in state.joints.iter().enumerate() {
                ui.label(format!("{}", i + 1));
                ui.monospace(fixed(joint.theta.to_degrees(), 2));
                ui.monospace(fixed(joint.theta_target.to_degrees(), 2));
                ui.monospace(format!("{:>6}", joint.encoder_counts));
                ui.label(
                    RichText::new(status_label(joint.status)).color(status_color(joint.status)),
                );
                ui.end_row();
            }
        });
}

/// What each joint's drive does: the measured current beside the one the static model expects
/// for the measured pose (a gap between them is an external load, or a push), the limit, the
/// signed PWM duty and the leg spring's tension. A grid of its own so the panel stays 360 pt wide.
fn drive(ui: &mut Ui, state: &State) {
    Grid::new("drive")
        .num_columns(6)
        .striped(true)
        .show(ui, |ui| {
            for (title, hover) in [
                ("Joint", ""),
                ("I (A)", "measured coil current"),
                (
                    "expected",
                    "the current the static model needs to hold this pose, A",
                ),
                ("limit", "the current this joint may draw now, A"),
                ("PWM", "signed duty, ±255"),
                ("Spring (N)", "tension of the leg spring"),
            ] {
                let label = ui.label(RichText::new(title).strong());
                if !hover.is_empty() {
                    label.on_hover_text(hover);
                }
            }
            ui.end_row();
            for (i, joint) in state.joints.iter().enumerate() {
                ui.label(format!("{}", i + 1));
                ui.monospace(fixed(joint.current, 2));
                ui.monospace(fixed(joint.current_expected, 2));
                ui.monospace(fixed(joint.current_limit, 1));
                ui.monospace(format!("{:>4}", joint.pwm));
                ui.monospace(fixed(joint.spring_force, 2));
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

/// The push panel: a force per axis, `Push` to hold it on the platform, `Release` to let go,
/// and the force the server reports applied (amber while there is one).
fn pushing(
    ui: &mut Ui,
    enabled: bool,
    push_n: &mut [f64; 3],
    state: Option<&State>,
    commands: &mut Vec<ClientMessage>,
) {
    ui.horizontal(|ui| {
        ui.label(RichText::new("Push (N)").strong());
        ui.label(RichText::new("simulator only").small().color(Color32::GRAY));
    });
    ui.horizontal(|ui| {
        for (value, axis) in push_n.iter_mut().zip(["Fx", "Fy", "Fz"]) {
            // The prefix names the widget (for people and for accessibility alike).
            let drag = DragValue::new(value)
                .prefix(format!("{axis} "))
                .range(-PANEL_RANGE_N..=PANEL_RANGE_N)
                .speed(PANEL_STEP_N)
                .fixed_decimals(1);
            ui.add_sized([72.0, 22.0], drag);
        }
    });
    ui.horizontal(|ui| {
        let size = egui::vec2(72.0, 28.0);
        if ui
            .add_enabled(enabled, Button::new("Push").min_size(size))
            .on_hover_text("Hold this force on the platform until released")
            .clicked()
        {
            commands.push(push::push(*push_n));
        }
        if ui
            .add_enabled(enabled, Button::new("Release").min_size(size))
            .clicked()
        {
            commands.push(push::release());
        }
    });
    if let Some(state) = state {
        let f = state.force_ext;
        let magnitude = f.iter().map(|c| c * c).sum::<f64>().sqrt();
        let pushed = magnitude > MIN_ARROW_FORCE_N;
        let colour = if pushed { AMBER } else { Color32::GRAY };
        ui.horizontal(|ui| {
            ui.label(RichText::new("Applied").color(colour));
            let vector = format!(
                "({}, {}, {}) N",
                fixed(f[0], 2),
                fixed(f[1], 2),
                fixed(f[2], 2)
            );
            ui.label(RichText::new(vector).monospace().color(colour));
            ui.label(RichText::new(format!("|F| {magnitude:.2} N")).color(colour));
        });
    }
    ui.label(
        RichText::new("Or shift+drag the 3D view to push by hand")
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
