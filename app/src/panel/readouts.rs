//! What the robot is doing, in three tables: where it is, where each joint is (with its status
//! badge), and what each joint's drive does.

use delta_core::protocol::State;
use egui::{Grid, RichText, Ui};

use super::fixed;
use crate::status::{badge, joint_look};

/// End effector, target and setpoint, mm. The setpoint is what the joints track now: the target
/// shaped by the speed limits, a point on a trajectory, or the admittance model's position.
pub fn positions(ui: &mut Ui, state: &State) {
    Grid::new("positions")
        .num_columns(4)
        .striped(true)
        .show(ui, |ui| {
            ui.label("mm");
            for axis in ["X", "Y", "Z"] {
                ui.label(RichText::new(axis).strong());
            }
            ui.end_row();
            for (name, p) in [
                ("End effector", &state.ee),
                ("Target", &state.target),
                ("Setpoint", &state.setpoint),
            ] {
                ui.label(name);
                for c in p {
                    ui.monospace(fixed(c * 1e3, 3));
                }
                ui.end_row();
            }
        });
}

/// Where each joint is and what it is doing: angle, target, encoder counts, status badge.
pub fn joints(ui: &mut Ui, state: &State) {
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
                badge(ui, joint_look(joint));
                ui.end_row();
            }
        });
}

/// What each joint's drive does: the measured current beside the one the static model expects
/// for the measured pose (a gap between them is an external load, or a push), the limit, the
/// signed PWM duty and the leg spring's tension. A grid of its own so the panel stays 360 pt wide.
pub fn drive(ui: &mut Ui, state: &State) {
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
