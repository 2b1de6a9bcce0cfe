//! Calibration: measure this unit's static model instead of trusting its data sheets.
//!
//! The current limit compares the measured current with what the static model (VCA paper eqs.
//! 4-10) expects; every error in the model's torque constant, spring rate or preload is a current
//! the limit's margin must absorb (false trips where it cannot: `scenarios::trips`). Here the robot
//! is driven through a sweep of slow, straight moves at the motion limit's speed, up and down each
//! line ([`Sweep`], pure: it answers snapshots with commands, so the same sweep runs on the
//! simulator or through any driver), and two linear least-squares fits ([`fit`]) recover, per joint:
//!
//! 1. **Electrics, from the coil's own equation** V = R·i + M·ω + L·di/dt. Averaged over one move at
//!    constant speed the inductive term vanishes (the current starts and ends alike), so each move
//!    gives one row V̄ = R·ī + M·ω̄ + c, with V̄ the mean PWM voltage, ī the mean measured current and
//!    ω̄ the angle travelled over the time taken. Up and down the same line ω̄ changes sign and the
//!    load hardly changes, which separates M (the back-EMF constant, equal to the torque constant
//!    in SI) from R. A current sensor's gain error scales ī and so R, not M.
//! 2. **Loads, from the torque balance at constant speed**: M·i = τ_spring + τ_gravity + f·sgn ω.
//!    With M known and gravity taken from the nominal masses, the current left over is linear in the
//!    spring rate k and preload F0 (τ_spring = (k·Δx + F0)·lever, eqs. 5-7) and the Coulomb
//!    friction f, sample by sample: rows [Δx·lever/M, lever/M, sgn ω/M] → i − τ_gravity/M. A
//!    robot without springs (stiffness 0: [`RobotDescription::has_spring`]) has no spring
//!    columns: rows [sgn ω/M, 1] fit its friction and a constant current offset, and the fit
//!    gives no spring values (0).
//!
//! What the fits cannot tell apart, and so do not try to: an encoder zero error δ shifts the
//! spring's torque by about k·lever²·δ, which over a 15° stroke has nearly the shape of a preload, so
//! the fitted preload absorbs it (it is the preload that predicts the current, which is what the
//! limit needs); and a residual current-sensor offset (the power-on zeroing leaves about one ADC
//! count) is a constant that the same shape also absorbs. `[calibration]` therefore has neither. `docs/MODELS.md` gives the recovered values against the plant's and the false
//! trips before and after.

mod drive;
mod fit;
mod sweep;

pub use drive::drive;
use fit::least_squares;
pub use sweep::{CoilMeans, Move, Options, Sample, Sweep, SweepStep};

use crate::kinematics::DeltaKinematics;
use crate::robot::{Calibration, RobotDescription};
use crate::statics::loads::gravity_torques;

/// Why a calibration could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Too little data for a fit.
    #[error("the {what} fit has {got} samples; it needs at least {need}")]
    TooFewSamples {
        /// Which fit.
        what: &'static str,
        /// Samples collected.
        got: usize,
        /// Samples needed.
        need: usize,
    },
    /// The sweep did not excite the unknowns separately.
    #[error(
        "the {what} fit is degenerate (condition number {condition:.3e}): the sweep does not tell its unknowns apart"
    )]
    Degenerate {
        /// Which fit.
        what: &'static str,
        /// The design matrix's condition number.
        condition: f64,
    },
    /// The sweep could not go where it had to.
    #[error("the sweep cannot run: {reason}")]
    Sweep {
        /// What went wrong.
        reason: String,
    },
    /// A fit gave values no robot has.
    #[error("joint {joint}: the fitted {what} is {value}, which no robot has")]
    Implausible {
        /// The joint.
        joint: usize,
        /// The quantity.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}

/// One joint's fitted values and how well the fits explain the data.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointFit {
    /// Torque (and back-EMF) constant, N·m/A.
    pub torque_constant: f64,
    /// Coil resistance as the current sensor sees it (R over the sensor's gain), Ω.
    pub resistance: f64,
    /// Spring rate, N/m.
    pub spring_rate: f64,
    /// Spring tension at the nominal free length, N (absorbing an encoder zero error).
    pub spring_preload: f64,
    /// Coulomb friction, N·m.
    pub coulomb_friction: f64,
    /// A constant current the loads do not explain (a current-sensor offset), A: fitted only for a
    /// robot without springs; with springs the preload absorbs it.
    pub current_offset: f64,
    /// RMS of the electrical fit's residuals, V.
    pub electrical_rms: f64,
    /// RMS of the load fit's residuals, A.
    pub load_rms: f64,
    /// Condition numbers of the two fits.
    pub condition: [f64; 2],
}

/// The fitted model of all three joints.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Fitted {
    /// Per joint.
    pub joints: [JointFit; 3],
    /// Moves the electrical fit used.
    pub moves: usize,
    /// Samples the load fit used (per joint).
    pub samples: usize,
}

impl Fitted {
    /// As a `[calibration]` section.
    pub fn calibration(&self) -> Calibration {
        Calibration {
            torque_constant: self.joints.map(|j| j.torque_constant),
            spring_rate: self.joints.map(|j| j.spring_rate),
            spring_preload: self.joints.map(|j| j.spring_preload),
            coulomb_friction: self.joints.map(|j| j.coulomb_friction),
        }
    }

    /// `robot` with this `[calibration]`.
    pub fn apply_to(&self, robot: &RobotDescription) -> RobotDescription {
        let mut calibrated = robot.clone();
        calibrated.calibration = Some(self.calibration());
        calibrated
    }
}

/// Fits the model of `robot` (its nominal description: the masses and spring geometry the fits
/// assume) to the moves a [`Sweep`] recorded.
pub fn fit(robot: &RobotDescription, moves: &[Move]) -> Result<Fitted, CalibrationError> {
    fit_landing(robot, moves, None)
}

/// [`fit`], with each PWM change landing `landing` after its sample rather than at the next one
/// ([`Move::means`]): for a sweep over a link, `landing` its round trip, s.
pub fn fit_landing(
    robot: &RobotDescription,
    moves: &[Move],
    landing: Option<f64>,
) -> Result<Fitted, CalibrationError> {
    let kinematics = DeltaKinematics::new(&robot.geometry);
    let volts_per_pwm = robot.electronics.supply_voltage / f64::from(robot.electronics.pwm_max);
    // Gravity at each sample's measured pose, once for all joints.
    let gravity: Vec<Vec<[f64; 3]>> = moves
        .iter()
        .map(|m| {
            m.samples
                .iter()
                .map(|s| {
                    // A pose that does not assemble or load is left out of the fit (NaN).
                    kinematics
                        .assemble(&s.theta)
                        .and_then(|pose| gravity_torques(robot, &kinematics, &pose))
                        .map_or([f64::NAN; 3], Into::into)
                })
                .collect()
        })
        .collect();
    let sprung = robot.has_spring();
    let mut joints = Vec::with_capacity(3);
    let mut samples = 0;
    for j in 0..3 {
        let electrical_rows: Vec<Vec<f64>> = moves
            .iter()
            .filter_map(|m| m.means(j, volts_per_pwm, landing))
            .map(|c| {
                let inductive = robot.actuator.inductance * c.current_rate;
                vec![c.current, c.speed, c.volts - inductive]
            })
            .collect();
        let e = least_squares("electrical", 2, &electrical_rows)?;
        let (resistance, torque_constant) = (e.coefficients[0], e.coefficients[1]);
        if !torque_constant.is_finite() || torque_constant <= 0.0 {
            return Err(CalibrationError::Implausible {
                joint: j,
                what: "torque constant",
                value: torque_constant,
            });
        }
        let mut load_rows = Vec::new();
        for (m, g) in moves.iter().zip(&gravity) {
            for (s, g) in m.samples.iter().zip(g) {
                if !g[j].is_finite() {
                    continue;
                }
                let friction = m.direction[j] / torque_constant;
                let load = s.current[j] - g[j] / torque_constant;
                load_rows.push(if sprung {
                    let (extension, lever) = spring_shape(robot, s.theta[j]);
                    vec![
                        extension * lever / torque_constant,
                        lever / torque_constant,
                        friction,
                        load,
                    ]
                } else {
                    // No spring: its two columns would be zero (a degenerate fit); what is left
                    // is the friction and a constant current offset, which the preload absorbs
                    // where there is a spring.
                    vec![friction, 1.0, load]
                });
            }
        }
        samples = load_rows.len();
        let l = least_squares("load", if sprung { 3 } else { 2 }, &load_rows)?;
        let c = &l.coefficients;
        let (spring_rate, spring_preload, coulomb_friction, current_offset) = if sprung {
            (c[0], c[1], c[2].abs(), 0.0)
        } else {
            (0.0, 0.0, c[0].abs(), c[1])
        };
        joints.push(JointFit {
            torque_constant,
            resistance,
            spring_rate,
            spring_preload,
            coulomb_friction,
            current_offset,
            electrical_rms: e.rms_residual,
            load_rms: l.rms_residual,
            condition: [e.condition, l.condition],
        });
    }
    let joints: [JointFit; 3] = [joints[0], joints[1], joints[2]];
    Ok(Fitted {
        joints,
        moves: moves.len(),
        samples,
    })
}

/// The nominal spring's extension beyond its free length, m, and its lever about the actuator
/// axis (torque per newton of tension), m, at measured angle `theta1`: τ = (k·Δx + F0)·lever.
fn spring_shape(robot: &RobotDescription, theta1: f64) -> (f64, f64) {
    let mut unit = robot.spring;
    unit.stiffness = 1.0;
    let (sin, cos) = theta1.sin_cos();
    let s = crate::sim::loads::spring_at(&unit, sin, cos);
    if s.extension > 0.0 {
        (s.extension, s.torque / s.extension)
    } else {
        (0.0, 0.0)
    }
}

#[cfg(test)]
mod tests;
