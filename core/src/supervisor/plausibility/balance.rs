//! The static-balance checks (VCA paper eqs. 4-10: τ_eq = τ_l + τ_s + τ_m, i = τ_eq / M, the
//! spring's torque τ_s = (r × k Δx f₁)·k̂ from its deflection by eqs. 5-7): what a broken spring
//! looks like from the sensors alone, with the targets held still.
//!
//! - **Check 7, held**: where the PID holds the joint (the current limit off, or a spring whose
//!   share the PID can shed within the limit's margin), the joint's current settles without its
//!   spring's share: one joint off the model by about that share, the others agreeing with it.
//! - **Check 7b, pinned**: with the current limit on, a joint whose spring carried more than the
//!   limit's margin cannot shed it. Its PID backs the current off the model's value until the limit
//!   pauses it at the band's edge, i − i_eq = −margin (the paper's current limit, §3.1), where the
//!   coil still gives M (i_eq − margin) against a load of only M (i_eq − i_spring): the joint yields
//!   towards the stop the lost spring pulled it away from, and the limit's band, which follows the
//!   model's i_eq (and so the spring's k·Δx) as the angle grows, keeps it yielding until the stop
//!   takes the difference. There it rests, pinned: on that stop, far from a target its PID would
//!   drive it to were it not paused, its current held below the model's by about the margin, the
//!   other joints holding their targets at the current they held them with before (the model's
//!   own error at the pose, learnt over the hold). The stop's reaction is unknown, so
//!   this is all the sensors show, and it is also what a hand pushing that joint alone onto that
//!   stop shows (docs/FAULTS.md, "What `spring_broken` cannot be told from").

use super::{Finding, Inputs, Robot, Thresholds};
use crate::supervisor::FaultKind;

/// The balance checks' memory.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct Balance {
    /// The static model's mismatch i − i_eq per joint, through a first-order mean of
    /// `spring_window`, A.
    mismatch: [f64; 3],
    /// The springs' share of i_eq, through the same mean, A.
    spring: [f64; 3],
    /// Since when check 7's signature has held, s.
    held_since: [Option<f64>; 3],
    /// Since when check 7b's has, s.
    pinned_since: [Option<f64>; 3],
    /// The mismatch's mean over this hold while no joint was paused or on a stop, A: the static
    /// model's own error at this pose (R, K_T, the springs as built), what check 7b's other joints
    /// keep when one spring breaks. `None` until learnt in this hold.
    rest: Option<[f64; 3]>,
}

impl Balance {
    /// Forgets the means and the runs.
    pub fn restart(&mut self) {
        *self = Self::default();
    }

    /// Takes this cycle's measurement into the means, `held` where every target stands still.
    pub fn observe(
        &mut self,
        inputs: &Inputs<'_>,
        held: bool,
        robot: &Robot,
        th: &Thresholds,
        dt: f64,
    ) {
        let beta = dt / (dt + th.spring_window);
        for i in 0..3 {
            let mismatch = inputs.measurement.current[i] - inputs.expected[i];
            self.mismatch[i] += beta * (mismatch - self.mismatch[i]);
            self.spring[i] += beta * (inputs.spring_current[i] - self.spring[i]);
        }
        // The model's own error is learnt where nothing but the model loads the joints: held,
        // none paused by the limit (a torque beyond the margin) nor on a stop (whose reaction is
        // unknown). A new hold (the pose changed) learns afresh.
        let off_stops =
            (0..3).all(|i| robot.off_stops(inputs.measurement.theta[i], th.stop_counts));
        if !held {
            self.rest = None;
        } else if off_stops && !inputs.paused.contains(&true) {
            let gamma = dt / (dt + th.rest_window);
            let rest = self.rest.get_or_insert(self.mismatch);
            for i in 0..3 {
                rest[i] += gamma * (self.mismatch[i] - rest[i]);
            }
        }
    }

    /// One cycle at time `t`, s, of joint `i` (the means taken in), `held` where every target has
    /// stood still: a finding once either signature has lasted `spring_time`.
    pub fn judge(
        &mut self,
        i: usize,
        inputs: &Inputs<'_>,
        held: bool,
        robot: &Robot,
        th: &Thresholds,
        t: f64,
    ) -> Option<Finding> {
        let (mismatch, spring) = (self.mismatch, self.spring);
        let others_agree = (0..3)
            .filter(|&k| k != i)
            .all(|k| mismatch[k].abs() < 0.5 * mismatch[i].abs());
        // Check 7: what losing the spring would change where the PID holds the joint: its share
        // of the current, gone.
        let s = spring[i];
        let like_no_spring = s.abs() > th.spring_amps && (mismatch[i] + s).abs() < 0.5 * s.abs();
        track(
            &mut self.held_since[i],
            held && like_no_spring && others_agree,
            t,
        );
        // Check 7b: pinned on the stop the lost spring's torque points at (the spring pulls the
        // link against the coil: losing it moves the joint the way i_spring lifts it).
        let pinned = inputs.limit_margin.is_some_and(|margin| {
            let dir = s.signum();
            let stop = if dir > 0.0 {
                robot.range[1]
            } else {
                robot.range[0]
            };
            let on_stop = (stop - inputs.measurement.theta[i]) * dir * robot.cpr < th.stop_counts;
            let target_off = (stop - inputs.theta_target[i]) * dir * robot.cpr >= th.pinned_counts;
            // More than the margin to shed: a smaller share is shed by the PID and check 7 sees
            // it. The current held below the model by about the margin, the side the lost spring
            // takes it: the limit pauses the PID there.
            s.abs() > margin.max(th.spring_amps)
                && on_stop
                && target_off
                && mismatch[i] * dir < -0.5 * margin
        });
        // The other joints' PIDs hold them: unpaused, at their targets, their currents within the
        // limit's band about the model, and off what this hold learnt of the model's error by
        // less than half joint i's mismatch (check 7's rule, taken from the model's own error:
        // joint i's mismatch is the margin's, which the others' model error alone reaches: 0.21 A
        // at 1.0 A on joint 0 of the robot at its parts' tolerance limits, against 0.5 × 0.31 A).
        // So the stop's reaction is along joint i alone.
        let rest = self.rest.unwrap_or([0.0; 3]);
        let others_hold = inputs.limit_margin.is_some_and(|margin| {
            (0..3).filter(|&k| k != i).all(|k| {
                let lag = (inputs.theta_target[k] - inputs.measurement.theta[k]) * robot.cpr;
                !inputs.paused[k]
                    && lag.abs() < th.pinned_counts
                    && mismatch[k].abs() < margin
                    && (mismatch[k] - rest[k]).abs() < 0.5 * mismatch[i].abs()
            })
        });
        track(&mut self.pinned_since[i], held && pinned && others_hold, t);
        let lasted = |since: Option<f64>| since.is_some_and(|since| t - since >= th.spring_time);
        if lasted(self.held_since[i]) {
            Some(Finding {
                kind: FaultKind::PlausibilitySpring,
                joint: i,
                message: format!(
                    "held still, joint {i} is {:+.2} A off the static model on average, about \
                     its spring's share ({s:.2} A), while the other joints agree with it: the \
                     spring is broken (or a hand pushes along that joint alone)",
                    mismatch[i]
                ),
            })
        } else if lasted(self.pinned_since[i]) {
            Some(Finding {
                kind: FaultKind::PlausibilitySpring,
                joint: i,
                message: format!(
                    "joint {i} rests on its end stop {:.0} counts from its target, its current \
                     held {:+.2} A off the static model by the current limit, its spring's share \
                     {s:.2} A, while the other joints hold their targets at the current they held \
                     them with: the spring is broken (or a hand pushes that joint alone onto its \
                     stop)",
                    ((inputs.theta_target[i] - inputs.measurement.theta[i]) * robot.cpr).abs(),
                    mismatch[i]
                ),
            })
        } else {
            None
        }
    }
}

/// Starts a run where `now` holds, ends it where it does not.
fn track(since: &mut Option<f64>, now: bool, t: f64) {
    if now {
        since.get_or_insert(t);
    } else {
        *since = None;
    }
}
