//! The sections that move the robot by hand: Jog (steps, or continuous while held, from the keys,
//! the buttons or a gamepad) and Push (simulator only). Trajectories are in [`super::trajectory`].

use delta_core::protocol::{ClientMessage, State};
use egui::{Button, Color32, DragValue, Grid, RichText, Ui};

use super::{Controls, PanelModel, fixed, hint};
use crate::jog::{self, DIRECTIONS, STEPS_MM};
use crate::push::{self, PANEL_RANGE_N, PANEL_STEP_N};
use crate::status::AMBER;

/// Step size, the six jog buttons, and the continuous jog: "hold to move" and its speed.
pub fn jogging(
    ui: &mut Ui,
    enabled: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    ui.horizontal(|ui| {
        ui.label("Step");
        for step in STEPS_MM {
            ui.selectable_value(&mut controls.step_mm, step, jog::step_label(step));
        }
    });
    Grid::new("jog buttons").num_columns(3).show(ui, |ui| {
        // Top row +X +Y +Z, bottom row -X -Y -Z: each axis in its own column.
        for row in [[0, 2, 4], [1, 3, 5]] {
            for i in row {
                let direction = &DIRECTIONS[i];
                let button = Button::new(RichText::new(direction.label).monospace())
                    .min_size(egui::vec2(56.0, 28.0));
                let response = ui.add_enabled(enabled, button);
                if controls.hold_to_move {
                    controls.held_buttons[i] = enabled && response.is_pointer_button_down_on();
                } else if response.clicked() {
                    commands.push(direction.jog(controls.step_mm));
                }
            }
            ui.end_row();
        }
    });
    let max_speed = model
        .facts
        .map(|f| f.max_speed * 1e3)
        .filter(|s| s.is_finite() && *s >= jog::MIN_SPEED_MM_S)
        .unwrap_or(jog::FALLBACK_MAX_SPEED_MM_S);
    ui.horizontal(|ui| {
        ui.checkbox(&mut controls.hold_to_move, "hold to move")
            .on_hover_text("The jog buttons move the robot while held, at this speed");
        let speed = DragValue::new(&mut controls.jog_speed_mm_s)
            .prefix("speed ")
            .suffix(" mm/s")
            .range(jog::MIN_SPEED_MM_S..=max_speed)
            .speed(0.1)
            .fixed_decimals(1);
        ui.add(speed);
    });
    hint(
        ui,
        "Keys: arrows jog X and Y, Page Up / Page Down jog Z; with Shift they move while held. \
         Gamepad: hold the left shoulder button, left stick X and Y, right stick Z",
    );
}

/// The push panel: a force per axis, `Push` to hold it on the platform, `Release` to let go,
/// and the force the server reports applied (amber while there is one).
pub fn pushing(
    ui: &mut Ui,
    enabled: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    hint(ui, "Newtons on the platform, simulator only");
    ui.horizontal(|ui| {
        for (value, axis) in controls.push_n.iter_mut().zip(["Fx", "Fy", "Fz"]) {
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
            commands.push(push::push(controls.push_n));
        }
        if ui
            .add_enabled(enabled, Button::new("Release").min_size(size))
            .clicked()
        {
            commands.push(push::release());
        }
    });
    if let Some(state) = model.state {
        applied(ui, state);
    }
    hint(ui, "Or shift+drag the 3D view to push by hand");
}

/// The strength of the push applied, N, while there is one (over the arrow's threshold).
pub fn push_magnitude(state: &State) -> Option<f64> {
    let magnitude = state.force_ext.iter().map(|c| c * c).sum::<f64>().sqrt();
    (magnitude > push::MIN_FORCE_N).then_some(magnitude)
}

/// The push the server reports applied, amber while there is one.
fn applied(ui: &mut Ui, state: &State) {
    let f = state.force_ext;
    let magnitude = f.iter().map(|c| c * c).sum::<f64>().sqrt();
    let pushed = magnitude > push::MIN_FORCE_N;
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
