//! Why a kinematic query has no answer.

use std::fmt;

/// Which kind of singularity a pose is close to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Singularity {
    /// A leg fully stretched or folded: the lower link lies along the upper link's line, so the
    /// actuator loses authority over the platform (the edge of the workspace).
    Serial,
    /// The three lower links nearly coplanar: the platform gains a free motion the actuators
    /// cannot resist.
    Parallel,
}

impl fmt::Display for Singularity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Singularity::Serial => "serial (a leg stretched or folded)",
            Singularity::Parallel => "parallel (the lower links coplanar)",
        })
    }
}

/// A position or a set of joint angles that the delta cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// An input was NaN or infinite.
    #[error("{what} must be finite")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// No assembly of the leg (or of the three legs) reaches the point.
    #[error("{reason}")]
    Unreachable {
        /// The leg that cannot reach, if one leg is to blame.
        leg: Option<usize>,
        /// What does not meet.
        reason: String,
    },
    /// The leg reaches the point only with θ1 outside the actuator's stroke.
    #[error(
        "leg {leg} would need θ1 = {:.3}° ({theta:.5} rad), outside its range [{:.3}°, {:.3}°]",
        theta.to_degrees(), min.to_degrees(), max.to_degrees()
    )]
    OutsideJointRange {
        /// Leg index, 0..3.
        leg: usize,
        /// The angle it would need, rad.
        theta: f64,
        /// Lower end of the stroke, rad.
        min: f64,
        /// Upper end of the stroke, rad.
        max: f64,
    },
    /// The pose exists but is too close to a singularity to control.
    #[error(
        "too close to a {kind} singularity (measure {measure:.2e}, needs at least {limit:.0e})"
    )]
    NearSingular {
        /// Which singularity.
        kind: Singularity,
        /// The leg at fault for a serial singularity.
        leg: Option<usize>,
        /// The dimensionless distance to it (1 is far, 0 is on it).
        measure: f64,
        /// The smallest accepted measure.
        limit: f64,
    },
}
