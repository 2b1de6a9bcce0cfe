//! How a joint's state reads at a glance: one word and one colour per joint, shared by the panel's
//! badges, the current plots and the actuator tint in the 3D view, so a joint looks the same
//! everywhere.
//!
//! Green: tracking. Amber: the current limit holds it (status `limiting`, or its PID `paused`).
//! Red: unpowered by the e-stop or a fault. Blue: at the driver's PWM or current limit.

use delta_core::protocol::{JointState, JointStatus};
use egui::{Color32, CornerRadius, Frame, Margin, Response, RichText, Ui};

/// Tracking.
pub const GREEN: Color32 = Color32::from_rgb(110, 200, 120);
/// Limiting, and warnings.
pub const AMBER: Color32 = Color32::from_rgb(255, 176, 0);
/// E-stop, fault, errors.
pub const RED: Color32 = Color32::from_rgb(232, 56, 56);
/// Saturated: blue, so it cannot be mistaken for amber limiting on a dim screen.
pub const BLUE: Color32 = Color32::from_rgb(80, 150, 240);

/// A joint's word and colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JointLook {
    /// The status word, as the protocol spells it (`paused` when only the PID flag says so).
    pub label: &'static str,
    /// Its colour.
    pub colour: Color32,
    /// True when the current limit holds the joint: amber in the plots, the badge, the actuator.
    pub limiting: bool,
}

/// The look of `joint`. Unpowered (red) wins over limiting (amber), which wins over saturated
/// (blue): the most urgent thing shows.
pub fn joint_look(joint: &JointState) -> JointLook {
    let look = |label, colour, limiting| JointLook {
        label,
        colour,
        limiting,
    };
    match joint.status {
        JointStatus::Estop | JointStatus::Fault => look(status_label(joint.status), RED, false),
        JointStatus::Limiting => look("limiting", AMBER, true),
        _ if joint.paused => look("paused", AMBER, true),
        JointStatus::Saturated => look("saturated", BLUE, false),
        JointStatus::Tracking => look("tracking", GREEN, false),
    }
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

/// A badge: the status word in dark text on a rounded patch of its colour, which reads from
/// across the room where coloured text alone does not.
pub fn badge(ui: &mut Ui, look: JointLook) -> Response {
    Frame::new()
        .fill(look.colour)
        .corner_radius(CornerRadius::same(6))
        .inner_margin(Margin::symmetric(6, 1))
        .show(ui, |ui| {
            ui.label(
                RichText::new(look.label)
                    .color(Color32::from_rgb(20, 20, 24))
                    .strong(),
            )
        })
        .inner
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(status: JointStatus, paused: bool) -> JointState {
        JointState {
            status,
            paused,
            ..JointState::default()
        }
    }

    #[test]
    fn the_most_urgent_state_shows() {
        assert_eq!(
            joint_look(&joint(JointStatus::Tracking, false)).colour,
            GREEN
        );
        assert_eq!(
            joint_look(&joint(JointStatus::Limiting, false)).colour,
            AMBER
        );
        let paused = joint_look(&joint(JointStatus::Tracking, true));
        assert_eq!((paused.label, paused.colour), ("paused", AMBER));
        assert!(joint_look(&joint(JointStatus::Saturated, true)).limiting);
        assert_eq!(
            joint_look(&joint(JointStatus::Saturated, false)).colour,
            BLUE
        );
        let estop = joint_look(&joint(JointStatus::Estop, true));
        assert_eq!((estop.label, estop.colour), ("estop", RED));
        assert_eq!(joint_look(&joint(JointStatus::Fault, false)).label, "fault");
    }
}
