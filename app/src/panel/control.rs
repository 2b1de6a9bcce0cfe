//! The Control section: the control mode (with the haptic modes' parameters), the current limit,
//! and the joint PIDs' gains (editable, [`super::gains`]).

use delta_core::limits;
use delta_core::protocol::{
    ClientMessage, CommandKind, ComplianceRequest, Mode, ModeRequest, State,
};
use delta_core::robot::Haptics;
use egui::{Button, DragValue, Ui};

use super::synced::Synced;
use super::{Controls, PanelModel, committed, hint};

/// The modes, in the selector's order, with their button labels.
pub const MODES: [(Mode, &str); 3] = [
    (Mode::Position, "Position"),
    (Mode::Admittance, "Admittance"),
    (Mode::Impedance, "Impedance"),
];

/// The haptic modes' parameters as the panel edits them. The state does not report them, so they
/// start from the robot description's and keep what was applied since.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticFields {
    /// Admittance: virtual mass, kg.
    pub mass_kg: Synced<f64>,
    /// Admittance: virtual damping, N·s/m.
    pub admittance_damping: Synced<f64>,
    /// Impedance: virtual stiffness, N/mm.
    pub stiffness_n_per_mm: Synced<f64>,
    /// Impedance: virtual damping, N·s/m.
    pub impedance_damping: Synced<f64>,
}

impl Default for HapticFields {
    fn default() -> Self {
        Self {
            mass_kg: Synced::new(0.5),
            admittance_damping: Synced::new(200.0),
            stiffness_n_per_mm: Synced::new(0.0),
            impedance_damping: Synced::new(2.0),
        }
    }
}

impl HapticFields {
    /// Takes the robot description's parameters where they changed (a new robot).
    pub fn follow(&mut self, haptics: &Haptics) {
        self.mass_kg.follow(haptics.admittance_mass);
        self.admittance_damping.follow(haptics.admittance_damping);
        self.stiffness_n_per_mm
            .follow(haptics.impedance_stiffness * 1e-3);
        self.impedance_damping.follow(haptics.impedance_damping);
    }
}

/// The command that switches to `mode`, keeping the parameters the server has.
pub fn mode(mode: Mode) -> ClientMessage {
    ClientMessage::Mode(ModeRequest {
        mode,
        mass: None,
        damping: None,
        stiffness: None,
    })
}

/// "on, ±0.30 A" or "off".
pub fn limit_summary(state: &State) -> String {
    let c = &state.compliance;
    if c.enabled {
        format!("on, ±{:.2} A", c.margin)
    } else {
        "off".to_owned()
    }
}

/// Mode selector and parameters, the current limit, the gains.
pub fn show(
    ui: &mut Ui,
    enabled: bool,
    model: &PanelModel<'_>,
    controls: &mut Controls,
    commands: &mut Vec<ClientMessage>,
) {
    let current = model.state.map(|s| s.mode);
    ui.horizontal(|ui| {
        ui.label("Mode");
        for (m, label) in MODES {
            let button = Button::selectable(current == Some(m), label);
            if ui.add_enabled(enabled, button).clicked() {
                commands.push(mode(m));
            }
        }
    });
    parameters(ui, enabled, current, &mut controls.haptics, commands);
    ui.add_space(4.0);
    if let Some(state) = model.state {
        limit(ui, enabled, state, &mut controls.margin_a, commands);
        ui.add_space(4.0);
        let refusal = controls.refusal_of(CommandKind::Gains).map(str::to_owned);
        super::gains::show(
            ui,
            enabled,
            &state.gains,
            &mut controls.gains,
            refusal.as_deref(),
            commands,
        );
    }
}

/// The parameters of the haptic mode the robot is in, and `Apply` to send them.
fn parameters(
    ui: &mut Ui,
    enabled: bool,
    current: Option<Mode>,
    fields: &mut HapticFields,
    commands: &mut Vec<ClientMessage>,
) {
    match current {
        Some(Mode::Admittance) => {
            ui.horizontal(|ui| {
                let f = &mut *fields;
                ui.add(drag(
                    &mut f.mass_kg.value,
                    "mass ",
                    " kg",
                    limits::ADMITTANCE_MASS.range(),
                    0.01,
                    2,
                ));
                let damping = drag(
                    &mut f.admittance_damping.value,
                    "damping ",
                    " N·s/m",
                    limits::ADMITTANCE_DAMPING.range(),
                    1.0,
                    0,
                );
                ui.add(damping);
                if ui.add_enabled(enabled, Button::new("Apply")).clicked() {
                    commands.push(ClientMessage::Mode(ModeRequest {
                        mode: Mode::Admittance,
                        mass: Some(f.mass_kg.value),
                        damping: Some(f.admittance_damping.value),
                        stiffness: None,
                    }));
                }
            });
            hint(ui, "The measured force drives a virtual mass-damper");
        }
        Some(Mode::Impedance) => {
            ui.horizontal(|ui| {
                let f = &mut *fields;
                let stiffness = drag(
                    &mut f.stiffness_n_per_mm.value,
                    "stiffness ",
                    " N/mm",
                    limits::VIRTUAL_STIFFNESS.scaled(1e-3),
                    0.01,
                    2,
                );
                ui.add(stiffness);
                let damping = drag(
                    &mut f.impedance_damping.value,
                    "damping ",
                    " N·s/m",
                    limits::VIRTUAL_DAMPING.range(),
                    0.1,
                    1,
                );
                ui.add(damping);
                if ui.add_enabled(enabled, Button::new("Apply")).clicked() {
                    commands.push(ClientMessage::Mode(ModeRequest {
                        mode: Mode::Impedance,
                        mass: None,
                        damping: Some(f.impedance_damping.value),
                        stiffness: Some(f.stiffness_n_per_mm.value * 1e3),
                    }));
                }
            });
            hint(ui, "A virtual spring-damper to where the mode was entered");
        }
        _ => hint(
            ui,
            "The joint PIDs track the setpoint; the limit below acts here",
        ),
    }
}

/// A parameter's field: `prefix` and `suffix` name it, and it takes a typed value when confirmed.
fn drag<'a>(
    value: &'a mut f64,
    prefix: &str,
    suffix: &str,
    range: std::ops::RangeInclusive<f64>,
    speed: f64,
    decimals: usize,
) -> DragValue<'a> {
    DragValue::new(value)
        .prefix(prefix.to_owned())
        .suffix(suffix.to_owned())
        .range(range)
        .speed(speed)
        .fixed_decimals(decimals)
        .update_while_editing(false)
}

/// The current limit: on or off (sent at once) and its margin (sent when let go).
fn limit(
    ui: &mut Ui,
    enabled: bool,
    state: &State,
    margin: &mut Synced<f64>,
    commands: &mut Vec<ClientMessage>,
) {
    ui.horizontal(|ui| {
        let mut on = state.compliance.enabled;
        let toggle = ui
            .add_enabled(enabled, egui::Checkbox::new(&mut on, "current limit"))
            .on_hover_text("Pause a joint whose current leaves expected ± margin, so it yields");
        if toggle.changed() {
            commands.push(ClientMessage::Compliance(ComplianceRequest {
                enabled: Some(on),
                margin: None,
            }));
        }
        let drag = DragValue::new(&mut margin.value)
            .prefix("margin ")
            .suffix(" A")
            .range(limits::COMPLIANCE_MARGIN.range())
            .speed(0.01)
            .fixed_decimals(2)
            .update_while_editing(false);
        let response = ui.add_enabled(enabled, drag);
        if committed(&response) {
            commands.push(ClientMessage::Compliance(ComplianceRequest {
                enabled: None,
                margin: Some(margin.value),
            }));
        }
    });
}
