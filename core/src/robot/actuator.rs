//! The actuator of a joint: an arc voice coil (the VCA paper's robot) or a geared DC motor (the
//! force-feedback paper's), described by the motor's own values and what the joint sees through the
//! gear.

use serde::{Deserialize, Serialize};

/// What kind of actuator drives the joints. The physics is the same first-order coil (force-feedback
/// paper eq. 1) for both; the kind fixes what the description may say: a voice coil is a direct
/// drive (gear ratio 1), a geared DC motor reflects its motor through its gear.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActuatorKind {
    /// An arc (rotary) voice coil on the joint axis: the VCA paper's robot.
    #[default]
    VoiceCoil,
    /// A brushed DC motor driving the joint through a gear: the force-feedback paper's robot.
    GearedDc,
}

/// The actuator of one joint: an arc voice coil, or a DC motor behind a gear of ratio n.
///
/// The electrical and motor-side values are the motor's own (as its data sheet gives them); at the
/// joint a geared motor gives n·K_T per ampere, turns its rotor n times faster (back-EMF n·K_v·θ̇)
/// and adds n²·J_rotor of inertia: the force-feedback paper's α = n K_T / R and β = b n² + n² K_T K_v / R
/// of its eq. 3 (see [`Actuator::joint_torque_constant`], [`Actuator::reflected_inertia`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Actuator {
    /// Part number, for people.
    #[serde(default)]
    pub model: String,
    /// Voice coil or geared DC motor.
    #[serde(default)]
    pub kind: ActuatorKind,
    /// Motor turns per joint turn (1: direct drive).
    #[serde(default = "unit_ratio")]
    pub gear_ratio: f64,
    /// The motor's torque constant K_T at its own shaft, N·m/A; also its back-EMF constant K_v
    /// (equal in SI units). For a voice coil this is M of τ = M·i (VCA paper eq. 10).
    pub torque_constant: f64,
    /// Coil (armature) resistance, Ω.
    pub resistance: f64,
    /// Coil (armature) inductance, H.
    pub inductance: f64,
    /// Moving coil and hub, or motor rotor, inertia about its own axis, kg·m² (the joint sees
    /// n² times this).
    pub rotor_inertia: f64,
    /// Stiffness of the end stops at the ends of the stroke, N·m/rad.
    pub end_stop_stiffness: f64,
    /// Damping of the end stops, N·m·s/rad.
    pub end_stop_damping: f64,
}

fn unit_ratio() -> f64 {
    1.0
}

impl Actuator {
    /// M of τ = M·i at the joint, N·m/A: n·K_T (also the joint's back-EMF per rad/s).
    pub fn joint_torque_constant(&self) -> f64 {
        self.gear_ratio * self.torque_constant
    }

    /// The rotor's inertia as the joint feels it through the gear, n²·J_rotor, kg·m².
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.rotor_inertia
    }
}
