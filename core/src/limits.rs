//! The ranges every number a client may send must lie in, defined once: the supervisor checks
//! commands against them, the app gives its fields these ranges, and the errors quote them.
//!
//! These are the fixed envelopes. Where the robot narrows a range further (the workspace, the
//! robot's speed limit, the wall's passivity bound, the platform's height range), the supervisor
//! checks that as it applies the command, and the narrower range is what its error quotes.

use std::ops::RangeInclusive;

/// An allowed closed range with its unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Smallest allowed.
    pub min: f64,
    /// Largest allowed.
    pub max: f64,
    /// SI unit of both (empty for a count or an index).
    pub unit: &'static str,
}

impl Limit {
    /// `min..=max` in `unit`.
    pub const fn new(min: f64, max: f64, unit: &'static str) -> Self {
        Self { min, max, unit }
    }

    /// The range.
    pub fn range(&self) -> RangeInclusive<f64> {
        self.min..=self.max
    }

    /// The range in another unit: both ends times `factor` (1e3 for mm from m).
    pub fn scaled(&self, factor: f64) -> RangeInclusive<f64> {
        self.min * factor..=self.max * factor
    }

    /// True for a finite value inside the range.
    pub fn contains(&self, value: f64) -> bool {
        value.is_finite() && self.range().contains(&value)
    }

    /// The same range with its top lowered to `max` where that is lower (the robot's own bound).
    pub fn at_most(self, max: f64) -> Self {
        Self {
            max: self.max.min(max),
            ..self
        }
    }

    /// A field named `name` with `value`, to be checked against this range.
    pub const fn field(self, name: &'static str, value: f64) -> Field {
        Field {
            name,
            value,
            limit: self,
        }
    }
}

/// One number of a request: its name on the wire, its value and the range it must lie in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// The field's name, as the wire spells it.
    pub name: &'static str,
    /// Its value.
    pub value: f64,
    /// Where it must lie.
    pub limit: Limit,
}

/// Any position a request names (targets, path points, a circle's centre, the wall's height), per
/// axis, m. No delta of this family reaches a metre from its base; more is a typo in units.
pub const POSITION: Limit = Limit::new(-1.0, 1.0, "m");
/// A jog's displacement per axis, m. Larger jogs would only be clamped to the workspace's edge.
pub const DISPLACEMENT: Limit = Limit::new(-1.0, 1.0, "m");
/// A continuous jog's velocity per axis, m/s (its magnitude is held to the robot's speed limit).
pub const VELOCITY: Limit = Limit::new(-1.0, 1.0, "m/s");
/// Largest push accepted, N. The actuators can hold a few newtons at the platform (the stall torque
/// through J⁻ᵀ); 50 N is a person leaning on the robot, and more is a typo, not a test.
pub const MAX_PUSH_FORCE: f64 = 50.0;
/// A push per axis, N (its magnitude is held to [`MAX_PUSH_FORCE`] too).
pub const PUSH_FORCE: Limit = Limit::new(-MAX_PUSH_FORCE, MAX_PUSH_FORCE, "N");

/// Admittance mode's virtual mass, kg.
pub const ADMITTANCE_MASS: Limit = Limit::new(0.05, 20.0, "kg");
/// Admittance mode's virtual damping, N·s/m: at 5 a 2 N push runs away at 0.4 m/s, at 5000 it
/// barely moves.
pub const ADMITTANCE_DAMPING: Limit = Limit::new(5.0, 5000.0, "N·s/m");
/// A rendered spring (impedance mode's, the wall's), N/m; the passivity bound of the robot and the
/// loop rate narrows it (see docs/CONTROL.md).
pub const VIRTUAL_STIFFNESS: Limit = Limit::new(0.0, 50_000.0, "N/m");
/// A rendered damper (impedance mode's, the wall's), N·s/m; at most 0.9 of the device's own damping
/// in practice.
pub const VIRTUAL_DAMPING: Limit = Limit::new(0.0, 100.0, "N·s/m");
/// The wall's inertia felt in contact, kg.
pub const WALL_INERTIA: Limit = Limit::new(0.0, 2.0, "kg");

/// The current limit's margin, A.
pub const COMPLIANCE_MARGIN: Limit = Limit::new(0.05, 3.0, "A");
/// A joint index, 0-2.
pub const JOINT: Limit = Limit::new(0.0, 2.0, "");
/// Proportional gain, PWM/count (the board's kp_q8 holds up to 255.99).
pub const KP: Limit = Limit::new(0.0, 100.0, "PWM/count");
/// Integral gain, PWM/(count·s): at the 1 kHz loop, what the board's per-tick ki_q16 holds
/// (ki·T < 1). The joint loops run in the board's integers (SERIAL.md section 9).
pub const KI: Limit = Limit::new(0.0, 999.0, "PWM/(count·s)");
/// Derivative gain, PWM·s/count: at the 1 kHz loop, what the board's per-tick kd_q8 holds
/// (kd/T < 256).
pub const KD: Limit = Limit::new(0.0, 0.25, "PWM·s/count");
/// Eq. 12's dead band, counts.
pub const DEAD_BAND: Limit = Limit::new(0.0, 50.0, "counts");

/// A circle's radius, m.
pub const CIRCLE_RADIUS: Limit = Limit::new(1e-4, 0.02, "m");
/// A circle's period, s.
pub const CIRCLE_PERIOD: Limit = Limit::new(0.5, 120.0, "s");
/// A circle's revolutions.
pub const CIRCLE_REVOLUTIONS: Limit = Limit::new(0.01, 10_000.0, "");
/// A path's cruise speed, m/s (held to the robot's speed limit too).
pub const PATH_SPEED: Limit = Limit::new(1e-4, 1.0, "m/s");
/// How many waypoints one trajectory may have.
pub const WAYPOINTS: Limit = Limit::new(1.0, 1000.0, "points");

/// A replay's playback speed (1 is real time).
pub const REPLAY_SPEED: Limit = Limit::new(0.05, 20.0, "");
/// A position to seek a replay to, s from its start (a seek past the end goes to the end).
pub const REPLAY_POSITION: Limit = Limit::new(0.0, 1e9, "s");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_contain_finite_values_only() {
        assert!(ADMITTANCE_MASS.contains(0.5));
        assert!(!ADMITTANCE_MASS.contains(f64::NAN));
        assert!(!POSITION.contains(f64::INFINITY));
        assert!(!POSITION.contains(1e308));
        assert_eq!(CIRCLE_RADIUS.scaled(1e3), 0.1..=20.0);
        assert_eq!(PATH_SPEED.at_most(0.02).max, 0.02);
        assert_eq!(PATH_SPEED.at_most(5.0).max, 1.0);
    }
}
