//! The Wall section: the virtual wall the haptic modes render, a horizontal surface the platform
//! is pushed back from when it goes below it.
//!
//! Heights are shown in millimetres from home (+ up), which is what a person means by "2 mm
//! below where it rests", and sent as the absolute height in metres the protocol carries.
//! Stiffness is shown in N/mm (1 N/mm is a firm surface under a finger) and sent in N/m.

use delta_core::limits;
use delta_core::protocol::{ClientMessage, Wall, WallRequest};
use egui::{Checkbox, DragValue, Ui};

use super::synced::Synced;
use super::{Controls, PanelModel, RobotFacts, committed, hint};

/// Heights offered when the robot's range is not known yet, ± mm.
const FALLBACK_HEIGHT_RANGE_MM: f64 = 200.0;

/// The wall's fields, in the panel's units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallFields {
    /// Height from home, mm (from z = 0 while home is not known).
    pub height_mm: Synced<f64>,
    /// Stiffness, N/mm.
    pub stiffness_n_per_mm: Synced<f64>,
    /// Damping, N·s/m.
    pub damping: Synced<f64>,
}

impl Default for WallFields {
    fn default() -> Self {
        Self {
            height_mm: Synced::new(-2.0),
            stiffness_n_per_mm: Synced::new(1.0),
            damping: Synced::new(0.0),
        }
    }
}

impl WallFields {
    /// Takes the server's wall into the fields, where it changed.
    pub fn follow(&mut self, wall: &Wall, facts: Option<&RobotFacts>) {
        self.height_mm.follow((wall.z - home_z(facts)) * 1e3);
        self.stiffness_n_per_mm.follow(wall.stiffness * 1e-3);
        self.damping.follow(wall.damping);
    }

    /// Shows the server's values again at the next state.
    pub fn forget(&mut self) {
        self.height_mm.forget();
        self.stiffness_n_per_mm.forget();
        self.damping.forget();
    }

    /// The wall these fields describe, `enabled` or not, in the protocol's units.
    pub fn request(&self, enabled: bool, facts: Option<&RobotFacts>) -> WallRequest {
        WallRequest {
            enabled,
            z: Some(home_z(facts) + self.height_mm.value * 1e-3),
            stiffness: Some(self.stiffness_n_per_mm.value * 1e3),
            damping: Some(self.damping.value),
            inertia: None,
        }
    }
}

/// Home's height, m; 0 while the robot is not known.
fn home_z(facts: Option<&RobotFacts>) -> f64 {
    facts.map_or(0.0, |f| f.home[2])
}

/// "off", or "on, home -2.00 mm, 1.00 N/mm".
pub fn summary(wall: &Wall, facts: Option<&RobotFacts>) -> String {
    if !wall.enabled {
        return "off".to_owned();
    }
    let stiffness = wall.stiffness * 1e-3;
    match facts {
        Some(f) => format!(
            "on, home {:+.2} mm, {stiffness:.2} N/mm",
            (wall.z - f.home[2]) * 1e3
        ),
        None => format!("on, z {:.2} mm, {stiffness:.2} N/mm", wall.z * 1e3),
    }
}

/// On or off (sent at once, the rest kept), height, stiffness and damping (each sent with the
/// others when let go).
pub fn show(
    ui: &mut Ui,
    enabled: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    let Some(state) = model.state else {
        hint(ui, "no state yet");
        return;
    };
    let facts = model.facts;
    let fields = &mut controls.wall;
    let mut on = state.wall.enabled;
    if ui
        .add_enabled(enabled, Checkbox::new(&mut on, "wall on"))
        .changed()
    {
        commands.push(ClientMessage::Wall(WallRequest {
            enabled: on,
            z: None,
            stiffness: None,
            damping: None,
            inertia: None,
        }));
    }
    let range = facts
        .map(|f| f.wall_range.map(|z| (z - f.home[2]) * 1e3))
        .filter(|r| r.iter().all(|z| z.is_finite()))
        .map_or(
            -FALLBACK_HEIGHT_RANGE_MM..=FALLBACK_HEIGHT_RANGE_MM,
            |[a, b]| a.min(b)..=a.max(b),
        );
    let mut changed = false;
    ui.horizontal(|ui| {
        let height = DragValue::new(&mut fields.height_mm.value)
            .prefix("height ")
            .suffix(" mm")
            .range(range)
            .speed(0.05)
            .fixed_decimals(2)
            .update_while_editing(false);
        changed |= committed(&ui.add_enabled(enabled, height));
        let from = if facts.is_some() {
            "from home, + up"
        } else {
            "z"
        };
        hint(ui, from);
    });
    ui.horizontal(|ui| {
        let stiffness = DragValue::new(&mut fields.stiffness_n_per_mm.value)
            .prefix("stiffness ")
            .suffix(" N/mm")
            // N/mm; the server refuses what its passivity limit does not allow.
            .range(limits::VIRTUAL_STIFFNESS.scaled(1e-3))
            .speed(0.01)
            .fixed_decimals(2)
            .update_while_editing(false);
        changed |= committed(&ui.add_enabled(enabled, stiffness));
        let damping = DragValue::new(&mut fields.damping.value)
            .prefix("damping ")
            .suffix(" N·s/m")
            .range(limits::VIRTUAL_DAMPING.range())
            .speed(0.1)
            .fixed_decimals(1)
            .update_while_editing(false);
        changed |= committed(&ui.add_enabled(enabled, damping));
    });
    if changed {
        commands.push(ClientMessage::Wall(
            fields.request(state.wall.enabled, facts),
        ));
    }
    hint(
        ui,
        "Felt in admittance and impedance modes; stiffer or more damped than the device can \
         render passively is refused",
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_are_from_home_and_stiffness_is_per_millimetre() {
        let facts = RobotFacts {
            home: [0.0, 0.0, 0.16],
            wall_range: [0.12, 0.2],
            max_speed: 0.02,
        };
        let wall = Wall {
            enabled: true,
            z: 0.158,
            stiffness: 1500.0,
            damping: 2.0,
            inertia: 0.0,
        };
        let mut fields = WallFields::default();
        fields.follow(&wall, Some(&facts));
        assert!((fields.height_mm.value + 2.0).abs() < 1e-9);
        assert!((fields.stiffness_n_per_mm.value - 1.5).abs() < 1e-12);
        let request = fields.request(true, Some(&facts));
        assert!((request.z.expect("z") - 0.158).abs() < 1e-12);
        assert_eq!(request.stiffness, Some(1500.0));
        assert_eq!(summary(&wall, Some(&facts)), "on, home -2.00 mm, 1.50 N/mm");
        assert_eq!(summary(&wall, None), "on, z 158.00 mm, 1.50 N/mm");
        assert_eq!(summary(&Wall::disabled(0.1), None), "off");
    }
}
