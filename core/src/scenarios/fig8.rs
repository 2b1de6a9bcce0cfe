//! The VCA paper's Fig. 8: the delta following a horizontal circle of radius 4 mm, desired against
//! actual path. The paper filmed a marker on the end-effector; here the "camera" is the simulator's
//! true platform position, and the encoder-based estimate is recorded beside it.

use nalgebra::Vector3;
use serde::Serialize;

use super::Rig;
use super::score::TrackingScore;
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::Command;
use crate::supervisor::TrajectoryRequest;

/// The circle and how long to watch it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Radius, m.
    pub radius: f64,
    /// Seconds per revolution.
    pub period: f64,
    /// Revolutions run before measuring (the approach and the first lap's transient).
    pub warm_up: f64,
    /// Revolutions measured.
    pub measured: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            radius: 4e-3,
            period: 4.0,
            warm_up: 1.0,
            measured: 2.0,
        }
    }
}

/// One sample of the measured laps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Sample {
    /// Time on the circle, s.
    pub t: f64,
    /// Desired position (the setpoint), m.
    pub desired: [f64; 3],
    /// True platform position, m.
    pub actual: [f64; 3],
    /// Platform position from the encoders, m.
    pub measured: [f64; 3],
}

/// The run's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fig8 {
    /// Circle centre, m.
    pub centre: [f64; 3],
    /// Radius, m.
    pub radius: f64,
    /// True platform position less the setpoint while holding the centre before the circle, m: the
    /// static error that the robot as built has there (encoder zero and link length errors the
    /// controller cannot know, and the dead band), which a camera registered on the robot at rest
    /// would take out.
    pub registration: [f64; 3],
    /// The measured laps, every control cycle.
    pub samples: Vec<Sample>,
}

/// Which position of the platform a score judges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum View {
    /// The true platform position (the paper's camera), as it is.
    True,
    /// The true position less [`Fig8::registration`]: the loop's own error, without the static
    /// calibration error of the robot as built.
    Registered,
    /// The encoder-based estimate (the nominal kinematics of the measured angles): what the loop
    /// itself sees.
    Encoders,
}

impl Fig8 {
    /// Distance from `p` to the reference circle (in 3-D: the radial and the vertical error), m.
    pub fn contour_error(&self, p: &[f64; 3]) -> f64 {
        let c = &self.centre;
        let rho = (p[0] - c[0]).hypot(p[1] - c[1]);
        (rho - self.radius).hypot(p[2] - c[2])
    }

    /// The platform position of `sample` as `view` sees it, m.
    pub fn position(&self, sample: &Sample, view: View) -> [f64; 3] {
        match view {
            View::True => sample.actual,
            View::Registered => [0, 1, 2].map(|i| sample.actual[i] - self.registration[i]),
            View::Encoders => sample.measured,
        }
    }

    /// Time-indexed tracking error ‖p(t) − p_ref(t)‖ and contour error of every sample, as `view`
    /// sees the platform, m.
    pub fn errors(&self, view: View) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.samples.iter().map(move |s| {
            let p = self.position(s, view);
            let tracking = (Vector3::from(p) - Vector3::from(s.desired)).norm();
            (tracking, self.contour_error(&p))
        })
    }

    /// The run's tracking and contour scores as `view` sees the platform.
    pub fn score(&self, view: View) -> TrackingScore {
        TrackingScore::of(self.errors(view))
    }

    /// Radial error of each true sample, |p − c|_xy − r, m.
    pub fn radial_errors(&self) -> impl Iterator<Item = f64> + '_ {
        self.samples.iter().map(|s| {
            let (dx, dy) = (s.actual[0] - self.centre[0], s.actual[1] - self.centre[1]);
            (dx * dx + dy * dy).sqrt() - self.radius
        })
    }

    /// RMS and largest absolute radial error, m.
    pub fn radial_error_stats(&self) -> (f64, f64) {
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
        for e in self.radial_errors() {
            sum += e * e;
            max = max.max(e.abs());
            n += 1;
        }
        ((sum / n.max(1) as f64).sqrt(), max)
    }

    /// Time-indexed tracking error: RMS and largest ‖p(t) − p_ref(t)‖ of the true platform against
    /// the setpoint of the same cycle, m. Unlike the radial error it counts lagging behind along the
    /// circle.
    pub fn tracking_error_stats(&self) -> (f64, f64) {
        let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
        for s in &self.samples {
            let e = (Vector3::from(s.actual) - Vector3::from(s.desired)).norm();
            sum += e * e;
            max = max.max(e);
            n += 1;
        }
        ((sum / n.max(1) as f64).sqrt(), max)
    }

    /// How far the platform trails the setpoint around the circle, s: the mean angle (about the
    /// centre, in the horizontal plane) from the true position to the setpoint, over the angular
    /// rate. Positive when the platform lags.
    pub fn phase_lag(&self, period: f64) -> f64 {
        let angle = |p: &[f64; 3]| (p[1] - self.centre[1]).atan2(p[0] - self.centre[0]);
        let n = self.samples.len().max(1) as f64;
        let mean = self
            .samples
            .iter()
            .map(|s| {
                let d = angle(&s.desired) - angle(&s.actual);
                // Wrapped to (−π, π].
                (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
            })
            .sum::<f64>()
            / n;
        mean / (std::f64::consts::TAU / period)
    }
}

/// Runs the circle on a fresh simulated `robot` in position mode.
pub fn run(robot: &RobotDescription, options: &Options) -> Result<Fig8, KinematicsError> {
    let mut rig = Rig::new(robot, 1000.0)?;
    rig.run(0.8);
    // Holding the centre: the static error of the robot as built, averaged over 0.2 s.
    let (mut offset, mut n) = (Vector3::zeros(), 0.0);
    for _ in 0..(0.2 / rig.dt).round() as usize {
        rig.run(rig.dt);
        if let (Some(state), Ok(pose)) = (rig.state.as_ref(), rig.sim.plant().pose()) {
            offset += pose.p - Vector3::from(state.setpoint);
            n += 1.0;
        }
    }
    let registration = (offset / f64::max(n, 1.0)).into();
    let centre = rig.supervisor.home();
    let request = TrajectoryRequest::Circle {
        center: Some(centre.into()),
        radius: options.radius,
        period: options.period,
        revolutions: None,
    };
    rig.apply(Command::Trajectory(request))
        .map_err(|e| KinematicsError::Unreachable {
            leg: None,
            reason: e.to_string(),
        })?;
    // The approach to the circle's start takes well under a second.
    rig.run(1.0 + options.warm_up * options.period);
    let mut samples = Vec::new();
    let start = rig.state.as_ref().map_or(0.0, |s| s.t);
    let cycles = (options.measured * options.period / rig.dt).round() as usize;
    for _ in 0..cycles {
        rig.run(rig.dt);
        let (Some(state), Ok(pose)) = (rig.state.as_ref(), rig.sim.plant().pose()) else {
            continue;
        };
        samples.push(Sample {
            t: state.t - start,
            desired: state.setpoint,
            actual: pose.p.into(),
            measured: state.ee,
        });
    }
    Ok(Fig8 {
        centre: centre.into(),
        radius: options.radius,
        registration,
        samples,
    })
}

/// The true position, as a vector, of a sample (for plots).
pub fn actual(sample: &Sample) -> Vector3<f64> {
    Vector3::from(sample.actual)
}
