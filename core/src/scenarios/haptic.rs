//! The force-feedback paper's Figs. 14-17: a person presses the platform down onto a virtual wall,
//! in admittance mode (Figs. 14-15: the user's force, and the platform's Z against its reference, the
//! virtual mass's position) and in impedance mode (Figs. 16-17: the platform's Z, and the user's force
//! against the force the wall displays). When the platform touches the wall its Z goes flat.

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
    /// The reference: the virtual position in admittance, the anchor in impedance, m.
    pub reference: f64,
    /// The force the wall displays at the measured platform, N.
    pub wall_force: f64,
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
    /// Penetration into the wall averaged over the last half second of the first full press, m.
    pub fn held_penetration(&self, options: &Options) -> f64 {
        let end = options.ramp + options.hold;
        let held: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.t > end - 0.5 && s.t <= end)
            .map(|s| (self.wall_z - s.z).max(0.0))
            .collect();
        held.iter().sum::<f64>() / held.len().max(1) as f64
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
    let gap = 1.0;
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
        samples.push(Sample {
            t,
            user_force: user,
            sensor_force: state.force_sensor.map_or(0.0, |f| f[2]),
            z: pose.p.z,
            reference: state.target[2],
            wall_force: state.wall.force(state.ee[2], 0.0),
        });
    }
    Ok(Run {
        mode,
        wall_z,
        stiffness: o.stiffness,
        samples,
    })
}
