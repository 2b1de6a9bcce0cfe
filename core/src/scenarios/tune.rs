//! Tuning the joint PIDs the way the VCA paper did (§3.1, Ziegler-Nichols), in simulation: find each
//! joint's ultimate gain K_u and period T_u, then apply a Ziegler-Nichols rule.
//!
//! The paper raised K_p until the joint oscillated. Here the same point is found without risking the
//! robot by Åström and Hägglund's relay test: the joint's PWM is switched ±d around its holding value
//! by the sign of its error (with a hysteresis of ε counts against encoder flicker); the loop settles
//! into a limit cycle of amplitude a and period T_u at the phase crossover, where the describing
//! function of the relay gives K_u = 4d / (π √(a² − ε²)). The other two joints hold their poses under
//! their own PIDs meanwhile, since the legs are coupled through the platform.

use serde::Serialize;

use super::Rig;
use crate::driver::{ActuatorCommand, Driver, DriverError, Measurement};
use crate::kinematics::KinematicsError;
use crate::robot::{Control, RobotDescription};
use crate::sim::SimDriver;

/// Relay amplitude, PWM counts.
const RELAY: f64 = 12.0;
/// Relay hysteresis, encoder counts.
const HYSTERESIS: f64 = 1.0;

/// What the relay test found for one joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ultimate {
    /// Ultimate gain, PWM counts per encoder count.
    pub gain: f64,
    /// Ultimate period, s.
    pub period: f64,
    /// Limit-cycle amplitude, counts.
    pub amplitude: f64,
}

/// A Ziegler-Nichols rule: K_p = a K_u, T_i = b T_u, T_d = c T_u.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rule {
    /// Name, as the CLI takes it.
    pub name: &'static str,
    /// K_p / K_u.
    pub kp: f64,
    /// T_i / T_u.
    pub ti: f64,
    /// T_d / T_u.
    pub td: f64,
}

/// The classic rule and the two gentler ones usually quoted beside it.
pub const RULES: [Rule; 3] = [
    Rule {
        name: "classic",
        kp: 0.6,
        ti: 0.5,
        td: 0.125,
    },
    Rule {
        name: "some-overshoot",
        kp: 0.33,
        ti: 0.5,
        td: 0.33,
    },
    Rule {
        name: "no-overshoot",
        kp: 0.2,
        ti: 0.5,
        td: 0.33,
    },
];

impl Rule {
    /// (K_p, K_i, K_d) in the controller's units for `u`.
    pub fn gains(&self, u: &Ultimate) -> (f64, f64, f64) {
        let kp = self.kp * u.gain;
        let ti = self.ti * u.period;
        let td = self.td * u.period;
        (kp, kp / ti, kp * td)
    }

    /// The robot's control settings with this rule's gains for each joint.
    pub fn apply(&self, control: &Control, ultimate: &[Ultimate; 3]) -> Control {
        let mut c = *control;
        for j in 0..3 {
            let (kp, ki, kd) = self.gains(&ultimate[j]);
            c.kp[j] = kp;
            c.ki[j] = ki;
            c.kd[j] = kd;
        }
        c
    }
}

/// A simulator whose joint `joint` is driven by a relay instead of its PID.
struct Relay {
    inner: SimDriver,
    joint: usize,
    hold: f64,
    target: f64,
    high: bool,
    last: Option<Measurement>,
}

impl Driver for Relay {
    fn info(&self) -> crate::driver::DriverInfo {
        self.inner.info()
    }

    fn read(&mut self, period: f64) -> Result<Measurement, DriverError> {
        let m = self.inner.read(period)?;
        self.last = Some(m);
        Ok(m)
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        let mut command = *command;
        if let Some(m) = self.last {
            let error = self.target - f64::from(m.encoder_counts[self.joint]);
            if error > HYSTERESIS {
                self.high = true;
            } else if error < -HYSTERESIS {
                self.high = false;
            }
            let u = self.hold + if self.high { RELAY } else { -RELAY };
            command.pwm[self.joint] = u.round() as i16;
        }
        self.inner.write(&command)
    }
}

/// Runs the relay test on each joint of `robot` at home.
pub fn ultimate(robot: &RobotDescription) -> Result<[Ultimate; 3], KinematicsError> {
    let mut found = [Ultimate {
        gain: 0.0,
        period: 0.0,
        amplitude: 0.0,
    }; 3];
    for joint in 0..3 {
        let mut rig = Rig::new(robot, 1000.0)?;
        rig.run(2.0);
        let (hold, target) = rig.state.as_ref().map_or((0.0, 0.0), |s| {
            (
                f64::from(s.joints[joint].pwm),
                f64::from(s.joints[joint].encoder_counts),
            )
        });
        let mut relay = Relay {
            inner: rig.sim.clone(),
            joint,
            hold,
            target,
            high: true,
            last: None,
        };
        let mut counts = Vec::new();
        for k in 0..4000 {
            let state = rig.supervisor.cycle(&mut relay, rig.dt);
            if k >= 1500 {
                counts.push(f64::from(state.joints[joint].encoder_counts));
            }
        }
        found[joint] = limit_cycle(&counts, rig.dt);
    }
    Ok(found)
}

/// Amplitude and period of a sampled limit cycle, and the ultimate gain they imply.
fn limit_cycle(counts: &[f64], dt: f64) -> Ultimate {
    let n = counts.len().max(1) as f64;
    let mean = counts.iter().sum::<f64>() / n;
    let (lo, hi) = counts
        .iter()
        .fold((f64::MAX, f64::MIN), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    let amplitude = 0.5 * (hi - lo);
    // Upward crossings of the mean, with the hysteresis so flicker does not count.
    let mut crossings = Vec::new();
    let mut below = true;
    for (k, &c) in counts.iter().enumerate() {
        if below && c > mean + 0.5 * HYSTERESIS {
            crossings.push(k);
            below = false;
        } else if c < mean - 0.5 * HYSTERESIS {
            below = true;
        }
    }
    let period = match (crossings.first(), crossings.last()) {
        (Some(&a), Some(&b)) if crossings.len() > 1 => {
            (b - a) as f64 * dt / (crossings.len() - 1) as f64
        }
        _ => 0.0,
    };
    let effective = (amplitude * amplitude - HYSTERESIS * HYSTERESIS)
        .max(0.25)
        .sqrt();
    Ultimate {
        gain: 4.0 * RELAY / (std::f64::consts::PI * effective),
        period,
        amplitude,
    }
}

/// How well a set of gains does on the tasks that matter: the paper's circle and a 1 mm jog.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// RMS radial error on the 4 mm circle, m.
    pub circle_rms: f64,
    /// Largest radial error on the circle, m.
    pub circle_max: f64,
    /// Largest distance from target 2 s after a 1 mm jog along ±X, ±Y, ±Z, m.
    pub jog_error: f64,
    /// Largest distance from target 0.5 s after the same jogs, m: how briskly the joints settle.
    pub jog_settle: f64,
}

impl Score {
    /// One number to minimise: the circle's worst error, with gains ruled out whose jogs miss
    /// 0.2 mm after 2 s or are not within it after 0.5 s (too soft to hold against a hand).
    fn cost(&self) -> f64 {
        let penalty = |miss: bool| if miss { 1.0 } else { 0.0 };
        self.circle_max + penalty(self.jog_error > 0.2e-3) + penalty(self.jog_settle > 0.2e-3)
    }
}

/// Scores `control` on `robot`.
pub fn score(robot: &RobotDescription, control: &Control) -> Result<Score, KinematicsError> {
    let mut r = robot.clone();
    r.control = *control;
    let (circle_rms, circle_max) =
        super::fig8::run(&r, &super::fig8::Options::default())?.radial_error_stats();
    let (mut jog_error, mut jog_settle) = (0.0f64, 0.0f64);
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let mut rig = Rig::new(&r, 1000.0)?;
            rig.run(1.0);
            let mut step = nalgebra::Vector3::zeros();
            step[axis] = sign * 1e-3;
            if rig.apply(crate::supervisor::Command::Jog(step)).is_err() {
                return Err(KinematicsError::Unreachable {
                    leg: None,
                    reason: "1 mm jog from home".into(),
                });
            }
            rig.run(0.5);
            jog_settle =
                jog_settle.max((rig.sim.plant().pose()?.p - rig.supervisor.target()).norm());
            rig.run(1.5);
            jog_error = jog_error.max((rig.sim.plant().pose()?.p - rig.supervisor.target()).norm());
        }
    }
    Ok(Score {
        circle_rms,
        circle_max,
        jog_error,
        jog_settle,
    })
}

/// The paper's second step: starting from a Ziegler-Nichols rule, adjust K_p, K_i and K_d "till
/// optimum motion was achieved". Here: a small grid of multiples of the start, scored on the circle
/// and the jog; the best is returned with its score.
pub fn refine(
    robot: &RobotDescription,
    start: &Control,
) -> Result<(Control, Score), KinematicsError> {
    let mut best = (*start, score(robot, start)?);
    for kp in [0.5, 0.75, 1.0, 1.5] {
        for ki in [0.25, 0.5, 1.0] {
            for kd in [0.5, 1.0] {
                let mut c = *start;
                for j in 0..3 {
                    c.kp[j] = start.kp[j] * kp;
                    c.ki[j] = start.ki[j] * ki;
                    c.kd[j] = start.kd[j] * kd;
                }
                let s = score(robot, &c)?;
                if s.cost() < best.1.cost() {
                    best = (c, s);
                }
            }
        }
    }
    Ok(best)
}
