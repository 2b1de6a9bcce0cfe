//! The last few seconds of coil currents, for the live plots: what each joint drew, what the
//! static model expected, and the band the current limit allowed, sample by sample.
//!
//! Bounded twice: by time ([`WINDOW_S`], trimmed as states arrive) and by count
//! ([`MAX_SAMPLES`], should a server stream far faster than its 60 Hz). States arrive in order of
//! their control-loop time `t`; one from an earlier time means the server restarted, and the
//! history starts again rather than drawing a line back in time.

use std::collections::VecDeque;

use delta_core::protocol::State;

use crate::status::joint_look;

/// How much history is kept and plotted, s.
pub const WINDOW_S: f64 = 10.0;
/// The most samples kept: 10 s at 400 Hz.
pub const MAX_SAMPLES: usize = 4000;

/// One joint at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// Measured current, A.
    pub current: f64,
    /// The static model's current for the measured pose, A.
    pub expected: f64,
    /// The current limit held the joint.
    pub limiting: bool,
}

/// All three joints at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Control-loop time, s.
    pub t: f64,
    /// The limit's margin, A, while it was on; none while off.
    pub margin: Option<f64>,
    /// The joints, in leg order.
    pub joints: [JointSample; 3],
}

impl Sample {
    /// The sample of `state`.
    pub fn of(state: &State) -> Self {
        let margin = state.compliance.margin;
        Self {
            t: state.t,
            margin: (state.compliance.enabled && margin.is_finite()).then_some(margin.abs()),
            joints: state.joints.map(|j| JointSample {
                current: j.current,
                expected: j.current_expected,
                limiting: joint_look(&j).limiting,
            }),
        }
    }
}

/// One joint's history as plot series, oldest first, all the same length.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Time, s.
    pub t: Vec<f64>,
    /// Measured current, A.
    pub current: Vec<f64>,
    /// Expected current, A.
    pub expected: Vec<f64>,
    /// The limit band, expected ∓ margin, A; NaN where the limit was off.
    pub low: Vec<f64>,
    /// See `low`.
    pub high: Vec<f64>,
    /// The current limit held the joint.
    pub limiting: Vec<bool>,
}

impl Series {
    /// How many points.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// The recent samples, oldest first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    samples: VecDeque<Sample>,
}

impl History {
    /// Takes in a state. A state with a non-finite time is ignored; one earlier than the last
    /// starts the history again; one at the same time replaces the last.
    pub fn push(&mut self, state: &State) {
        let sample = Sample::of(state);
        if !sample.t.is_finite() {
            return;
        }
        match self.samples.back() {
            Some(last) if sample.t < last.t => self.samples.clear(),
            Some(last) if sample.t == last.t => {
                self.samples.pop_back();
            }
            _ => {}
        }
        self.samples.push_back(sample);
        let oldest = sample.t - WINDOW_S;
        while self.samples.front().is_some_and(|s| s.t < oldest) {
            self.samples.pop_front();
        }
        while self.samples.len() > MAX_SAMPLES {
            self.samples.pop_front();
        }
    }

    /// Forgets everything (the link dropped: what comes next may be another run).
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// How many samples are kept.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when none are.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The time of the newest sample, s.
    pub fn latest_t(&self) -> Option<f64> {
        self.samples.back().map(|s| s.t)
    }

    /// Joint `joint`'s history (0-2) as at most `max_points` points (at least 2 are kept).
    ///
    /// Longer histories are decimated in buckets, each represented by its sample furthest from
    /// the expected current, so a brief excursion to the band edge survives in the plot; a
    /// bucket counts as limiting when any of its samples was. The newest sample is always the
    /// last point. Samples with a non-finite current are left out.
    pub fn series(&self, joint: usize, max_points: usize) -> Series {
        let mut out = Series::default();
        if joint >= 3 {
            return out;
        }
        let usable: Vec<&Sample> = self
            .samples
            .iter()
            .filter(|s| {
                let j = &s.joints[joint];
                j.current.is_finite() && j.expected.is_finite()
            })
            .collect();
        let max_points = max_points.max(2);
        let bucket = usable.len().div_ceil(max_points).max(1);
        let chunks = usable.len().div_ceil(bucket);
        for (i, chunk) in usable.chunks(bucket).enumerate() {
            // The newest sample stands for the last bucket, so the plot ends where the robot is.
            let pick = if i + 1 == chunks {
                chunk.last()
            } else {
                chunk
                    .iter()
                    .max_by(|a, b| deviation(a, joint).total_cmp(&deviation(b, joint)))
            };
            let Some(pick) = pick else {
                continue;
            };
            let j = pick.joints[joint];
            out.t.push(pick.t);
            out.current.push(j.current);
            out.expected.push(j.expected);
            let (low, high) = pick
                .margin
                .map_or((f64::NAN, f64::NAN), |m| (j.expected - m, j.expected + m));
            out.low.push(low);
            out.high.push(high);
            out.limiting
                .push(chunk.iter().any(|s| s.joints[joint].limiting));
        }
        out
    }
}

fn deviation(sample: &Sample, joint: usize) -> f64 {
    let j = sample.joints[joint];
    (j.current - j.expected).abs()
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{Compliance, JointState, JointStatus};

    use super::*;

    fn state(t: f64, current: f64, status: JointStatus) -> State {
        let joint = JointState {
            current,
            current_expected: 0.4,
            status,
            ..JointState::default()
        };
        State {
            t,
            compliance: Compliance {
                enabled: true,
                margin: 0.3,
            },
            joints: [joint; 3],
            ..State::default()
        }
    }

    #[test]
    fn only_the_last_ten_seconds_are_kept() {
        let mut h = History::default();
        for i in 0..=1200 {
            h.push(&state(f64::from(i) / 60.0, 0.4, JointStatus::Tracking));
        }
        assert_eq!(h.latest_t(), Some(20.0));
        assert_eq!(h.len(), 601, "10 s at 60 Hz, both ends included");
        let s = h.series(0, 10_000);
        assert!(
            s.t.first().is_some_and(|&t| t >= 10.0 - 1e-9),
            "{:?}",
            s.t.first()
        );
    }

    #[test]
    fn a_restart_starts_again_and_repeats_replace() {
        let mut h = History::default();
        h.push(&state(5.0, 0.4, JointStatus::Tracking));
        h.push(&state(5.0, 0.5, JointStatus::Tracking));
        assert_eq!(h.len(), 1);
        assert_eq!(h.series(1, 10).current, [0.5]);
        h.push(&state(0.1, 0.4, JointStatus::Tracking));
        assert_eq!((h.len(), h.latest_t()), (1, Some(0.1)));
        h.push(&state(f64::NAN, 0.4, JointStatus::Tracking));
        assert_eq!(h.len(), 1);
    }

    #[test]
    fn the_band_follows_the_margin_and_vanishes_when_off() {
        let mut h = History::default();
        h.push(&state(0.0, 0.6, JointStatus::Limiting));
        let mut off = state(0.1, 0.4, JointStatus::Tracking);
        off.compliance.enabled = false;
        h.push(&off);
        let s = h.series(2, 10);
        assert!((s.low[0] - 0.1).abs() < 1e-12 && (s.high[0] - 0.7).abs() < 1e-12);
        assert!(s.low[1].is_nan() && s.high[1].is_nan());
        assert_eq!(s.limiting, [true, false]);
        assert!(h.series(3, 10).is_empty(), "no fourth joint");
    }

    #[test]
    fn decimation_keeps_peaks_and_the_newest_point() {
        let mut h = History::default();
        for i in 0..600 {
            let spike = if i == 301 { 0.7 } else { 0.4 };
            let status = if i == 302 {
                JointStatus::Limiting
            } else {
                JointStatus::Tracking
            };
            h.push(&state(f64::from(i) / 60.0, spike, status));
        }
        let mut bad = state(10.5, f64::NAN, JointStatus::Tracking);
        bad.joints[1].current = 0.45;
        h.push(&bad);
        let s = h.series(0, 100);
        assert!(s.len() <= 100 && s.len() >= 50, "{}", s.len());
        assert!(s.current.contains(&0.7), "the spike survives");
        assert_eq!(s.limiting.iter().filter(|&&l| l).count(), 1);
        assert!(s.current.iter().all(|c| c.is_finite()));
        let s = h.series(1, 100);
        assert_eq!((s.t.last(), s.current.last()), (Some(&10.5), Some(&0.45)));
    }
}
