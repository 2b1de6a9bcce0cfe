//! The setpoint shaper: moves a point towards a goal, or at a commanded velocity, never faster than
//! the speed limit nor accelerating harder than the acceleration limit. A 1 mm jog becomes a smooth
//! 1 mm move instead of a step the PID would have to swallow.

use nalgebra::Vector3;

/// Closer than this to its goal, at a crawl, the setpoint snaps onto it, m.
const ARRIVED: f64 = 1e-7;

/// A point with bounded velocity and acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaper {
    max_speed: f64,
    max_acceleration: f64,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

impl Shaper {
    /// At rest at `position`.
    pub fn new(max_speed: f64, max_acceleration: f64, position: Vector3<f64>) -> Self {
        Self {
            max_speed,
            max_acceleration,
            position,
            velocity: Vector3::zeros(),
        }
    }

    /// The setpoint, m.
    pub fn position(&self) -> Vector3<f64> {
        self.position
    }

    /// Its velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    /// The speed limit, m/s.
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }

    /// Stops dead at `position`.
    pub fn hold_at(&mut self, position: Vector3<f64>) {
        self.position = position;
        self.velocity = Vector3::zeros();
    }

    /// Changes velocity towards `desired` by at most the acceleration limit times `dt`.
    fn accelerate(&mut self, desired: Vector3<f64>, dt: f64) {
        let change = desired - self.velocity;
        let most = self.max_acceleration * dt;
        self.velocity += if change.norm() > most {
            change.normalize() * most
        } else {
            change
        };
    }

    /// One step towards `goal` at no more than `speed` (and the limit): the fastest approach that can
    /// still stop on the goal. Returns the new setpoint.
    pub fn toward(&mut self, goal: &Vector3<f64>, speed: f64, dt: f64) -> Vector3<f64> {
        if !(dt.is_finite() && dt > 0.0) {
            return self.position;
        }
        let offset = goal - self.position;
        let distance = offset.norm();
        if distance < ARRIVED && self.velocity.norm() * dt < ARRIVED {
            self.hold_at(*goal);
            return self.position;
        }
        let cruise = speed.min(self.max_speed);
        let stopping = (2.0 * self.max_acceleration * distance).sqrt();
        let desired = if distance > 0.0 {
            offset / distance * cruise.min(stopping)
        } else {
            Vector3::zeros()
        };
        self.accelerate(desired, dt);
        let step = self.velocity * dt;
        if step.norm() >= distance || step.dot(&offset) < 0.0 && distance < self.max_speed * dt {
            // This step would reach or pass the goal: arrive.
            self.hold_at(*goal);
        } else {
            self.position += step;
        }
        self.position
    }

    /// One step of a quick stop: decelerate at `factor` times the acceleration limit (a deadman
    /// that ran out should stop the robot promptly, not gracefully).
    pub fn brake(&mut self, factor: f64, dt: f64) -> Vector3<f64> {
        if !(dt.is_finite() && dt > 0.0) {
            return self.position;
        }
        let speed = self.velocity.norm();
        let most = factor * self.max_acceleration * dt;
        self.velocity = if speed > most {
            self.velocity * (1.0 - most / speed)
        } else {
            Vector3::zeros()
        };
        self.position += self.velocity * dt;
        self.position
    }

    /// One step at `velocity` (clipped to the speed limit), reached within the acceleration limit.
    pub fn at_velocity(&mut self, velocity: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        if !(dt.is_finite() && dt > 0.0) {
            return self.position;
        }
        let speed = velocity.norm();
        let desired = if speed > self.max_speed {
            velocity * (self.max_speed / speed)
        } else {
            *velocity
        };
        self.accelerate(desired, dt);
        self.position += self.velocity * dt;
        self.position
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_respects_both_limits_and_arrives_exactly() {
        let mut s = Shaper::new(0.02, 0.2, Vector3::zeros());
        let goal = Vector3::new(0.001, 0.0, 0.0);
        let (mut last_v, mut steps) = (Vector3::zeros(), 0);
        while s.position() != goal {
            s.toward(&goal, 1.0, 1e-3);
            assert!(s.velocity().norm() <= 0.02 + 1e-12);
            assert!(
                (s.velocity() - last_v).norm() <= 0.2e-3 + 1e-12
                    || s.velocity() == Vector3::zeros()
            );
            last_v = s.velocity();
            steps += 1;
            assert!(steps < 1000, "never arrived");
        }
        // 1 mm with 0.2 m/s²: about 2·√(1 mm / 0.2 m/s²) = 141 ms.
        assert!((130..200).contains(&steps), "{steps} ms");
        assert_eq!(s.velocity(), Vector3::zeros());
    }

    #[test]
    fn velocity_mode_ramps_up_and_down() {
        let mut s = Shaper::new(0.02, 0.2, Vector3::zeros());
        for _ in 0..200 {
            s.at_velocity(&Vector3::new(0.0, 1.0, 0.0), 1e-3);
        }
        assert!(
            (s.velocity().y - 0.02).abs() < 1e-12,
            "clipped to the limit"
        );
        let mut stopped_after = 0;
        while s.velocity().norm() > 0.0 {
            s.at_velocity(&Vector3::zeros(), 1e-3);
            stopped_after += 1;
        }
        assert!(
            (100..=101).contains(&stopped_after),
            "0.02 m/s at 0.2 m/s² takes 100 ms, not {stopped_after}"
        );
    }
}
