//! The force-feedback paper's Figs. 14-17: a person presses the platform down onto a virtual wall,
//! in admittance mode (Figs. 14-15: the user's force, and the platform's Z against its reference, the
//! virtual mass's position) and in impedance mode (Figs. 16-17: the platform's Z, and the user's force
//! against the force the wall displays). When the platform touches the wall its Z goes flat.
//!
//! The figures belong to the haptic paper's robot (`RobotDescription::haptic_delta`, geared DC motors
//! and a force sensor); the scenario runs on whichever robot it is given, and the report gives it that
//! one. Each run is scored over time, like the circle ([`super::score`]): in admittance the platform's
//! Z against its reference of the same instant, in impedance the force the hand feels (the sensor's
//! reading) against the force the loop wants it to feel, while the hand presses.

use nalgebra::Vector3;
use serde::Serialize;

use super::Rig;
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::{Command, CommandError};
use crate::supervisor::{Mode, ModeRequest, WallRequest};

/// The wall and the press.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Wall height below home, m.
    pub wall_depth: f64,
    /// Wall stiffness, N/m.
    pub stiffness: f64,
    /// Wall damping, N·s/m.
    pub damping: f64,
    /// The hand's downward force at full press, N.
    pub force: f64,
    /// Ramp in and out, s.
    pub ramp: f64,
    /// Full press held, s.
    pub hold: f64,
    /// Presses, one after the other.
    pub presses: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            wall_depth: 2e-3,
            stiffness: 2000.0,
            damping: 0.0,
            force: 3.0,
            ramp: 0.3,
            hold: 1.0,
            presses: 2,
        }
    }
}

/// One control cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// s since the first press began.
    pub t: f64,
    /// The hand's force along Z, N (negative: pressing down).
    pub user_force: f64,
    /// The force sensor's Z reading, N.
    pub sensor_force: f64,
    /// True platform Z, m.
    pub z: f64,
    /// Platform Z as the controller measures it (encoders through the nominal kinematics), m.
    pub measured_z: f64,
    /// The reference: the virtual position in admittance, the anchor in impedance, m.
    pub reference: f64,
    /// The force the wall displays at the measured platform, N.
    pub wall_force: f64,
    /// Impedance: the force the loop wants the hand to feel along Z (F_des: spring-damper and wall),
    /// N. Admittance: the wall's force at the reference.
    pub desired_force: f64,
    /// The force the hand feels along Z by the force sensor, −F_S, N.
    pub displayed_force: f64,
}

/// RMS and largest of an error over time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorOverTime {
    /// RMS.
    pub rms: f64,
    /// Largest magnitude.
    pub max: f64,
    /// Samples scored.
    pub samples: usize,
}

impl ErrorOverTime {
    fn of(errors: impl Iterator<Item = f64>) -> Self {
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
        for e in errors {
            sum += e * e;
            max = max.max(e.abs());
            n += 1;
        }
        Self {
            rms: (sum / n.max(1) as f64).sqrt(),
            max,
            samples: n,
        }
    }
}

/// One run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// The mode.
    pub mode: Mode,
    /// Wall height, m.
    pub wall_z: f64,
    /// Wall stiffness, N/m.
    pub stiffness: f64,
    /// Every cycle.
    pub samples: Vec<Sample>,
}

impl Run {
    /// Penetration of the true platform into the wall averaged over the last half second of the
    /// first full press, m.
    pub fn held_penetration(&self, options: &Options) -> f64 {
        self.mean_penetration(options, |s| s.z)
    }

    /// The same, of the platform as the controller measures it, m: what the control law is
    /// responsible for (the true one adds the robot's static calibration error).
    pub fn held_penetration_measured(&self, options: &Options) -> f64 {
        self.mean_penetration(options, |s| s.measured_z)
    }

    fn mean_penetration(&self, options: &Options, z: impl Fn(&Sample) -> f64) -> f64 {
        let end = options.ramp + options.hold;
        let held: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.t > end - 0.5 && s.t <= end)
            .map(|s| (self.wall_z - z(s)).max(0.0))
            .collect();
        held.iter().sum::<f64>() / held.len().max(1) as f64
    }

    /// The samples of every full press's hold after `settle` seconds of it (the ramps and the first
    /// `settle` left out: the contact transient).
    fn held(&self, options: &Options, settle: f64) -> impl Iterator<Item = &Sample> {
        let press = 2.0 * options.ramp + options.hold;
        let period = press + GAP;
        let from = options.ramp + settle;
        let to = options.ramp + options.hold;
        self.samples.iter().filter(move |s| {
            let local = s.t % period;
            local >= from && local <= to
        })
    }

    /// Time-indexed Z tracking, m: z(t) − z_ref(t) over the whole run, the platform as the controller
    /// measures it (admittance: how closely the joint loops follow the reference the force loop
    /// integrates; the true platform adds the robot's static calibration error to it).
    pub fn z_tracking(&self) -> ErrorOverTime {
        ErrorOverTime::of(self.samples.iter().map(|s| s.measured_z - s.reference))
    }

    /// Time-indexed force tracking while the hand holds its press, N: F_hand(t) − F_des(t) (impedance:
    /// how closely the inner loop makes the hand feel what the wall asks), from `settle` s into each
    /// hold to its end.
    pub fn force_tracking(&self, options: &Options, settle: f64) -> ErrorOverTime {
        ErrorOverTime::of(
            self.held(options, settle)
                .map(|s| s.displayed_force - s.desired_force),
        )
    }

    /// Peak-to-peak Z over a window, m: how much the platform still moves.
    pub fn z_swing(&self, from: f64, to: f64) -> f64 {
        let (lo, hi) = self
            .samples
            .iter()
            .filter(|s| s.t >= from && s.t <= to)
            .fold((f64::MAX, f64::MIN), |(lo, hi), s| {
                (lo.min(s.z), hi.max(s.z))
            });
        (hi - lo).max(0.0)
    }
}

fn refused(e: CommandError) -> KinematicsError {
    KinematicsError::Unreachable {
        leg: None,
        reason: e.to_string(),
    }
}

/// Rest between presses, s.
const GAP: f64 = 1.0;

/// Runs the presses on a fresh simulated `robot` in `mode` (admittance or impedance).
pub fn run(
    robot: &RobotDescription,
    mode: Mode,
    options: &Options,
) -> Result<Run, KinematicsError> {
    let mut rig = Rig::new(robot, 1000.0)?;
    rig.run(1.5);
    let home = rig.supervisor.home();
    let wall_z = home.z - options.wall_depth;
    rig.apply(Command::Wall(WallRequest {
        enabled: true,
        z: Some(wall_z),
        stiffness: Some(options.stiffness),
        damping: Some(options.damping),
        inertia: None,
    }))
    .map_err(refused)?;
    rig.apply(Command::Mode(ModeRequest {
        mode,
        mass: None,
        damping: None,
        stiffness: None,
    }))
    .map_err(refused)?;
    let o = options;
    let press = 2.0 * o.ramp + o.hold;
    let gap = GAP;
    let total = o.presses as f64 * (press + gap);
    let cycles = (total / rig.dt).round() as usize;
    let mut samples = Vec::with_capacity(cycles);
    for k in 0..cycles {
        let t = k as f64 * rig.dt;
        let local = t % (press + gap);
        let level = (local / o.ramp)
            .clamp(0.0, 1.0)
            .min(((press - local) / o.ramp).clamp(0.0, 1.0));
        let user = -o.force * level;
        let _ = rig.apply(Command::Push(Vector3::new(0.0, 0.0, user)));
        rig.run(rig.dt);
        let (Some(state), Ok(pose)) = (rig.state.as_ref(), rig.sim.plant().pose()) else {
            continue;
        };
        let sensor_force = state.force_sensor.map_or(0.0, |f| f[2]);
        let desired_force = match rig.supervisor.force_command() {
            Some(f) => f.desired.z,
            None => state.wall.force(state.target[2], 0.0),
        };
        samples.push(Sample {
            t,
            user_force: user,
            sensor_force,
            z: pose.p.z,
            measured_z: state.ee[2],
            reference: state.target[2],
            wall_force: state.wall.force(state.ee[2], 0.0),
            desired_force,
            displayed_force: -sensor_force,
        });
    }
    Ok(Run {
        mode,
        wall_z,
        stiffness: o.stiffness,
        samples,
    })
}
