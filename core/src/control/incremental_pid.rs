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
//! **Eq. 12**: while |e_k| < the threshold (`dead_band`, counts) the PWM stops integrating: the
//! integral increment K_i T e_k is not applied, so an error at the encoder's resolution does not wind
//! the PWM to and fro (the shipped threshold of 2 rests within ±1 count). As printed, eq. 11 increments
//! the PWM by its terms themselves, so "PWM held" there means the accumulation stops; in the velocity
//! form that is the integral term alone. The P and D increments are differences, K_p (e_k − e_{k−1}) and
//! K_d (ṅ_k − ṅ_{k−1}), and keep acting, so the PWM stays what a positional PID gives for the error.
//! Skipping them too inside the band (as an earlier version did) dropped the P term's change on the way
//! into the band but counted it on the way out: every crossing added K_p to the PWM, a ratchet that,
//! once the feedforward carries the load and the error sits at the band's edge, became a limit cycle of
//! ±2 counts on the circle.
//!
//! **Eq. 11 as printed** is there too, as an option (`control.pid_form = "as_printed"`,
//! [`crate::robot::PidForm`]): the increment is the terms themselves, K_p e + K_i T Σe + K_d/T Δe,
//! and the band holds the whole PWM ([`fixed_point`] step 3; `docs/CONTROL.md` says what it does on
//! the plant: it cycles tens of counts around a target the restored form holds).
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
//!
//! **Feedforward.** With `feedforward` on, the static model's current at the *desired* pose (eq. 10),
//! times R, is added as PWM to the PID's output every cycle: PWM_k = PWM_PID,k + R i_ff,k / (V/255). The
//! PID's state (the integrator) holds only what the model leaves out, so along a trajectory the
//! changing spring and gravity load reaches the coil as the setpoint moves, instead of waiting for
//! the error to build up. The anti-windup clamp keeps the sum within ±255. Bumpless transfer is kept
//! where the output would otherwise jump for no physical reason: switching the feedforward on or off
//! (the PID's state takes up the difference once) and [`JointLoops::adopt`] on a mode change.
//!
//! **In the board's integers.** The loops compute in the board's fixed point ([`super::fixed_point`],
//! `docs/SERIAL.md` section 9), the firmware's own step: the measurement and targets become counts,
//! 1/16 ADC counts and whole PWM, the gains the per-tick coefficients of the cycle's period, so the
//! simulator, the emulator and the board agree to the bit (`docs/CONTROL.md` lists what the integers
//! change against the continuous description above: quantised gains, whole-PWM feedforward, a ramp of
//! 328/65536 a cycle, half-up rounding).
//!
//! **Restart after an e-stop or a fault.** [`JointLoops::reset`] clears the loops, PWM included, and
//! the feedforward then ramps in linearly over [`FEEDFORWARD_RAMP`] instead of stepping to the full
//! holding current of the new pose: the coils restart from zero PWM, the robot (resting where it
//! dropped) is lifted by the PID and the ramp together, and the output changes by at most
//! `feedforward · dt / FEEDFORWARD_RAMP` per cycle on top of the PID's own increment. The same ramp
//! applies at power-on. Nothing from before the e-stop is applied after it.

use crate::control::JointStatus;
use crate::driver::{ActuatorCommand, Measurement};
use crate::robot::{Control, RobotDescription};

use super::fixed_point::{self, FF_FULL, JointSetpoint, JointState, LoopParams};
use super::{Compliance, Gains};

/// After a [`JointLoops::reset`] (an e-stop or fault cleared) and at power-on the feedforward ramps
/// from zero to its full value over this long, s: 200 ms is well inside the time the PID takes to
/// settle (about 0.5 s) and fifty times the coil's L/R, so the current follows the ramp smoothly.
pub const FEEDFORWARD_RAMP: f64 = 0.2;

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
///
/// They run in the board's integers ([`fixed_point`], SERIAL.md section 9): each cycle the
/// measurement and the targets become the board's inputs (encoder counts; the current in 1/16 ADC
/// counts from the zero; the target as a count; the feedforward as whole PWM; the expected current
/// in 1/16 counts) and the gains the board's per-tick coefficients for this `dt`, and the step is the
/// firmware's, so the simulator, the emulator and the board agree to the bit.
#[derive(Debug, Clone)]
pub struct JointLoops {
    robot: RobotDescription,
    control: Control,
    compliance: Compliance,
    joints: [JointState; 3],
    /// The desired pose's model current of the last update, A (kept with the feedforward off too, so
    /// switching it on or off can be made bumpless).
    last_feedforward_current: [f64; 3],
    /// How much of the feedforward is applied, Q16 (0 to [`FF_FULL`]): ramps up over
    /// [`FEEDFORWARD_RAMP`] after a reset.
    ff_scale: u32,
    /// The integers for the last period used, and that period.
    params: Option<(f64, LoopParams)>,
    /// Encoder counts per radian and 1/16 ADC counts per ampere: the board's units, fixed by the
    /// description (worked out once, not per cycle).
    counts_per_radian: f64,
    q4_per_amp: f64,
    /// Volts per PWM count, V / pwm_max (the feedforward divides by it, as it always has: a
    /// product with its reciprocal would round 59.5 to 59).
    volts_per_pwm: f64,
}

impl JointLoops {
    /// Loops with the robot's gains, compliance as its description says, at rest (zero PWM, the
    /// feedforward to ramp in).
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            robot: robot.clone(),
            control: robot.control,
            compliance: Compliance {
                enabled: robot.control.compliance,
                margin: robot.control.compliance_margin,
            },
            joints: [JointState::default(); 3],
            last_feedforward_current: [0.0; 3],
            ff_scale: 0,
            params: None,
            counts_per_radian: robot.sensors.counts_per_radian(),
            q4_per_amp: 16.0 / robot.sensors.amps_per_count(),
            volts_per_pwm: robot.electronics.supply_voltage / f64::from(robot.electronics.pwm_max),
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

    /// The board's integers these loops run with at a loop period of `dt` s.
    pub fn params(&self, dt: f64) -> LoopParams {
        LoopParams::new(&self.robot, &self.control, self.compliance, dt)
    }

    /// Replaces the gains (and the dead band, filter and feedforward); the loops carry on from their
    /// present output. Switching the feedforward on or off moves the difference into the PID's state,
    /// so the output does not jump.
    pub fn set_control(&mut self, control: Control) {
        if control.feedforward != self.control.feedforward {
            for i in 0..3 {
                let current = self.last_feedforward_current[i];
                let before = self.feedforward_applied(self.control.feedforward, current);
                let after = self.feedforward_applied(control.feedforward, current);
                self.joints[i].acc += before - after;
            }
        }
        self.control = control;
        self.params = None;
    }

    /// The current limit's settings.
    pub fn compliance(&self) -> Compliance {
        self.compliance
    }

    /// Turns the current limit on or off and sets its margin, A.
    pub fn set_compliance(&mut self, compliance: Compliance) {
        self.compliance = compliance;
        self.params = None;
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
        let pwm_max = self.robot.electronics.pwm_max;
        [0, 1, 2].map(|i| {
            if self.joints[i].limiting {
                JointStatus::Limiting
            } else if command.pwm[i].unsigned_abs() >= pwm_max {
                JointStatus::Saturated
            } else {
                JointStatus::Tracking
            }
        })
    }

    /// Forgets all history, PWM included: after an e-stop or a fault the coils restart from zero, and
    /// the feedforward ramps in again over [`FEEDFORWARD_RAMP`].
    pub fn reset(&mut self) {
        self.joints = [JointState::default(); 3];
        self.ff_scale = 0;
    }

    /// Starts the loops from the PWM now applied (when control passes to them from another mode), so
    /// the hand-over has no bump: the PID's state is what the output is beyond the (full) feedforward
    /// for `feedforward_current`, A. The PID's history is cleared and the current filter keeps
    /// running, as the board's `dc_adopt` does.
    pub fn adopt(&mut self, pwm: [i16; 3], feedforward_current: [f64; 3]) {
        self.ff_scale = FF_FULL;
        for i in 0..3 {
            let ff = self.feedforward_pwm(self.control.feedforward, feedforward_current[i]);
            self.joints[i].adopt(pwm[i].saturating_sub(ff));
        }
        self.last_feedforward_current =
            feedforward_current.map(|c| if c.is_finite() { c } else { 0.0 });
    }

    /// The feedforward for a model current, A, with the feedforward `on` or off, as whole PWM (what
    /// a board's Setpoint carries): R·i / (V/pwm_max), rounded, within ±pwm_max.
    fn feedforward_pwm(&self, on: bool, current: f64) -> i16 {
        let max = f64::from(self.robot.electronics.pwm_max);
        let pwm = current * self.robot.actuator.resistance / self.volts_per_pwm;
        if on && pwm.is_finite() {
            round(pwm).clamp(-max, max) as i16
        } else {
            0
        }
    }

    /// The feedforward applied now (the ramp's share of it), PWM in Q16.
    fn feedforward_applied(&self, on: bool, current: f64) -> i32 {
        let ff = self.feedforward_pwm(on, current);
        if self.ff_scale >= FF_FULL {
            i32::from(ff) * 65536
        } else {
            i32::from(ff) * self.ff_scale as i32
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
        let params = match self.params {
            Some((period, params)) if period == dt => params,
            _ => {
                let params = self.params(dt);
                self.params = Some((dt, params));
                params
            }
        };
        let (counts_per_radian, q4_per_amp) = (self.counts_per_radian, self.q4_per_amp);
        let mut pwm = [0i16; 3];
        for i in 0..3 {
            if targets.feedforward_current[i].is_finite() {
                self.last_feedforward_current[i] = targets.feedforward_current[i];
            }
            // The board's inputs: the count; the target as a count (the error in whole counts, as
            // the encoder resolves it); the current from the zero, the expected current and the
            // feedforward in the board's units.
            let n = m.encoder_counts[i];
            let error = round((targets.theta[i] - m.theta[i]) * counts_per_radian);
            let target = (f64::from(n) + error).clamp(f64::from(i32::MIN), f64::from(i32::MAX));
            let setpoint = JointSetpoint {
                target: target as i32,
                ff: self.feedforward_pwm(self.control.feedforward, targets.feedforward_current[i]),
                ie: q4(targets.expected_current[i] * q4_per_amp),
                limit: targets.limit,
            };
            let joint = &mut self.joints[i];
            joint.current_q4(&params, q4(m.current[i] * q4_per_amp));
            pwm[i] = joint.pid(&params, i, n, &setpoint, self.ff_scale);
        }
        self.ff_scale =
            fixed_point::ramp(self.ff_scale, fixed_point::ramp_step(dt, FEEDFORWARD_RAMP));
        ActuatorCommand { pwm }
    }
}

/// A value in 1/16 ADC counts, rounded, held to an i16 (0 for a value that is not a number).
fn q4(value: f64) -> i16 {
    if value.is_finite() {
        round(value).clamp(-32767.0, 32767.0) as i16
    } else {
        0
    }
}

/// `f64::round` (half away from zero), exactly, without the libm call: twelve a control cycle.
/// The truncation toward zero and the fraction it leaves are both exact for |x| < 2⁶³; beyond, x
/// is whole already.
fn round(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= 9.0e18 {
        return x;
    }
    let whole = x as i64;
    let fraction = x - whole as f64;
    let step = if fraction >= 0.5 {
        1
    } else if fraction <= -0.5 {
        -1
    } else {
        0
    };
    (whole + step) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_is_f64_round() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4503599627370495.5,
            4503599627370497.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NAN,
        ];
        let mut rng = crate::rng::Rng::new(3);
        values.extend((0..100_000).map(|_| (rng.uniform() - 0.5) * 2e4));
        for x in values {
            let (ours, std) = (round(x), x.round());
            assert!(
                ours == std || (ours.is_nan() && std.is_nan()),
                "{x}: {ours} vs {std}"
            );
        }
    }

    const DT: f64 = 1e-3;

    /// Loops on the shipped robot with only a proportional gain (or none), the limit off.
    fn loops(kp: f64, feedforward: bool) -> JointLoops {
        let mut robot = RobotDescription::vca_delta();
        robot.control.kp = [kp; 3];
        robot.control.ki = [0.0; 3];
        robot.control.kd = [0.0; 3];
        robot.control.feedforward = feedforward;
        robot.control.compliance = false;
        JointLoops::new(&robot)
    }

    /// A measurement `error` counts short of θ = 0.1 rad, and the targets around it.
    fn at(l: &JointLoops, error: i32, feedforward_current: f64) -> (Measurement, JointTargets) {
        let target = 0.1;
        let cpr = l.robot.sensors.counts_per_radian();
        let counts = (target * cpr).round() as i32 - error;
        let m = Measurement {
            theta: [f64::from(counts) / cpr; 3],
            encoder_counts: [counts; 3],
            ..Measurement::default()
        };
        let targets = JointTargets {
            theta: [target; 3],
            expected_current: [feedforward_current; 3],
            feedforward_current: [feedforward_current; 3],
            limit: false,
        };
        (m, targets)
    }

    fn step(l: &mut JointLoops, error: i32, feedforward_current: f64) -> i16 {
        let (m, t) = at(l, error, feedforward_current);
        l.update(&m, &t, DT).pwm[0]
    }

    #[test]
    fn a_changing_feedforward_reaches_the_coil() {
        let mut l = loops(0.0, true);
        l.adopt([0; 3], [0.0; 3]);
        // 12 V over 255 counts, R = 4 Ω: 85 PWM per ampere.
        assert_eq!(step(&mut l, 0, 0.4), 34);
        assert_eq!(step(&mut l, 0, 0.6), 51);
        assert_eq!(step(&mut l, 0, 0.2), 17);
        let mut off = loops(0.0, false);
        off.adopt([0; 3], [0.0; 3]);
        assert_eq!(step(&mut off, 0, 0.6), 0);
    }

    #[test]
    fn switching_the_feedforward_on_or_off_does_not_bump() {
        let mut l = loops(0.0, true);
        l.adopt([0; 3], [0.0; 3]);
        let on = step(&mut l, 0, 0.5);
        assert_eq!(on, 43);
        let mut control = *l.control();
        control.feedforward = false;
        l.set_control(control);
        assert_eq!(step(&mut l, 0, 0.5), on, "the PID's state took it over");
        control.feedforward = true;
        l.set_control(control);
        assert_eq!(step(&mut l, 0, 0.5), on);
        assert_eq!(
            step(&mut l, 0, 0.7),
            on + 17,
            "and changes pass through again"
        );
    }

    #[test]
    fn after_a_reset_the_feedforward_ramps_in_from_zero() {
        let mut l = loops(0.0, true);
        l.adopt([0; 3], [0.0; 3]);
        assert_eq!(step(&mut l, 0, 0.5), 43);
        l.reset();
        let ramp = (FEEDFORWARD_RAMP / DT).round() as usize;
        let outputs: Vec<i16> = (0..ramp + 10).map(|_| step(&mut l, 0, 0.5)).collect();
        assert_eq!(outputs[0], 0, "no stale feedforward");
        assert!(outputs.windows(2).all(|w| (w[1] - w[0]).abs() <= 1));
        // Half way: the board's whole-PWM feedforward (0.5 A is 42.5, so 43) times the ramp's share
        // after 100 steps of 328/65536: 21.52, rounded to 22.
        assert_eq!(outputs[ramp / 2], 22, "half way through the ramp");
        assert_eq!(*outputs.last().expect("outputs"), 43);
    }

    #[test]
    fn the_dead_band_pauses_the_integral_and_the_p_term_does_not_ratchet() {
        // Only the integral: an error inside the band (|e| < 2) leaves the PWM alone, one outside it
        // integrates.
        let mut robot = RobotDescription::vca_delta();
        robot.control.kp = [0.0; 3];
        robot.control.kd = [0.0; 3];
        robot.control.ki = [100.0; 3];
        robot.control.dead_band = 2;
        robot.control.feedforward = false;
        robot.control.compliance = false;
        let mut l = JointLoops::new(&robot);
        for _ in 0..100 {
            assert_eq!(step(&mut l, 1, 0.0), 0, "inside the band");
        }
        let outputs: Vec<i16> = (0..100).map(|_| step(&mut l, 2, 0.0)).collect();
        assert_eq!(outputs[99], 20, "0.2 PWM per cycle at 2 counts");
        // The P term: an error flickering across the band moves the PWM to and fro by K_p, and never
        // ratchets (every crossing used to add K_p).
        let mut l = loops(1.0, false);
        let first = step(&mut l, 1, 0.0);
        for _ in 0..200 {
            assert_eq!(step(&mut l, 0, 0.0), first - 1);
            assert_eq!(step(&mut l, 1, 0.0), first);
        }
        assert_eq!(step(&mut l, -1, 0.0), first - 2, "as a positional PID's");
    }

    #[test]
    fn the_anti_windup_holds_the_sum_within_the_driver_range() {
        // A growing error drives the output (85 PWM of feedforward plus the PID) to the limit ...
        let mut l = loops(50.0, true);
        l.adopt([0; 3], [0.0; 3]);
        step(&mut l, 0, 1.0);
        for e in 1..100 {
            assert_eq!(step(&mut l, e, 1.0), 255.min(85 + 50 * e as i16));
        }
        // ... and it comes off it as soon as the error shrinks: the PID's state stopped where the
        // sum reached the limit instead of winding up.
        assert_eq!(step(&mut l, 98, 1.0), 205);
    }
}
