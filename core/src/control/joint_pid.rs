//! Three independent joint PID loops (one per leg, SISO as in the VCA paper §3.1) with a voltage
//! output turned into signed 8-bit PWM.
//!
//! This is the first controller: a positional PID with derivative on the measurement (so a target
//! step does not kick), a first-order filter on that derivative, and conditional integration as
//! anti-windup (the integrator stops while the output is saturated in the direction of the error).
//! The paper's incremental form (eqs. 11-12) with its dead band and current limit replaces it later.

use super::Controller;
use crate::driver::{ActuatorCommand, Measurement};
use crate::robot::{ControlGains, RobotDescription};

/// Time constant of the derivative filter, s.
const DERIVATIVE_FILTER: f64 = 1e-3;

/// Joint-space PID on θ1, one loop per leg.
#[derive(Debug, Clone)]
pub struct JointPid {
    gains: ControlGains,
    supply_voltage: f64,
    pwm_max: i16,
    target: [f64; 3],
    integral: [f64; 3],
    rate: [f64; 3],
    previous: Option<[f64; 3]>,
    saturated: [bool; 3],
}

impl JointPid {
    /// The robot's gains, driving its supply through its PWM.
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            gains: robot.control,
            supply_voltage: robot.electronics.supply_voltage,
            pwm_max: i16::try_from(robot.electronics.pwm_max).unwrap_or(i16::MAX),
            target: [robot.geometry.mid_stroke(); 3],
            integral: [0.0; 3],
            rate: [0.0; 3],
            previous: None,
            saturated: [false; 3],
        }
    }

    /// The angles to track, rad.
    pub fn set_target(&mut self, theta: [f64; 3]) {
        self.target = theta;
    }

    /// The angles being tracked, rad.
    pub fn target(&self) -> [f64; 3] {
        self.target
    }

    /// Which outputs hit the PWM limit in the last update.
    pub fn saturated(&self) -> [bool; 3] {
        self.saturated
    }
}

impl Controller for JointPid {
    fn update(&mut self, measurement: &Measurement, dt: f64) -> ActuatorCommand {
        let mut pwm = [0i16; 3];
        let finite = measurement.theta.iter().all(|t| t.is_finite());
        if !(finite && dt.is_finite() && dt > 0.0) {
            // Nothing trustworthy to act on: unpower rather than let NaN into the integrators.
            return ActuatorCommand { pwm };
        }
        let previous = self.previous.unwrap_or(measurement.theta);
        let alpha = dt / (dt + DERIVATIVE_FILTER);
        let g = self.gains;
        for i in 0..3 {
            let theta = measurement.theta[i];
            let error = self.target[i] - theta;
            self.rate[i] += alpha * ((theta - previous[i]) / dt - self.rate[i]);
            let unclamped = g.kp * error + g.ki * self.integral[i] - g.kd * self.rate[i];
            let volts = unclamped.clamp(-self.supply_voltage, self.supply_voltage);
            self.saturated[i] = volts != unclamped;
            // Conditional integration: wind up only while that does not push further into saturation.
            if !self.saturated[i] || error.signum() != unclamped.signum() {
                self.integral[i] += error * dt;
            }
            let duty = (volts / self.supply_voltage * f64::from(self.pwm_max)).round();
            // A finite duty within ±pwm_max converts exactly; anything else (NaN from a broken
            // measurement) is driven to zero, the safe output.
            pwm[i] = if duty.is_finite() { duty as i16 } else { 0 };
        }
        self.previous = Some(measurement.theta);
        ActuatorCommand { pwm }
    }

    fn reset(&mut self) {
        self.integral = [0.0; 3];
        self.rate = [0.0; 3];
        self.previous = None;
        self.saturated = [false; 3];
    }
}
