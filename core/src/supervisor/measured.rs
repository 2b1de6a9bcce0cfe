//! What the measured joint angles imply: the pose (forward kinematics), the current the static
//! model expects there (VCA paper eq. 10) and each spring's tension. Worked out only when the angles
//! change: they come from encoder counts, which on the 4 mm circle move a count every few control
//! cycles, so most cycles reuse the last figures, exactly as recomputing them would give.

use super::Supervisor;
use crate::kinematics::Pose;
use crate::kinematics::trig::sin_cos;
use crate::statics::loads::spring_at;

/// The measured pose and what follows from it, for the angles it was worked out at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Measured {
    /// The angles these figures are for, rad (NaN until the first cycle: nothing equals it).
    theta: [f64; 3],
    /// The pose, or `None` where the legs do not assemble.
    pub pose: Option<Pose>,
    /// The static model's current at the pose, A (zero without one).
    pub expected: [f64; 3],
    /// Each spring's tension, N.
    pub spring_force: [f64; 3],
    /// The share of `expected` that holds each spring, A (eqs. 5-7 over M).
    pub spring_current: [f64; 3],
}

impl Measured {
    /// Figures for no angles yet.
    pub const NONE: Self = Self {
        theta: [f64::NAN; 3],
        pose: None,
        expected: [0.0; 3],
        spring_force: [0.0; 3],
        spring_current: [0.0; 3],
    };

    /// Whether these are the figures for `theta`.
    pub fn is_for(&self, theta: &[f64; 3]) -> bool {
        self.theta == *theta
    }
}

impl Supervisor {
    /// The figures for the last measurement's angles, worked out if they changed.
    pub(super) fn refresh_measured(&mut self) {
        let theta = self.last.theta;
        if self.measured.is_for(&theta) {
            return;
        }
        let pose = self.kinematics.assemble(&theta).ok();
        let statics = pose.as_ref().and_then(|p| self.statics.at_pose(p).ok());
        let expected = statics.map_or([0.0; 3], |s| s.map(|j| j.current));
        let spring_current = statics.map_or([0.0; 3], |s| {
            [0, 1, 2].map(|i| s[i].spring / self.robot.torque_constant(i))
        });
        self.measured = Measured {
            theta,
            pose,
            expected,
            spring_force: self.spring_forces(&theta),
            spring_current,
        };
    }

    /// Each spring's tension at angles `theta` as the model knows the springs, N.
    pub(super) fn spring_forces(&self, theta: &[f64; 3]) -> [f64; 3] {
        let force = |i: usize| {
            let (sin, cos) = sin_cos(theta[i]);
            spring_at(&self.robot, i, sin, cos).force
        };
        [force(0), force(1), force(2)]
    }
}
