//! The encoder checks (docs/FAULTS.md, checks 1, 2 and 2b): does a count move as a joint can, and
//! where its PID drives the joint? From the counts, the targets and the current limit's pause
//! flags alone.
//!
//! - **Encoder step** (check 1, impossible motion): a count's change from one cycle to the next may
//!   differ from the previous change by no more than the acceleration the driver's current clamp
//!   can give the lightest joint allows over the two half-cycles between them, plus margin
//!   ([`jump_bound`]).
//! - **Frozen while driven** (check 2): a joint that was counting stands still for three times the
//!   interval between its last two counts while its target runs on ahead of it the way it was
//!   going, off its end stops and unpaused.
//! - **Left behind** (check 2b): a count still for [`Thresholds::lag_time`] while its unpaused PID
//!   drives the joint towards a target that has left it: the encoder frozen at a turning point,
//!   where the joint was not moving before and check 2 cannot see it.

use super::{Finding, Inputs, Robot, Thresholds};
use crate::supervisor::FaultKind;

/// The largest plausible change of a count's per-cycle change, counts, from a cycle of `before`
/// seconds to one of `dt` (a late cycle, after an overrun, is longer): what the acceleration
/// `accel_counts` moves a count over the two half-cycles between their midpoints, rounded up,
/// at least 4, plus 8 counts for end-stop impacts.
pub(super) fn jump_bound(accel_counts: f64, dt: f64, before: f64) -> i32 {
    let step = (accel_counts * dt * 0.5 * (dt + before)).ceil();
    if step.is_finite() {
        (step.min(1e4) as i32).max(4) + 8
    } else {
        10_000
    }
}

/// One joint's encoder history.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(super) struct Encoder {
    /// The count last cycle; `None` before the first (or after a restart).
    count: Option<i32>,
    /// Its change over the last cycle, counts.
    step: i32,
    /// The length of the cycle that `step` was counted over, s.
    step_dt: f64,
    /// The target when the count last changed, rad.
    target_at_change: f64,
    /// The target last cycle, rad.
    target: f64,
    /// When the count last changed, s.
    changed_at: f64,
    /// The time between its last two changes, s: how fast it was moving.
    interval: f64,
    /// The sign of its last change.
    direction: i32,
}

/// What one cycle's count did, as [`Encoder::judge`] weighs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Step {
    /// The count's change over this cycle.
    step: i32,
    /// Its change over the cycle before.
    before: i32,
    /// How far `step` is from what the last one's rate carries over this cycle, counts.
    jerk: f64,
    /// The most `jerk` may be over these two cycles' lengths (check 1), counts.
    jump_counts: i32,
    /// When it was taken in, s.
    t: f64,
    /// This cycle's length, s.
    dt: f64,
}

impl Encoder {
    /// Whether a count is known and `target` is where it was last cycle (the target held still).
    pub fn holds(&self, target: f64, cpr: f64) -> bool {
        self.count.is_some() && (target - self.target).abs() * cpr < 0.05
    }

    /// The joint's mean rate over a cycle of `dt` seconds ending at `count`, rad/s (zero before a
    /// count is known).
    pub fn rate(&self, count: i32, cpr: f64, dt: f64) -> f64 {
        self.count
            .map_or(0.0, |c| f64::from(count.wrapping_sub(c)) / cpr / dt)
    }

    /// Takes this cycle's `count` in at time `t`, s, over a cycle of `dt`: the step it made, or
    /// `None` where it is the first count known (nothing yet to compare it with).
    pub fn observe(
        &mut self,
        count: i32,
        target: f64,
        paused: bool,
        th: &Thresholds,
        t: f64,
        dt: f64,
    ) -> Option<Step> {
        let Some(previous) = self.count else {
            *self = Self {
                count: Some(count),
                step: 0,
                step_dt: dt,
                target_at_change: target,
                target,
                changed_at: t,
                interval: f64::INFINITY,
                direction: 0,
            };
            return None;
        };
        let step = count.wrapping_sub(previous);
        let before = self.step;
        // The step the last one's rate gives over this cycle's length (a late cycle, after an
        // overrun, counts further at the same speed).
        let carried = f64::from(before) * dt / self.step_dt.max(1e-6);
        let jerk = (f64::from(step) - carried).abs();
        let jump_counts = jump_bound(th.accel_counts, dt, self.step_dt);
        self.step = step;
        self.step_dt = dt;
        self.count = Some(count);
        self.target = target;
        if step != 0 {
            // Only a count going on the way it went is motion: one that comes back flickers on
            // a count's edge (the test signal's ripple, a joint held against friction).
            self.interval = if step.signum() == self.direction {
                t - self.changed_at
            } else {
                f64::INFINITY
            };
            self.direction = step.signum();
            self.changed_at = t;
        }
        // A paused joint is held (by a hand, say): the target's travel counts from where it let go.
        if step != 0 || paused {
            self.target_at_change = target;
        }
        Some(Step {
            step,
            before,
            jerk,
            jump_counts,
            t,
            dt,
        })
    }

    /// Joint `i`'s encoder checks on the `step` [`Encoder::observe`] just took in (`lag_check`:
    /// check 2b runs): the first that finds the count implausible.
    pub fn judge(
        &self,
        step: &Step,
        i: usize,
        inputs: &Inputs<'_>,
        robot: &Robot,
        th: &Thresholds,
        lag_check: bool,
    ) -> Option<Finding> {
        let Step {
            step,
            before,
            jerk,
            jump_counts,
            t,
            dt,
        } = *step;
        let target = inputs.theta_target[i];
        let angle = inputs.measurement.theta[i];
        // A joint that was moving (a count every few cycles) and now stands still for three
        // times as long: stopped dead, not slowing (a slowing joint's counts come ever later).
        let stopped_dead =
            self.interval <= th.moving_interval && t - self.changed_at >= 3.0 * self.interval;
        let off_stops = robot.off_stops(angle, th.stop_counts);
        let travelled = (target - self.target_at_change) * robot.cpr;
        // Stopped short of a target still running ahead of it, the way it was going (a joint
        // turning round past its target, as an oscillation does, is not).
        let dir = f64::from(self.direction);
        let left_behind = travelled * dir > 0.0 && (target - angle) * dir > 0.0;
        if jerk > f64::from(jump_counts) {
            Some(Finding {
                kind: FaultKind::PlausibilityEncoder,
                joint: i,
                message: format!(
                    "joint {i}'s encoder stepped {step} counts after {before} the cycle \
                     before: no torque the driver can give changes its motion so (more than \
                     {jump_counts} counts in a {:.1} ms cycle)",
                    dt * 1e3
                ),
            })
        } else if step == 0
            && inputs.tracking
            && stopped_dead
            && left_behind
            && off_stops
            && travelled.abs() >= th.stuck_counts
        {
            Some(Finding {
                kind: FaultKind::PlausibilityEncoder,
                joint: i,
                message: format!(
                    "joint {i}'s encoder stands still while its target moved {travelled:.1} \
                     counts: the encoder is stuck (or the joint is held)"
                ),
            })
        } else if step == 0
            && lag_check
            && inputs.tracking
            && !inputs.paused[i]
            && off_stops
            && t - self.changed_at >= th.lag_time
            && travelled.abs() >= 0.5 * th.lag_counts
            && ((target - angle) * robot.cpr).abs() >= th.lag_counts
        {
            Some(Finding {
                kind: FaultKind::PlausibilityEncoder,
                joint: i,
                message: format!(
                    "joint {i}'s encoder has stood still for {:.0} ms while its PID drove it \
                     towards a target now {:.1} counts away: the encoder is stuck",
                    (t - self.changed_at) * 1e3,
                    (target - angle) * robot.cpr
                ),
            })
        } else {
            None
        }
    }
}
