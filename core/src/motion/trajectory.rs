//! Trajectories in position mode: the paper's circle (Fig. 8) and straight lines through waypoints
//! (a line is one waypoint; going home is a line to home). Each first approaches its start through the
//! shaper, so starting one never steps the setpoint.

use nalgebra::Vector3;

use super::{Shaper, TrajectoryKind};

/// What to follow.
#[derive(Debug, Clone, PartialEq)]
pub enum Path {
    /// A circle in the horizontal plane through `centre`, starting at +X from it, anticlockwise seen
    /// from +Z.
    Circle {
        /// Centre, m.
        centre: Vector3<f64>,
        /// Radius, m.
        radius: f64,
        /// Time per revolution, s.
        period: f64,
        /// Revolutions to make; `None` goes on until stopped.
        revolutions: Option<f64>,
    },
    /// Straight lines through each point in turn.
    Waypoints {
        /// The points, m.
        points: Vec<Vector3<f64>>,
        /// Cruise speed, m/s (the shaper's limit applies too).
        speed: f64,
    },
}

impl Path {
    /// Where the circle is at time `t` after its start, with the angular rate ramped up over
    /// `ramp` seconds so the start does not jerk.
    fn circle_point(
        centre: &Vector3<f64>,
        radius: f64,
        period: f64,
        ramp: f64,
        t: f64,
    ) -> Vector3<f64> {
        // φ(t) = ω (t − ramp/2) past the ramp, ω t²/(2 ramp) during it; in turns (φ / 2π), whose
        // whole part drops out exactly, so the kernels of `trig` take the rest (this runs every
        // control cycle of a circle).
        let turns = if t < ramp {
            t * t / (2.0 * ramp * period)
        } else {
            (t - ramp / 2.0) / period
        };
        let (sin, cos) = if (0.0..4.5e15).contains(&turns) {
            crate::kinematics::trig::sin_cos_turn(crate::kinematics::trig::fraction(turns))
        } else {
            (std::f64::consts::TAU * turns).sin_cos()
        };
        centre + radius * Vector3::new(cos, sin, 0.0)
    }

    /// The first point.
    pub fn start(&self) -> Option<Vector3<f64>> {
        match self {
            Path::Circle { centre, radius, .. } => Some(centre + Vector3::x() * *radius),
            Path::Waypoints { points, .. } => points.first().copied(),
        }
    }

    /// Points along the path itself, from its start, spaced at most `step` apart, to check it
    /// against the workspace. This is the long check (a thousand waypoints across the workspace
    /// are some 10⁵ points), so it is made before the path reaches the control loop.
    pub fn samples(&self, step: f64) -> Vec<Vector3<f64>> {
        match self {
            Path::Circle { centre, radius, .. } => {
                let n = ((std::f64::consts::TAU * radius / step).ceil() as usize).max(36);
                (0..n)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / n as f64;
                        centre + *radius * Vector3::new(a.cos(), a.sin(), 0.0)
                    })
                    .collect()
            }
            Path::Waypoints { points, .. } => points
                .windows(2)
                .flat_map(|w| line(w[0], w[1], step))
                .chain(points.first().copied())
                .collect(),
        }
    }

    /// Points on the straight approach from `from` to the path's start, spaced at most `step`
    /// apart: what is left to check when the path starts. Allocates nothing (it runs in the loop).
    pub fn approach_samples(
        &self,
        from: &Vector3<f64>,
        step: f64,
    ) -> impl Iterator<Item = Vector3<f64>> + use<> {
        let from = *from;
        self.start()
            .into_iter()
            .flat_map(move |start| line(from, start, step))
    }
}

/// Points from `a` to `b`, both ends included, spaced at most `step` apart.
fn line(a: Vector3<f64>, b: Vector3<f64>, step: f64) -> impl Iterator<Item = Vector3<f64>> {
    let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
    (0..=n).map(move |k| a.lerp(&b, k as f64 / n as f64))
}

/// Where a trajectory is.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Moving to the start.
    Approach,
    /// Following the path: time along it, or the waypoint being approached.
    Run { t: f64, waypoint: usize },
    /// Finished; the setpoint rests at the end.
    Done,
}

/// A path being followed.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    path: Path,
    phase: Phase,
    elapsed: f64,
    /// For waypoints: the length of the whole motion from where the setpoint set off (the
    /// approach included), m, measured at the first step; and how much of it is behind.
    length: Option<f64>,
    travelled: f64,
}

impl Trajectory {
    /// Starts following `path`.
    pub fn new(path: Path) -> Self {
        Self {
            path,
            phase: Phase::Approach,
            elapsed: 0.0,
            length: None,
            travelled: 0.0,
        }
    }

    /// How far along it is, 0 to 1: for waypoints the share of the whole motion's length behind
    /// the setpoint (the approach included, so a line, which is all approach, counts too), for a
    /// circle of so many revolutions the share of its time on the path. `None` for a circle
    /// that goes on until stopped.
    pub fn progress(&self) -> Option<f64> {
        if self.done() {
            return Some(1.0);
        }
        match (&self.path, self.phase) {
            (Path::Waypoints { .. }, _) => Some(match self.length {
                Some(length) if length > 0.0 => (self.travelled / length).clamp(0.0, 1.0),
                _ => 0.0,
            }),
            (
                Path::Circle {
                    revolutions: None, ..
                },
                _,
            ) => None,
            (Path::Circle { .. }, Phase::Approach | Phase::Done) => Some(0.0),
            (
                Path::Circle {
                    period,
                    revolutions: Some(r),
                    ..
                },
                Phase::Run { t, .. },
            ) => {
                // As `step` ends it: whole revolutions plus half the start ramp.
                let total = r * period + 0.025 * period;
                Some(if total > 0.0 {
                    (t / total).clamp(0.0, 1.0)
                } else {
                    1.0
                })
            }
        }
    }

    /// The path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its kind.
    pub fn kind(&self) -> TrajectoryKind {
        match self.path {
            Path::Circle { .. } => TrajectoryKind::Circle,
            Path::Waypoints { .. } => TrajectoryKind::Waypoints,
        }
    }

    /// Seconds since it started.
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// True once the end is reached.
    pub fn done(&self) -> bool {
        self.phase == Phase::Done
    }

    /// Seconds spent on the path itself (after the approach), for a circle.
    pub fn time_on_path(&self) -> Option<f64> {
        match self.phase {
            Phase::Run { t, .. } => Some(t),
            _ => None,
        }
    }

    /// One step; returns the setpoint.
    pub fn step(&mut self, shaper: &mut Shaper, dt: f64) -> Vector3<f64> {
        let before = shaper.position();
        if self.length.is_none()
            && let Path::Waypoints { points, .. } = &self.path
        {
            let mut from = before;
            let mut length = 0.0;
            for p in points {
                length += (p - from).norm();
                from = *p;
            }
            self.length = Some(length);
        }
        let p = self.advance(shaper, dt);
        self.travelled += (p - before).norm();
        p
    }

    fn advance(&mut self, shaper: &mut Shaper, dt: f64) -> Vector3<f64> {
        self.elapsed += dt;
        match (&self.path, self.phase) {
            (_, Phase::Done) => shaper.position(),
            (path, Phase::Approach) => {
                let start = path.start().unwrap_or_else(|| shaper.position());
                let p = shaper.toward(&start, shaper.max_speed(), dt);
                if p == start {
                    self.phase = Phase::Run {
                        t: 0.0,
                        waypoint: 1,
                    };
                }
                p
            }
            (
                Path::Circle {
                    centre,
                    radius,
                    period,
                    revolutions,
                },
                Phase::Run { t, .. },
            ) => {
                let t = t + dt;
                let ramp = 0.05 * period;
                // The ramp costs half its length in phase; finish after whole revolutions.
                if revolutions.is_some_and(|r| t >= r * period + ramp / 2.0) {
                    self.phase = Phase::Done;
                    let end = centre + Vector3::x() * *radius;
                    shaper.hold_at(end);
                    return end;
                }
                self.phase = Phase::Run { t, waypoint: 0 };
                let p = Path::circle_point(centre, *radius, *period, ramp, t);
                shaper.hold_at(p);
                p
            }
            (Path::Waypoints { points, speed }, Phase::Run { t, waypoint }) => {
                let Some(goal) = points.get(waypoint).or(points.last()).copied() else {
                    self.phase = Phase::Done;
                    return shaper.position();
                };
                let p = shaper.toward(&goal, *speed, dt);
                if p == goal {
                    self.phase = if waypoint + 1 >= points.len() {
                        Phase::Done
                    } else {
                        Phase::Run {
                            t,
                            waypoint: waypoint + 1,
                        }
                    };
                } else {
                    self.phase = Phase::Run {
                        t: t + dt,
                        waypoint,
                    };
                }
                p
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_circle_approaches_then_keeps_its_radius() {
        let centre = Vector3::new(0.0, 0.0, 0.16);
        let mut shaper = Shaper::new(0.02, 0.2, centre);
        let mut t = Trajectory::new(Path::Circle {
            centre,
            radius: 0.004,
            period: 4.0,
            revolutions: Some(1.0),
        });
        let mut on_path = 0;
        for _ in 0..10_000 {
            let p = t.step(&mut shaper, 1e-3);
            if t.time_on_path().is_some() {
                on_path += 1;
                assert!(((p - centre).norm() - 0.004).abs() < 1e-12);
            }
            if t.done() {
                break;
            }
        }
        assert!(t.done());
        assert_eq!(t.progress(), Some(1.0));
        assert!(
            (on_path as f64 * 1e-3 - 4.1).abs() < 0.01,
            "one revolution plus half the ramp: {on_path} ms"
        );
    }

    #[test]
    fn waypoints_are_visited_in_order() {
        let mut shaper = Shaper::new(0.02, 0.2, Vector3::zeros());
        let points = vec![
            Vector3::new(0.002, 0.0, 0.0),
            Vector3::new(0.002, 0.002, 0.0),
        ];
        let mut t = Trajectory::new(Path::Waypoints {
            points: points.clone(),
            speed: 0.01,
        });
        let mut visited_first = false;
        assert_eq!(t.progress(), Some(0.0));
        let mut last = 0.0;
        for _ in 0..5000 {
            let p = t.step(&mut shaper, 1e-3);
            let progress = t.progress().expect("waypoints have an end");
            assert!(
                progress >= last,
                "progress only grows: {progress} after {last}"
            );
            last = progress;
            if (p - points[0]).norm() < 1e-12 {
                // 2 mm of the 4 mm behind.
                assert!((progress - 0.5).abs() < 1e-9, "{progress}");
            }
            visited_first |= (p - points[0]).norm() < 1e-12;
            if t.done() {
                break;
            }
        }
        assert!(visited_first && t.done());
        assert_eq!(t.progress(), Some(1.0));
        assert_eq!(shaper.position(), points[1]);
    }
}
