//! Compliance at a glance, beside the joints' badges: how often the current limit took hold
//! since the link came up (limit events: a joint going from not limiting to limiting) and what
//! share of the time any joint was limiting. "Limiting" is what the badge shows amber
//! ([`crate::status::joint_look`]): status `limiting`, or the PID paused.

use delta_core::protocol::State;

use crate::status::joint_look;

/// A gap between frames longer than this (s of robot time: a stalled link, a replay seek) is
/// not counted as time at all.
const MAX_GAP_S: f64 = 1.0;

/// Limit events and time limiting, since the link came up.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LimitTally {
    /// Each joint's limiting in the last state, and that state's robot time, s.
    last: Option<([bool; 3], f64)>,
    /// Limit events per joint.
    events: [u64; 3],
    /// Robot time with some joint limiting, and in all, s.
    limiting_s: f64,
    total_s: f64,
}

impl LimitTally {
    /// Takes in the next state.
    pub fn observe(&mut self, state: &State) {
        let limiting: [bool; 3] = std::array::from_fn(|j| joint_look(&state.joints[j]).limiting);
        if let Some((before, t)) = self.last {
            for ((events, now), was) in self.events.iter_mut().zip(limiting).zip(before) {
                *events += u64::from(now && !was);
            }
            let dt = state.t - t;
            if dt > 0.0 && dt <= MAX_GAP_S {
                self.total_s += dt;
                if before.iter().any(|l| *l) {
                    self.limiting_s += dt;
                }
            }
        } else {
            // A joint limiting in the first state seen is an event too.
            for (events, now) in self.events.iter_mut().zip(limiting) {
                *events += u64::from(now);
            }
        }
        self.last = Some((limiting, state.t));
    }

    /// Limit events per joint.
    pub fn events(&self) -> [u64; 3] {
        self.events
    }

    /// Share of the time some joint was limiting, 0 to 1; none before any time has passed.
    pub fn share(&self) -> Option<f64> {
        (self.total_s > 0.0).then(|| self.limiting_s / self.total_s)
    }

    /// "limit events 3 (0, 3, 0), limiting 12.5% of 40 s".
    pub fn summary(&self) -> String {
        let [a, b, c] = self.events;
        let share = self.share().map_or_else(String::new, |s| {
            format!(", limiting {:.1}% of {:.0} s", s * 1e2, self.total_s)
        });
        format!("limit events {} ({a}, {b}, {c}){share}", a + b + c)
    }
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::JointStatus;

    use super::*;

    fn at(t: f64, status: [JointStatus; 3]) -> State {
        let mut state = State::from(delta_core::protocol::Snapshot {
            t,
            ..Default::default()
        });
        for (joint, s) in state.joints.iter_mut().zip(status) {
            joint.status = s;
        }
        state
    }

    #[test]
    fn rising_edges_count_and_time_limiting_is_a_share() {
        use JointStatus::{Limiting as L, Tracking as T};
        let mut tally = LimitTally::default();
        assert_eq!(tally.share(), None);
        for (t, status) in [
            (0.0, [T, T, T]),
            (1.0, [T, L, T]),
            (2.0, [T, L, T]),
            (3.0, [T, T, T]),
            (4.0, [L, L, T]),
        ] {
            tally.observe(&at(t, status));
        }
        assert_eq!(tally.events(), [1, 2, 0]);
        assert_eq!(tally.share(), Some(0.5), "limiting from t = 1 to 3 of 4 s");
        // A gap is not time.
        tally.observe(&at(60.0, [T, T, T]));
        assert_eq!(tally.share(), Some(0.5));
        assert_eq!(
            tally.summary(),
            "limit events 3 (1, 2, 0), limiting 50.0% of 4 s"
        );
    }
}
