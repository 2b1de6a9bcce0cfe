//! Jogging: the six jog buttons, their keys and the step sizes, as protocol commands.
//!
//! Steps are chosen in millimetres (what people think in) and sent in metres (what the protocol
//! carries). Each button click or key press sends exactly one jog of one step.

use delta_core::protocol::{ClientMessage, Jog};
use egui::Key;

/// The step sizes offered, mm.
pub const STEPS_MM: [f64; 4] = [0.1, 0.5, 1.0, 2.0];
/// The step selected at start, mm.
pub const DEFAULT_STEP_MM: f64 = 1.0;

/// One jog direction: its button label, its key and the unit vector it moves along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// The button label, e.g. `+X`.
    pub label: &'static str,
    /// The key that does the same.
    pub key: Key,
    /// Unit direction in the robot frame.
    pub unit: [f64; 3],
}

/// All six directions in button order: +X -X, +Y -Y, +Z -Z.
pub const DIRECTIONS: [Direction; 6] = [
    Direction {
        label: "+X",
        key: Key::ArrowRight,
        unit: [1.0, 0.0, 0.0],
    },
    Direction {
        label: "-X",
        key: Key::ArrowLeft,
        unit: [-1.0, 0.0, 0.0],
    },
    Direction {
        label: "+Y",
        key: Key::ArrowUp,
        unit: [0.0, 1.0, 0.0],
    },
    Direction {
        label: "-Y",
        key: Key::ArrowDown,
        unit: [0.0, -1.0, 0.0],
    },
    Direction {
        label: "+Z",
        key: Key::PageUp,
        unit: [0.0, 0.0, 1.0],
    },
    Direction {
        label: "-Z",
        key: Key::PageDown,
        unit: [0.0, 0.0, -1.0],
    },
];

impl Direction {
    /// The jog command for one step of `step_mm` millimetres this way.
    pub fn jog(&self, step_mm: f64) -> ClientMessage {
        let [dx, dy, dz] = self.unit.map(|u| u * step_mm * 1e-3);
        ClientMessage::Jog(Jog { dx, dy, dz })
    }
}

/// The jogs for the jog keys pressed this frame (none while a text field has the keyboard).
pub fn from_keys(ctx: &egui::Context, step_mm: f64) -> Vec<ClientMessage> {
    if ctx.text_edit_focused() {
        return Vec::new();
    }
    ctx.input(|input| {
        DIRECTIONS
            .iter()
            .filter(|d| input.key_pressed(d.key))
            .map(|d| d.jog(step_mm))
            .collect()
    })
}

/// "0.1 mm", "1 mm": a step for its selector button.
pub fn step_label(step_mm: f64) -> String {
    format!("{step_mm} mm")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_millimetre_is_a_thousandth_of_a_metre() {
        assert_eq!(
            DIRECTIONS[0].jog(1.0),
            ClientMessage::Jog(Jog {
                dx: 0.001,
                dy: 0.0,
                dz: 0.0
            })
        );
        let ClientMessage::Jog(jog) = DIRECTIONS[5].jog(0.5) else {
            panic!("not a jog")
        };
        assert!((jog.dz + 0.0005).abs() < 1e-15 && jog.dx == 0.0 && jog.dy == 0.0);
    }

    #[test]
    fn labels_are_exact() {
        let labels: Vec<_> = DIRECTIONS.iter().map(|d| d.label).collect();
        assert_eq!(labels, ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]);
        assert_eq!(step_label(0.1), "0.1 mm");
        assert_eq!(step_label(2.0), "2 mm");
    }
}
