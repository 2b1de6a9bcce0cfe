//! The robot description: every number that makes one delta different from another.
//!
//! Parsed from TOML (see `assets/robots/vca-delta.toml`) and validated once at load time (`load.rs`,
//! `validate.rs`), and after that trusted by every model. SI units throughout.
//!
//! A TOML file with a field this version does not know is refused (a typo must not silently fall back
//! to a default), but the serde derive itself tolerates unknown fields, so a client reading the
//! description from a newer server over the wire still can.

use serde::{Deserialize, Serialize};

pub use super::actuator::{Actuator, ActuatorKind};

/// A complete, validated robot description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotDescription {
    /// Short name, as used by `--robot NAME`.
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    /// Dotted paths of the fields whose values are assumed rather than taken from a data sheet.
    #[serde(default)]
    pub assumed: Vec<String>,
    /// Link lengths, triangle sizes, the joint range and the mounting.
    pub geometry: Geometry,
    /// Moving masses.
    pub masses: Masses,
    /// The actuator on each joint: an arc voice coil, or a geared DC motor.
    pub actuator: Actuator,
    /// The tension spring on each leg; absent (no `[spring]`), a leg has none ([`Spring::NONE`]).
    #[serde(default = "Spring::none")]
    pub spring: Spring,
    /// Motor driver and supply.
    pub electronics: Electronics,
    /// Encoders and current sensors.
    pub sensors: Sensors,
    /// The joint controller.
    pub control: Control,
    /// Haptic (admittance and impedance) parameters.
    pub haptics: Haptics,
    /// The force sensor on the platform.
    pub force_sensor: ForceSensor,
    /// Limits on how fast the setpoint moves.
    pub motion: Motion,
    /// How the simulator runs this robot.
    #[serde(default)]
    pub simulation: Simulation,
    /// How the robot as built departs from everything above: read by the simulator's plant only
    /// (see [`PlantDeviations`]). Absent, the plant is the nominal robot with no friction.
    #[serde(default)]
    pub plant: PlantDeviations,
    /// This unit's static model as `delta-server calibrate` measured it: when present, the static
    /// model (and so the current limit and the feedforward) uses these per-joint values instead of
    /// the nominal torque constant and spring. Absent, the nominal description is the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

/// Delta geometry in the VCA paper's terms (§2.4, Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    /// Edge of the equilateral base triangle B1 B2 B3, m.
    pub b: f64,
    /// Edge of the equilateral platform triangle T1 T2 T3, m.
    pub t: f64,
    /// Upper link, driven by the actuator, m.
    pub l1: f64,
    /// Lower link (parallelogram), m.
    pub l2: f64,
    /// Range of θ1, `[min, max]`, rad: the actuator's stroke.
    pub joint_range: [f64; 2],
    /// Which way gravity points in the robot frame.
    #[serde(default)]
    pub mounting: Mounting,
}

impl Geometry {
    /// Radius of the circle through the base joints B_i.
    pub fn base_radius(&self) -> f64 {
        self.b / 3f64.sqrt()
    }

    /// Radius of the circle through the platform joints T_i.
    pub fn platform_radius(&self) -> f64 {
        self.t / 3f64.sqrt()
    }

    /// The middle of the stroke, where home is.
    pub fn mid_stroke(&self) -> f64 {
        0.5 * (self.joint_range[0] + self.joint_range[1])
    }
}

/// How the robot is mounted, which fixes the direction of gravity in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mounting {
    /// Base on the bench, platform above it: gravity along -Z.
    #[default]
    BaseBelow,
    /// Base overhead, platform hanging below it: gravity along +Z in the robot frame.
    BaseAbove,
}

impl Mounting {
    /// Unit vector of gravity in the robot frame.
    pub fn gravity_direction(self) -> [f64; 3] {
        match self {
            Mounting::BaseBelow => [0.0, 0.0, -1.0],
            Mounting::BaseAbove => [0.0, 0.0, 1.0],
        }
    }
}

/// Moving masses, kg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Masses {
    /// Each upper link with its hub; centre of mass at l1/2.
    pub upper_link: f64,
    /// Each lower parallelogram; lumped half at the elbow, half at the platform.
    pub lower_link: f64,
    /// The moving platform.
    pub platform: f64,
    /// A carried load.
    #[serde(default)]
    pub payload: f64,
}

/// The tension spring of one leg (VCA paper §2.3, eqs. 5-7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// Stiffness k, N/m.
    pub stiffness: f64,
    /// Distance along the upper link from the actuator axis to the spring's link end (|r|), m.
    pub link_mount: f64,
    /// Fixed end in the leg plane, `[radial, height]` from the actuator axis, m.
    pub base_mount: [f64; 2],
    /// Free length; a tension spring shorter than this is slack, m.
    pub rest_length: f64,
}

impl Spring {
    /// No spring: a leg with none (the force-feedback paper's robot), and what an absent `[spring]`
    /// section means. Zero rate and zero lengths: it never pulls.
    pub const NONE: Spring = Spring {
        stiffness: 0.0,
        link_mount: 0.0,
        base_mount: [0.0, 0.0],
        rest_length: 0.0,
    };

    /// [`Spring::NONE`], for serde.
    pub fn none() -> Self {
        Self::NONE
    }

    /// Whether there is no spring (zero rate: nothing to pull).
    pub fn is_absent(&self) -> bool {
        self.stiffness == 0.0
    }

    /// This spring with rate `stiffness` and a tension `preload` at its free length (N): it acts
    /// as one `preload / stiffness` shorter. How a unit's own spring departs from the nominal one,
    /// as the plant builds it (`[plant]`) and as calibration measures it (`[calibration]`).
    pub fn with_rate_and_preload(mut self, stiffness: f64, preload: f64) -> Self {
        self.stiffness = stiffness;
        if stiffness > 0.0 {
            self.rest_length -= preload / stiffness;
        }
        self
    }
}

/// Motor driver and supply.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Electronics {
    /// H-bridge supply, V.
    pub supply_voltage: f64,
    /// Full-scale PWM count (255 for 8-bit PWM).
    pub pwm_max: u16,
    /// The driver's current limit, A.
    pub current_clamp: f64,
    /// The H-bridges' PWM frequency, Hz (the firmware's Timer4: 16 MHz / 765); the simulator's
    /// current sensors see the coil's ripple at it (`sim::pwm_ripple`).
    #[serde(default = "default_pwm_frequency")]
    pub pwm_frequency: f64,
}

fn default_pwm_frequency() -> f64 {
    crate::sim::pwm_ripple::FIRMWARE_PWM_FREQUENCY
}

/// Position and current sensing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sensors {
    /// Encoder lines per revolution.
    pub encoder_ppr: u32,
    /// Quadrature decoding factor: 1, 2 or 4.
    pub encoder_decoding: u32,
    /// Nominal current sensor sensitivity, V/A (what the firmware divides by). Each unit's own
    /// error and zero offset are in [`PlantDeviations`].
    pub current_sensitivity: f64,
    /// Output noise, V peak to peak (taken as 6σ of a Gaussian).
    pub current_noise_pp: f64,
    /// Output bandwidth (first-order), Hz.
    pub current_bandwidth: f64,
    /// ADC resolution, bits.
    pub adc_bits: u32,
    /// ADC reference voltage, V; the sensor sits at half of it with no current.
    pub adc_reference: f64,
}

impl Sensors {
    /// Encoder counts per radian after decoding.
    pub fn counts_per_radian(&self) -> f64 {
        f64::from(self.encoder_ppr * self.encoder_decoding) / std::f64::consts::TAU
    }

    /// Amperes per ADC count with the current sensor's nominal sensitivity: how a driver turns its
    /// readings into currents (the unit's gain error is what it does not know).
    pub fn amps_per_count(&self) -> f64 {
        self.adc_reference / f64::from(1u32 << self.adc_bits) / self.current_sensitivity
    }
}

/// The joint controller: the VCA paper's incremental PID per joint (eqs. 11-12) and its current limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Control {
    /// Proportional gain per joint, PWM counts per encoder count.
    pub kp: [f64; 3],
    /// Integral gain per joint, PWM counts per (encoder count · s).
    pub ki: [f64; 3],
    /// Derivative gain per joint, PWM counts · s per encoder count.
    pub kd: [f64; 3],
    /// Errors smaller than this many counts hold the PWM (eq. 12's threshold).
    pub dead_band: u32,
    /// Time constant of the derivative's low-pass filter, s.
    pub derivative_filter: f64,
    /// Add the static model's holding voltage to the PID's output.
    pub feedforward: bool,
    /// The current limit on at start.
    pub compliance: bool,
    /// A joint whose measured current leaves expected ± this pauses its PID, A.
    pub compliance_margin: f64,
    /// Which reading of eq. 11 runs: the derived velocity form (default) or the paper's literal one.
    #[serde(default)]
    pub pid_form: PidForm,
}

/// `control.pid_form`: how eq. 11 is read (`docs/CONTROL.md`, "Eq. 11 as printed").
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum PidForm {
    /// The velocity form the paper's prose describes: ΔPWM = K_p Δe + K_i T e − K_d Δṅ, so the PWM
    /// is what a positional PID gives.
    #[default]
    Restored,
    /// Eq. 11 literally: PWM_k = PWM_{k−1} + K_p e + K_i Σe + K_d Δe, each term integrated once
    /// more than its name says (the P term acts as an integral, the I term as a double integral).
    AsPrinted,
}

/// Virtual dynamics of the haptic modes, per Cartesian axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Haptics {
    /// Admittance: virtual mass, kg.
    pub admittance_mass: f64,
    /// Admittance: virtual damping, N·s/m.
    pub admittance_damping: f64,
    /// Impedance: virtual spring to the anchor, N/m.
    pub impedance_stiffness: f64,
    /// Impedance: virtual damping, N·s/m.
    pub impedance_damping: f64,
    /// Impedance: proportional gain K_f of the inner force loop on the force sensor (dimensionless:
    /// newtons of command per newton of error). 0 with `force_integral` 0: open loop, τ = Jᵀ F_des.
    #[serde(default)]
    pub force_gain: f64,
    /// Impedance: integral gain K_i of the inner force loop, 1/s (newtons of command per newton-second
    /// of error).
    #[serde(default)]
    pub force_integral: f64,
}

/// The force sensor between the hand and the platform (force-feedback paper eq. 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForceSensor {
    /// Fitted (the simulator models it) or not.
    pub enabled: bool,
    /// The sensor's moving mass, kg.
    pub mass: f64,
    /// Its stiffness, N/m.
    pub stiffness: f64,
    /// Its damping, N·s/m.
    pub damping: f64,
    /// Reading noise, N (standard deviation per axis).
    pub noise: f64,
}

/// Limits on the setpoint's motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// Fastest setpoint speed, m/s.
    pub max_speed: f64,
    /// Largest setpoint acceleration, m/s².
    pub max_acceleration: f64,
    /// A continuous jog not refreshed within this stops, s.
    pub deadman: f64,
}

/// How the simulator runs: physics rate and sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    /// Mechanical physics steps per second away from the end stops (near a stop the plant takes
    /// finer steps, sized to the stop's stiffness and damping).
    pub physics_rate: f64,
    /// Sensor noise on or off.
    pub noise: bool,
    /// Seed of the noise; the same seed gives the same run.
    pub seed: u64,
}

impl Default for Simulation {
    fn default() -> Self {
        Self {
            physics_rate: 1000.0,
            noise: true,
            seed: 1,
        }
    }
}

/// `[plant]`: how this particular robot, as built, departs from its nominal description.
///
/// The simulator's plant builds its physics and sensors from the nominal description plus these;
/// the static model, the controllers, the supervisor and the board link see the nominal values only,
/// as they would on the bench, where nobody knows this unit's errors until it is calibrated. So a
/// test in simulation meets the mismatch between model and robot that the current limit meets on the
/// bench. Per-leg arrays are legs 0, 1, 2; fractions are (actual − nominal) / nominal. The shipped
/// values and their sources (data sheet tolerances, tolerance classes) are in `docs/MODELS.md`.
///
/// The one exception is [`Friction::viscous`]: the supervisor may also use it, as the device's own
/// damping in the virtual wall's stability bound (a damping the device really has; the bound is
/// then only as good as the figure).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct PlantDeviations {
    /// Torque constant error per actuator, fraction of `actuator.torque_constant` (also the
    /// back-EMF constant; the gear ratio is exact).
    pub torque_constant: [f64; 3],
    /// Coil resistance error per actuator, fraction of `actuator.resistance`.
    pub resistance: [f64; 3],
    /// Spring rate error per leg, fraction of `spring.stiffness`.
    pub spring_rate: [f64; 3],
    /// Spring preload per leg, N: the tension the spring has already at its nominal free length
    /// (a shorter installed length, or the initial tension of a close-wound spring). Negative: slack
    /// until stretched that much further.
    pub spring_preload: [f64; 3],
    /// Upper link length error, m (all three links alike: the kinematics takes one length).
    pub l1: f64,
    /// Lower link length error, m (all three alike).
    pub l2: f64,
    /// Encoder zero error per joint, rad: the link sits this much higher on its hub than nominal,
    /// so its stops, and the angle where its encoder starts counting, are this much higher.
    pub encoder_zero: [f64; 3],
    /// Current sensor zero-current output offset from half the ADC reference, per sensor, V
    /// (calibrated away at power-on with the coils off, up to the ADC's resolution and noise).
    pub current_offset: [f64; 3],
    /// Current sensor sensitivity error per sensor, fraction of `sensors.current_sensitivity`.
    pub current_gain_error: [f64; 3],
    /// Friction in the actuator bearings and flexures.
    pub friction: Friction,
}

/// Joint friction of the plant, the same on every joint: a Karnopp model (stiction at rest, Coulomb
/// and viscous friction in motion; see `crate::sim` for the model and why).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Friction {
    /// Dry (Coulomb) friction in motion, N·m.
    pub coulomb: f64,
    /// Static friction: the largest torque a joint at rest resists without moving, N·m (at least
    /// `coulomb`).
    pub stiction: f64,
    /// Viscous friction, N·m·s/rad.
    pub viscous: f64,
}

/// `[calibration]`: the static model of one unit, fitted from a sweep (`delta_core::calibration`):
/// what the bench measured, where the nominal description has what the data sheets say. Per-joint
/// arrays are joints 0, 1, 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Torque constant M of each actuator at its joint (eq. 10; n·K_T for a geared motor), N·m/A:
    /// from the back-EMF of slow moves.
    pub torque_constant: [f64; 3],
    /// Spring rate of each leg, N/m.
    pub spring_rate: [f64; 3],
    /// Each spring's tension at the nominal free length, N (the `[plant]` preload, measured). It
    /// also carries the effect of an encoder zero error and a residual current-sensor offset, which
    /// a sweep cannot tell from it (`delta_core::calibration`).
    pub spring_preload: [f64; 3],
    /// Coulomb friction of each joint in motion, N·m: the half-difference between the current
    /// that moving up and moving down takes at the same angle. For people and the docs; the
    /// current limit's margin, not the model, allows for it.
    pub coulomb_friction: [f64; 3],
}

impl PlantDeviations {
    /// No deviations and no friction: the plant is the nominal description, exactly (for tests
    /// that need an ideal plant, such as energy conservation).
    pub fn none() -> Self {
        Self::default()
    }
}

impl RobotDescription {
    /// Whether the legs have springs: a spring of stiffness 0 is none (a robot that balances
    /// without springs, such as a haptic delta, describes it so).
    pub fn has_spring(&self) -> bool {
        self.spring.stiffness > 0.0
    }

    /// This description with an ideal plant: [`PlantDeviations::none`].
    pub fn ideal(mut self) -> Self {
        self.plant = PlantDeviations::none();
        self
    }

    /// Joint `j`'s torque constant as the model takes it, M of τ = M·i at the joint, N·m/A:
    /// calibrated where `[calibration]` measured it, else the actuator's nominal n·K_T.
    pub fn torque_constant(&self, j: usize) -> f64 {
        self.calibration.as_ref().map_or_else(
            || self.actuator.joint_torque_constant(),
            |c| c.torque_constant[j],
        )
    }

    /// Stall current: the current with the full supply across a coil at rest, limited by the
    /// driver's clamp, A.
    pub fn stall_current(&self) -> f64 {
        (self.electronics.supply_voltage / self.actuator.resistance)
            .min(self.electronics.current_clamp)
    }

    /// Stall torque at the joint: the torque at the stall current, N·m.
    pub fn stall_torque(&self) -> f64 {
        self.actuator.joint_torque_constant() * self.stall_current()
    }

    /// Mass carried by the platform: platform, payload and half of each lower link, kg.
    pub fn platform_mass(&self) -> f64 {
        self.masses.platform + self.masses.payload + 1.5 * self.masses.lower_link
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wire_form_tolerates_fields_from_newer_servers() {
        let robot = RobotDescription::vca_delta();
        let mut json = serde_json::to_value(&robot).expect("to json");
        json["geometry"]["added_later"] = serde_json::json!(1.0);
        json["added_later"] = serde_json::json!("x");
        let back: RobotDescription = serde_json::from_value(json).expect("from json");
        assert_eq!(back, robot);
        back.validate().expect("still valid");
    }

    #[test]
    fn counts_per_radian_uses_decoding() {
        let robot = RobotDescription::vca_delta();
        let per_degree = robot.sensors.counts_per_radian().to_radians();
        assert!((per_degree - 8000.0 / 360.0).abs() < 1e-9);
    }
}
