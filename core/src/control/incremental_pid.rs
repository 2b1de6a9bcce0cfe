//! The VCA paper's joint controller (§3.1): three SISO loops on encoder counts, each an incremental
//! PID with a dead band (eqs. 11-12), and the current limit that pauses a loop while an external force
//! pushes on its joint.
//!
//! **Eq. 11, restored.** As printed, PWM_i = PWM_{i−1} + K_p ε_p + K_i ε_s + K_d ε_v with ε_s = Σ ε_p and
//! ε_v = ε_i − ε_{i−1}: read literally, each term is integrated once more than its name says (the
//! "proportional" term becomes an integral and the "integral" a double integral, which no Ziegler-Nichols
//! tuning would keep stable). The paper's own prose describes a PID whose output is *incremented* each
//! cycle; its increment form (the velocity form) is
//!
//!   ΔPWM_k = K_p (e_k − e_{k−1}) + K_i T e_k − K_d (ṅ_k − ṅ_{k−1}),  PWM_k = PWM_{k−1} + ΔPWM_k,
//!
//! which is what runs here: e in counts (the desired angle mapped to counts, minus the count), T the
//! period, ṅ the encoder rate through a first-order filter (derivative on the measurement, so a setpoint
//! step does not kick). The PWM itself is the integrator's state, so clamping it to ±255 is anti-windup.
//! **Eq. 12**: while |e_k| < the threshold (`dead_band`, counts) the PWM is held (ΔPWM = 0): with a
//! threshold of one count, the PWM holds exactly when the joint sits on its target count.
//!
//! **The current limit.** Each cycle the static model gives the current that holding the measured pose
//! should take. When the measured current (through a 3 ms filter against sensor noise) has left
//! expected ± margin and the PID would push it further out, the joint's PID is paused: its increment is
//! not applied, so its integrator is frozen, and the PWM is instead stepped back just enough to bring
//! the current to the band's edge, so the actuator gives no torque beyond the model's plus the margin and
//! the joint yields to whatever pushes it. As soon as the current is back inside the band, or the PID
//! itself backs off (as it does when a joint that was let go returns to its target), the PID runs again
//! from the PWM it finds, without a bump. The paper pauses the PID "until the current flowing through
//! the links was reduced below the threshold"; merely holding the last PWM would let a back-driven coil
//! draw ever more current as a push deflects the joint and the static model's current falls, which is
//! what the limit exists to prevent.

use crate::control::JointStatus;
use crate::driver::{ActuatorCommand, Measurement};
use crate::robot::{Control, RobotDescription};

use super::{Compliance, Gains};

/// Time constant of the current filter the limit decides on, s.
const CURRENT_FILTER: f64 = 3e-3;
/// Fraction of the current's excess over the band the limiter removes per cycle.
const LIMITER_GAIN: f64 = 0.5;

/// One joint's loop state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Joint {
    /// The PID's PWM (without feedforward): the integrator state.
    pwm: f64,
    previous_error: Option<i64>,
    previous_count: Option<i32>,
    rate: f64,
    /// The measured current through [`CURRENT_FILTER`], A.
    current: Option<f64>,
    limiting: bool,
}

/// What a cycle's inputs are, besides the measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTargets {
    /// Desired θ1 per joint, rad.
    pub theta: [f64; 3],
    /// Current the static model expects at the measured pose, A (the limit's reference).
    pub expected_current: [f64; 3],
    /// Current the static model expects at the desired pose, A (the feedforward).
    pub feedforward_current: [f64; 3],
    /// Whether the current limit may act this cycle (it is for position mode's unmeasured contacts;
    /// admittance measures the hand's force and must hold the platform stiffly where it says).
    pub limit: bool,
}

/// The three joint loops.
#[derive(Debug, Clone)]
pub struct JointLoops {
    control: Control,
    counts_per_radian: f64,
    volts_per_pwm: f64,
    resistance: f64,
    pwm_max: f64,
    compliance: Compliance,
    joints: [Joint; 3],
    last_feedforward: [f64; 3],
}

impl JointLoops {
    /// Loops with the robot's gains, compliance as its description says.
    pub fn new(robot: &RobotDescription) -> Self {
        let pwm_max = f64::from(robot.electronics.pwm_max);
        Self {
            control: robot.control,
            counts_per_radian: robot.sensors.counts_per_radian(),
            volts_per_pwm: robot.electronics.supply_voltage / pwm_max,
            resistance: robot.actuator.resistance,
            pwm_max,
            compliance: Compliance {
                enabled: robot.control.compliance,
                margin: robot.control.compliance_margin,
            },
            joints: [Joint::default(); 3],
            last_feedforward: [0.0; 3],
        }
    }

    /// The gains in use.
    pub fn control(&self) -> &Control {
        &self.control
    }

    /// The gains in use, as the state reports them.
    pub fn gains(&self) -> Gains {
        Gains::from(&self.control)
    }

    /// Replaces the gains (and the dead band, filter and feedforward); the loops carry on from their
    /// present PWM.
    pub fn set_control(&mut self, control: Control) {
        self.control = control;
    }

    /// The current limit's settings.
    pub fn compliance(&self) -> Compliance {
        self.compliance
    }

    /// Turns the current limit on or off and sets its margin, A.
    pub fn set_compliance(&mut self, compliance: Compliance) {
        self.compliance = compliance;
        if !compliance.enabled {
            for j in &mut self.joints {
                j.limiting = false;
            }
        }
    }

    /// Which joints the current limit has paused.
    pub fn paused(&self) -> [bool; 3] {
        self.joints.map(|j| j.limiting)
    }

    /// Each joint's status for the last update.
    pub fn status(&self, command: &ActuatorCommand) -> [JointStatus; 3] {
        [0, 1, 2].map(|i| {
            if self.joints[i].limiting {
                JointStatus::Limiting
            } else if f64::from(command.pwm[i]).abs() >= self.pwm_max {
                JointStatus::Saturated
            } else {
                JointStatus::Tracking
            }
        })
    }

    /// Forgets all history, PWM included: after an e-stop or a fault the coils start from zero.
    pub fn reset(&mut self) {
        self.joints = [Joint::default(); 3];
    }

    /// Starts the loops from the PWM now applied (when control passes to them from another mode), so
    /// the hand-over has no bump.
    pub fn adopt(&mut self, pwm: [i16; 3], feedforward_current: [f64; 3]) {
        for i in 0..3 {
            let ff = self.feedforward_pwm(feedforward_current[i]);
            self.joints[i] = Joint {
                pwm: f64::from(pwm[i]) - ff,
                ..Joint::default()
            };
        }
    }

    fn feedforward_pwm(&self, current: f64) -> f64 {
        if self.control.feedforward && current.is_finite() {
            current * self.resistance / self.volts_per_pwm
        } else {
            0.0
        }
    }

    /// One control cycle.
    pub fn update(&mut self, m: &Measurement, targets: &JointTargets, dt: f64) -> ActuatorCommand {
        let finite = m
            .theta
            .iter()
            .chain(&m.current)
            .chain(&targets.theta)
            .all(|v| v.is_finite());
        if !(finite && dt.is_finite() && dt > 0.0) {
            // Nothing trustworthy to act on: unpower rather than let NaN into the loops.
            return ActuatorCommand::OFF;
        }
        let c = self.control;
        let Compliance { enabled, margin } = self.compliance;
        let alpha = dt / (dt + c.derivative_filter);
        let mut pwm = [0i16; 3];
        for i in 0..3 {
            let ff = self.feedforward_pwm(targets.feedforward_current[i]);
            // Bumpless feedforward changes: what the feedforward adds, the PID state gives back.
            let ff_before = self.last_feedforward[i];
            let joint = &mut self.joints[i];
            joint.pwm += ff_before - ff;
            self.last_feedforward[i] = ff;

            let error = ((targets.theta[i] - m.theta[i]) * self.counts_per_radian).round() as i64;
            let count = m.encoder_counts[i];
            let raw_rate = joint
                .previous_count
                .map_or(0.0, |p| f64::from(count - p) / dt);
            let rate_before = joint.rate;
            joint.rate += alpha * (raw_rate - joint.rate);
            let previous_error = joint.previous_error.unwrap_or(error);

            let current = joint.current.map_or(m.current[i], |f| {
                f + dt / (dt + CURRENT_FILTER) * (m.current[i] - f)
            });
            joint.current = Some(current);
            // Eq. 12: an error under the threshold (the encoder's resolution) holds the PWM.
            let increment = if error.unsigned_abs() >= u64::from(c.dead_band) {
                c.kp[i] * (error - previous_error) as f64 + c.ki[i] * dt * error as f64
                    - c.kd[i] * (joint.rate - rate_before)
            } else {
                0.0
            };
            // How far the current is outside expected ± margin, signed; zero inside.
            let deviation = current - targets.expected_current[i];
            let excess = deviation - margin * deviation.signum();
            let outside = enabled && targets.limit && deviation.abs() > margin;
            joint.limiting = outside && increment * deviation > 0.0;
            if joint.limiting {
                // Paused: no PID increment; step the PWM back towards the band's edge instead.
                joint.pwm -= LIMITER_GAIN * excess * self.resistance / self.volts_per_pwm;
            } else {
                joint.pwm += increment;
            }
            // The PWM is the integrator: keeping it (with the feedforward) within the driver's range
            // is the anti-windup.
            joint.pwm = joint.pwm.clamp(-self.pwm_max - ff, self.pwm_max - ff);
            joint.previous_error = Some(error);
            joint.previous_count = Some(count);
            pwm[i] = (joint.pwm + ff).round().clamp(-self.pwm_max, self.pwm_max) as i16;
        }
        ActuatorCommand { pwm }
    }
}
