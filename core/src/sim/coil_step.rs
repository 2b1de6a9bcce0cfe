//! What one step of the coils costs to know: the exponential's factors for a step length (computed
//! once per length, not per step) and the currents a step hands to the Verlet kicks.

use super::as_built::AsBuilt;
use crate::robot::RobotDescription;

/// exp() factors that depend only on the step length: computed once per length, not per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct StepFactors {
    pub(super) h: f64,
    /// e^(−R h / L) per coil (each its own R as built): how much of its transient survives a step.
    pub(super) coil_decay: [f64; 3],
    /// What a transient b e^(−t R/L) adds, per unit b, to the current of the first kick: the weight
    /// (2/h²) ∫₀ʰ (h − t) e^(−t R/L) dt, so that the drift moves the joints exactly as far as the
    /// time-varying torque would (the mass matrix held over the step).
    pub(super) coil_first_kick: [f64; 3],
    /// ... and to the current of the second kick: twice the mean minus the first, so that the two
    /// kicks together give the step's exact impulse.
    pub(super) coil_second_kick: [f64; 3],
    /// e^(−2π f_c h): how much of the sensor's filtered current survives a step.
    pub(super) sensor_decay: f64,
    /// What a coil transient b e^(−t R/L) leaves in the filtered current after a step, per unit b.
    pub(super) sensor_transient: [f64; 3],
}

impl StepFactors {
    pub(super) fn new(robot: &RobotDescription, built: &AsBuilt, h: f64) -> Self {
        let tau_sensor = 1.0 / (std::f64::consts::TAU * robot.sensors.current_bandwidth);
        let sensor_decay = (-h / tau_sensor).exp();
        let coil = |r: f64| Self::coil(robot.actuator.inductance / r, tau_sensor, sensor_decay, h);
        let coils = [
            coil(built.resistance[0]),
            coil(built.resistance[1]),
            coil(built.resistance[2]),
        ];
        Self {
            h,
            coil_decay: coils.map(|c| c[0]),
            coil_first_kick: coils.map(|c| c[1]),
            coil_second_kick: coils.map(|c| c[2]),
            sensor_decay,
            sensor_transient: coils.map(|c| c[3]),
        }
    }

    /// One coil's factors for its time constant L/R: decay, first and second kick weights, and what
    /// its transient leaves in the sensor.
    fn coil(tau_coil: f64, tau_sensor: f64, sensor_decay: f64, h: f64) -> [f64; 4] {
        let coil_decay = (-h / tau_coil).exp();
        // ∫₀ʰ e^(−t/τ) dt = τ (1 − E); ∫₀ʰ (h − t) e^(−t/τ) dt = h τ − τ² (1 − E). (1 − E) by
        // exp_m1, which keeps its digits for h ≪ τ.
        let one_minus = -(-h / tau_coil).exp_m1();
        let coil_mean = tau_coil / h * one_minus;
        let coil_first_kick = 2.0 / (h * h) * (h * tau_coil - tau_coil * tau_coil * one_minus);
        // y' = (i − y)/τ_s driven by i = b e^(−t/τ_c): y(h) gains b τ_c/(τ_c − τ_s) (e^(−h/τ_c) −
        // e^(−h/τ_s)); for τ_c = τ_s the limit (h/τ_s) e^(−h/τ_s).
        let sensor_transient = if (tau_coil - tau_sensor).abs() > 1e-9 * tau_coil {
            tau_coil / (tau_coil - tau_sensor) * (coil_decay - sensor_decay)
        } else {
            h / tau_sensor * sensor_decay
        };
        [
            coil_decay,
            coil_first_kick,
            2.0 * coil_mean - coil_first_kick,
            sensor_transient,
        ]
    }
}

/// The coil currents over one step.
pub(super) struct CoilStep {
    /// The currents of the first and the second kick, A (see [`StepFactors`]).
    pub(super) kicks: [[f64; 3]; 2],
    /// At the end of the step, A.
    pub(super) end: [f64; 3],
    /// Per coil, the steady current i_ss and the transient i₀ − i_ss of i(t) = i_ss + (i₀ − i_ss)
    /// e^(−t R/L), or `None` where the clamp cut it (the sensor then follows the end value).
    pub(super) exponential: [Option<(f64, f64)>; 3],
}
