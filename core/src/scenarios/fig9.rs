//! The VCA paper's Fig. 9: actuator current under an external force on the platform, with and without
//! the current limit. Holding home in position mode, a hand pushes the platform sideways, holds, and
//! lets go.

use nalgebra::Vector3;
use serde::Serialize;

use super::Rig;
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::Command;
use crate::supervisor::ComplianceRequest;

/// The push.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The hand's force at full push, N.
    pub force: Vector3<f64>,
    /// Hold before the push, s.
    pub before: f64,
    /// Ramp in and out, s.
    pub ramp: f64,
    /// Full push held, s.
    pub hold: f64,
    /// Watched after release, s.
    pub after: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            force: Vector3::new(-10.0, 0.0, 0.0),
            before: 1.0,
            ramp: 0.3,
            hold: 2.0,
            after: 3.0,
        }
    }
}

/// One control cycle of the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// s since the run started.
    pub t: f64,
    /// The hand's force along the push, N.
    pub push: f64,
    /// Measured current per joint, A.
    pub current: [f64; 3],
    /// The static model's current per joint, A.
    pub expected: [f64; 3],
    /// True platform displacement from where it held before the push, m.
    pub deflection: f64,
    /// Whether each joint's PID was paused.
    pub paused: [bool; 3],
}

/// One run (limit on or off).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// The current limit on.
    pub limited: bool,
    /// The margin, A.
    pub margin: f64,
    /// Every cycle.
    pub samples: Vec<Sample>,
    /// When the hand let go completely, s.
    pub released_at: f64,
    /// The push's ramp time, s.
    pub ramp: f64,
}

/// What a run shows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Largest measured current of any joint, A.
    pub peak_current: f64,
    /// Longest unbroken time any joint's current spent above 1.1 × (expected + margin), s.
    pub longest_over_limit: f64,
    /// Largest deflection while pushed, m.
    pub max_deflection: f64,
    /// Mean deflection over the last half second of the full push, m: how far the robot yields.
    pub held_deflection: f64,
    /// Distance from the pre-push position 2 s after release, m.
    pub return_error: f64,
}

impl Run {
    /// The headline numbers.
    pub fn summary(&self, dt: f64) -> Summary {
        let mut peak = 0.0f64;
        let mut longest = 0.0f64;
        let mut runs = [0.0f64; 3];
        let mut max_deflection = 0.0f64;
        let mut return_error = 0.0;
        let (mut held, mut held_n) = (0.0, 0u32);
        let full_until = self.released_at - self.ramp;
        for s in &self.samples {
            if s.t > full_until - 0.5 && s.t <= full_until {
                held += s.deflection;
                held_n += 1;
            }
            for j in 0..3 {
                peak = peak.max(s.current[j].abs());
                let over = s.current[j].abs() > 1.1 * (s.expected[j].abs() + self.margin);
                runs[j] = if over { runs[j] + dt } else { 0.0 };
                longest = longest.max(runs[j]);
            }
            if s.t <= self.released_at {
                max_deflection = max_deflection.max(s.deflection);
            }
            if s.t <= self.released_at + 2.0 {
                return_error = s.deflection;
            }
        }
        Summary {
            peak_current: peak,
            longest_over_limit: longest,
            max_deflection,
            held_deflection: held / f64::from(held_n.max(1)),
            return_error,
        }
    }
}

/// Runs the push on a fresh simulated `robot`, with the current limit on or off.
pub fn run(
    robot: &RobotDescription,
    limited: bool,
    options: &Options,
) -> Result<Run, KinematicsError> {
    let mut rig = Rig::new(robot, 1000.0)?;
    let margin = robot.control.compliance_margin;
    let _ = rig.apply(Command::Compliance(ComplianceRequest {
        enabled: Some(limited),
        margin: None,
    }));
    rig.run(options.before);
    let rest = rig.sim.plant().pose()?.p;
    let o = options;
    let total = o.before + 2.0 * o.ramp + o.hold + o.after;
    let released_at = o.before + 2.0 * o.ramp + o.hold;
    let mut samples = Vec::new();
    let cycles = ((total - o.before) / rig.dt).round() as usize;
    for k in 0..cycles {
        let t = o.before + k as f64 * rig.dt;
        let level = ((t - o.before) / o.ramp)
            .clamp(0.0, 1.0)
            .min(((released_at - t) / o.ramp).clamp(0.0, 1.0));
        let _ = rig.apply(Command::Push(o.force * level));
        rig.run(rig.dt);
        let (Some(state), Ok(pose)) = (rig.state.as_ref(), rig.sim.plant().pose()) else {
            continue;
        };
        samples.push(Sample {
            t,
            push: o.force.norm() * level,
            current: state.joints.map(|j| j.current),
            expected: state.joints.map(|j| j.current_expected),
            deflection: (pose.p - rest).norm(),
            paused: state.joints.map(|j| j.paused),
        });
    }
    Ok(Run {
        limited,
        margin,
        samples,
        released_at,
        ramp: o.ramp,
    })
}
