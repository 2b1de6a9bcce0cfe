//! Control modes, and switching between them.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::command::CommandError;
use super::{Motion, Supervisor};
use crate::control::haptics::Admittance;
use crate::limits::{self, Field};

/// Control modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The VCA paper's joint PIDs on the angles from inverse kinematics of the setpoint.
    #[default]
    Position,
    /// An outer force loop: the measured force drives a virtual mass-damper whose velocity, through
    /// J⁻¹ and integrated, is the joint PIDs' reference.
    Admittance,
    /// The measured position drives a virtual spring-damper whose force the actuators display,
    /// through an inner force loop on the force sensor and Jᵀ.
    Impedance,
}

impl Mode {
    /// The mode's name in the API.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Position => "position",
            Mode::Admittance => "admittance",
            Mode::Impedance => "impedance",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Switch control mode, optionally with its virtual dynamics (`POST /api/mode`,
/// `{"type": "mode"}`). Missing numbers keep what the mode had.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModeRequest {
    /// The mode.
    pub mode: Mode,
    /// Admittance: virtual mass, kg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Admittance or impedance: virtual damping, N·s/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
    /// Impedance: virtual stiffness towards where the mode was entered, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
}

impl ModeRequest {
    /// The numbers given, with the ranges of the mode they are for.
    pub fn numeric_fields(&self) -> Vec<Field> {
        let damping = if self.mode == Mode::Admittance {
            limits::ADMITTANCE_DAMPING
        } else {
            limits::VIRTUAL_DAMPING
        };
        [
            self.mass.map(|v| limits::ADMITTANCE_MASS.field("mass", v)),
            self.damping.map(|v| damping.field("damping", v)),
            self.stiffness
                .map(|v| limits::VIRTUAL_STIFFNESS.field("stiffness", v)),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

impl Supervisor {
    pub(super) fn set_mode(&mut self, request: &ModeRequest) -> Result<(), CommandError> {
        self.require_armed()?;
        let here = self
            .kinematics
            .clamp_towards(&self.home, &self.ee)
            .map_err(CommandError::Unreachable)?
            .p;
        match request.mode {
            Mode::Position => {
                if request.mass.is_some()
                    || request.damping.is_some()
                    || request.stiffness.is_some()
                {
                    return Err(CommandError::Unsupported(
                        "position mode takes no mass, damping or stiffness".into(),
                    ));
                }
                if self.mode != Mode::Position {
                    self.target = here;
                    self.shaper.hold_at(here);
                    self.motion = Motion::ToTarget;
                    self.loops.adopt(
                        self.test_signal.without(self.command.pwm),
                        self.expected_at(&here),
                    );
                }
            }
            Mode::Admittance => {
                if request.stiffness.is_some() {
                    return Err(CommandError::Unsupported(
                        "admittance mode takes mass and damping, not stiffness".into(),
                    ));
                }
                if self.last.force.is_none() {
                    return Err(CommandError::Unsupported(
                        "admittance mode needs a force sensor on the platform, and this robot has none".into(),
                    ));
                }
                let mass = super::check(
                    limits::ADMITTANCE_MASS
                        .field("mass", request.mass.unwrap_or(self.admittance.mass)),
                )?;
                let damping = super::check(limits::ADMITTANCE_DAMPING.field(
                    "damping",
                    request.damping.unwrap_or(self.admittance.damping),
                ))?;
                if self.mode != Mode::Admittance {
                    // The joint reference starts where the platform is (`here` is reachable).
                    let theta = self
                        .kinematics
                        .inverse(&here)
                        .map_err(CommandError::Unreachable)?
                        .theta();
                    self.admittance = Admittance::new(mass, damping, theta, here);
                    self.shaper.hold_at(here);
                    self.loops.adopt(
                        self.test_signal.without(self.command.pwm),
                        self.expected_at(&here),
                    );
                } else {
                    self.admittance.mass = mass;
                    self.admittance.damping = damping;
                }
            }
            Mode::Impedance => {
                if self.loop_on_board() {
                    // Impedance commands the coils' PWM from τ = Jᵀ F every cycle: with the joint
                    // loop on the board that force loop would close through the serial link and
                    // its USB latency, which the wall's and the impedance's stability bound
                    // (computed for the loop period alone) does not cover.
                    return Err(CommandError::Unsupported(
                        "impedance mode needs the joint loop in the server: it commands the coils \
                         (τ = Jᵀ F) every cycle, which with --inner-loop board would close a force \
                         loop through the serial link's latency; start the server with \
                         --inner-loop pc on a fast link"
                            .into(),
                    ));
                }
                if request.mass.is_some() {
                    return Err(CommandError::Unsupported(
                        "impedance mode takes stiffness and damping, not mass".into(),
                    ));
                }
                let (stiffness, damping) = self.passive_spring_damper(
                    request.stiffness.unwrap_or(self.impedance.stiffness),
                    request.damping.unwrap_or(self.impedance.damping),
                )?;
                self.impedance.stiffness = stiffness;
                self.impedance.damping = damping;
                if self.mode != Mode::Impedance {
                    self.impedance.anchor = self.ee;
                    self.impedance.reset();
                }
            }
        }
        self.mode = request.mode;
        Ok(())
    }
}
