//! How well the current limit judges on a robot whose plant is not its model: false trips (the
//! limit pausing a joint's PID with no hand on the robot) and late trips (a push having to grow
//! further before the limit acts), measured on the same runs for any description, so the robot as
//! built can be compared with the ideal plant (`docs/MODELS.md`).

use nalgebra::Vector3;
use serde::Serialize;

use super::{Rig, fig9};
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::Command;

/// What the limit did with nobody touching the robot: 27 held poses over the workspace, then one
/// lap of the 4 mm circle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Unforced {
    /// Control cycles run.
    pub cycles: usize,
    /// Cycles with at least one joint's PID paused by the limit: false trips.
    pub paused_cycles: usize,
    /// Times a joint went from running to paused.
    pub trips: usize,
    /// Of the paused cycles, those on the circle (the rest are in the holds and the moves between).
    pub circle_paused_cycles: usize,
    /// The hold whose settled current the model misjudged most: its position, m, and joint.
    pub worst_hold: ([f64; 3], usize),
    /// The largest |mean measured − expected| current of a settled hold, A: how far the static
    /// model misjudges the robot at rest (the limit's margin is what it may spend on this).
    pub worst_hold_mismatch: f64,
    /// The limit's margin, A.
    pub margin: f64,
}

/// When the limit acted under the VCA paper's push (fig. 9: 10 N sideways, ramped in over 0.3 s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Push {
    /// The hand's force when a joint first paused, N (`None`: never).
    pub force_at_first_trip: Option<f64>,
    /// Time from the push's start to the first pause, s.
    pub time_to_first_trip: Option<f64>,
}

/// Points over the workspace: a 3×3×3 grid, ±6 mm across and ±5 mm up and down around home, each
/// pulled inside the workspace and kept off its very edge.
fn grid(rig: &Rig) -> Result<Vec<Vector3<f64>>, KinematicsError> {
    let k = rig.supervisor.kinematics();
    let home = k.home()?.p;
    let mut points = Vec::new();
    for x in [-6e-3, 0.0, 6e-3] {
        for y in [-6e-3, 0.0, 6e-3] {
            for z in [-5e-3, 0.0, 5e-3] {
                let c = k.clamp_towards(&home, &(home + Vector3::new(x, y, z)))?;
                points.push(home + 0.9 * (c.p - home));
            }
        }
    }
    Ok(points)
}

/// `robot` (the shipped VCA robot) with its `[plant]` deviations at its parts' tolerance limits
/// (about 2-3σ; the shipped `[plant]` is a typical 1-1.5σ draw): the case where the current limit's
/// margin runs out, and the one calibration must mend.
pub fn at_the_tolerance_limits(robot: &RobotDescription) -> RobotDescription {
    let mut r = robot.clone();
    let p = &mut r.plant;
    p.torque_constant = [-0.06, 0.03, 0.08];
    p.resistance = [0.05, -0.04, 0.08];
    p.spring_rate = [0.08, -0.06, 0.10];
    p.spring_preload = [0.10, -0.05, 0.12];
    p.l1 = 0.0002;
    p.l2 = -0.0003;
    p.encoder_zero = [0.0052, -0.0035, 0.0026];
    p.current_offset = [0.012, -0.025, 0.031];
    p.current_gain_error = [0.010, -0.013, 0.015];
    r
}

fn unreachable(e: impl std::fmt::Display) -> KinematicsError {
    KinematicsError::Unreachable {
        leg: None,
        reason: e.to_string(),
    }
}

/// Holds each grid pose 1.5 s and runs one lap of the circle, counting what the limit does.
pub fn unforced(robot: &RobotDescription) -> Result<Unforced, KinematicsError> {
    let mut rig = Rig::new(robot, 1000.0)?;
    rig.run(1.0);
    let mut was = [false; 3];
    let (mut cycles, mut paused_cycles, mut trips) = (0usize, 0usize, 0usize);
    let mut count = |s: &crate::supervisor::Snapshot| {
        let paused = s.joints.map(|j| j.paused);
        cycles += 1;
        paused_cycles += usize::from(paused.iter().any(|&p| p));
        trips += (0..3).filter(|&i| paused[i] && !was[i]).count();
        was = paused;
    };
    let (mut worst, mut worst_hold) = (0.0f64, ([0.0; 3], 0));
    for p in grid(&rig)? {
        rig.apply(Command::Target(p)).map_err(unreachable)?;
        rig.run_with(1.0, &mut count);
        let (mut measured, mut expected, mut n) = ([0.0; 3], [0.0; 3], 0.0);
        rig.run_with(0.5, |s| {
            count(s);
            for i in 0..3 {
                measured[i] += s.joints[i].current;
                expected[i] += s.joints[i].current_expected;
            }
            n += 1.0;
        });
        for i in 0..3 {
            let mismatch = ((measured[i] - expected[i]) / f64::max(n, 1.0)).abs();
            if mismatch > worst {
                (worst, worst_hold) = (mismatch, (p.into(), i));
            }
        }
    }
    let home = rig.supervisor.home();
    rig.apply(Command::Target(home)).map_err(unreachable)?;
    rig.run_with(1.0, &mut count);
    rig.apply(Command::Trajectory(
        crate::supervisor::TrajectoryRequest::Circle {
            center: Some(home.into()),
            radius: 4e-3,
            period: 4.0,
            revolutions: Some(1.0),
        },
    ))
    .map_err(unreachable)?;
    let mut circle = 0usize;
    rig.run_with(5.0, |s| {
        count(s);
        circle += usize::from(s.joints.iter().any(|j| j.paused));
    });
    Ok(Unforced {
        cycles,
        paused_cycles,
        trips,
        circle_paused_cycles: circle,
        worst_hold,
        worst_hold_mismatch: worst,
        margin: robot.control.compliance_margin,
    })
}

/// The VCA paper's push with the limit on: when it first acted.
pub fn push(robot: &RobotDescription) -> Result<Push, KinematicsError> {
    let options = fig9::Options::default();
    let run = fig9::run(robot, true, &options)?;
    let first = run
        .samples
        .iter()
        .find(|s| s.push > 0.0 && s.paused.iter().any(|&p| p));
    Ok(Push {
        force_at_first_trip: first.map(|s| s.push),
        time_to_first_trip: first.map(|s| s.t - options.before),
    })
}
