//! The last few seconds of coil currents, for the live plots: what each joint drew, what the
//! static model expected, and the band the current limit allowed, sample by sample.
//!
//! Fed by the state frames (60 a second), or, once the server sends them, by the full-rate trace
//! batches (every loop sample, about 1 kHz, in batches 30 a second), which show what a 60 Hz
//! stream cannot: the steps and spikes in a current. A trace sample carries the currents but not
//! the limit's margin or the joints' status, so those come from the latest state frame. While
//! traces flow, state frames only update those; should traces stop (no sample for
//! [`TRACE_STALE_S`] of loop time while states go on), the states feed the plots again.
//!
//! Bounded twice: by time ([`WINDOW_S`], trimmed as samples arrive) and by count
//! ([`MAX_SAMPLES`]). Samples arrive in order of their control-loop time `t`; one from an earlier
//! time means the server restarted (or a replay jumped back), and the history starts again rather
//! than drawing a line back in time.

use std::collections::VecDeque;

use delta_core::protocol::{State, TraceBatch, TraceSample};

use crate::status::joint_look;

/// How much history is kept and plotted, s.
pub const WINDOW_S: f64 = 10.0;
/// The most samples kept: 10 s at 1 kHz, the loop rate the traces come at.
pub const MAX_SAMPLES: usize = 10_000;
/// Samples closer than this in loop time are thinned to one, s, so a faster loop still fits
/// [`WINDOW_S`] into [`MAX_SAMPLES`].
const MIN_SPACING_S: f64 = 0.99 * WINDOW_S / MAX_SAMPLES as f64;
/// Traces count as stopped when the states get this far ahead of the newest trace sample, s.
pub const TRACE_STALE_S: f64 = 1.0;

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

/// What a trace sample lacks, from the latest state: the limit's margin and who is limiting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Context {
    margin: Option<f64>,
    limiting: [bool; 3],
}

impl Context {
    fn of(state: &State) -> Self {
        let s = Sample::of(state);
        Self {
            margin: s.margin,
            limiting: s.joints.map(|j| j.limiting),
        }
    }

    fn sample(&self, trace: &TraceSample) -> Sample {
        Sample {
            t: trace.t,
            margin: self.margin,
            joints: std::array::from_fn(|i| JointSample {
                current: trace.current[i],
                expected: trace.current_expected[i],
                limiting: self.limiting[i],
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
    /// The loop time of the newest trace sample, while traces feed the history.
    traced_to: Option<f64>,
    /// The latest state's margin and statuses, for the trace samples.
    context: Context,
}

impl History {
    /// Takes in a state: a sample of its own, unless traces feed the history (then only its
    /// margin and statuses, for the trace samples).
    pub fn push(&mut self, state: &State) {
        self.context = Context::of(state);
        if let Some(traced) = self.traced_to {
            // False for a NaN time too, which must not switch the feed.
            let stale = state.t - traced > TRACE_STALE_S;
            if !stale {
                return;
            }
            log::info!("no trace samples for {TRACE_STALE_S} s: plotting the state frames");
            self.traced_to = None;
        }
        self.add(Sample::of(state));
    }

    /// Takes in a batch of trace samples. The first batch replaces what the states put in, so
    /// the two feeds, a few milliseconds apart, never interleave.
    pub fn push_traces(&mut self, batch: &TraceBatch) {
        let Some(last) = batch.samples.iter().rev().find(|s| s.t.is_finite()) else {
            return;
        };
        if self.traced_to.is_none() {
            self.samples.clear();
        }
        self.traced_to = Some(last.t);
        for trace in &batch.samples {
            self.add(self.context.sample(trace));
        }
    }

    /// True while trace batches feed the history.
    pub fn traced(&self) -> bool {
        self.traced_to.is_some()
    }

    /// Adds one sample. One with a non-finite time is ignored; one earlier than the last
    /// starts the history again; one at the same time replaces the last; one closer than
    /// [`MIN_SPACING_S`] after it is left out.
    fn add(&mut self, sample: Sample) {
        if !sample.t.is_finite() {
            return;
        }
        match self.samples.back() {
            Some(last) if sample.t < last.t => self.samples.clear(),
            Some(last) if sample.t == last.t => {
                self.samples.pop_back();
            }
            Some(last) if sample.t - last.t < MIN_SPACING_S => return,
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
        *self = Self::default();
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
    use delta_core::protocol::{Compliance, JointState, JointStatus, Snapshot};

    use super::*;

    fn state(t: f64, current: f64, status: JointStatus) -> State {
        let joint = JointState {
            current,
            current_expected: 0.4,
            status,
            ..JointState::default()
        };
        State::from(Snapshot {
            t,
            compliance: Compliance {
                enabled: true,
                margin: 0.3,
            },
            joints: [joint; 3],
            ..Snapshot::default()
        })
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

    fn batch(from: u64, n: u64, current: f64) -> TraceBatch {
        TraceBatch {
            samples: (from..from + n)
                .map(|k| TraceSample {
                    seq: k,
                    t: k as f64 * 1e-3,
                    t_ns: 0,
                    current: [current; 3],
                    current_expected: [0.4; 3],
                    theta: [0.0; 3],
                    pwm: [0; 3],
                })
                .collect(),
            lost: 0,
        }
    }

    #[test]
    fn traces_take_over_from_states_and_keep_ten_seconds_at_a_kilohertz() {
        let mut h = History::default();
        h.push(&state(0.5, 0.4, JointStatus::Limiting));
        assert!(!h.traced());
        // 12 s of 1 kHz samples in 33-sample batches, states in between at their own times.
        let mut k = 0;
        while k < 12_000 {
            h.push_traces(&batch(k, 33, 0.5));
            k += 33;
            h.push(&state(k as f64 * 1e-3, 9.9, JointStatus::Limiting));
        }
        assert!(h.traced());
        assert!(
            (9_990..=MAX_SAMPLES).contains(&h.len()),
            "10 s at 1 kHz: {}",
            h.len()
        );
        let s = h.series(0, 100_000);
        assert!(s.current.iter().all(|&c| c == 0.5), "only trace samples");
        assert!(s.limiting.iter().all(|&l| l), "statuses from the states");
        assert!((s.high[0] - 0.7).abs() < 1e-12, "the band from the states");
        assert!(h.series(0, 400).len() <= 400, "decimated for drawing");
        // The traces stop; the states carry on and, a second later, feed the plots again.
        let last = h.latest_t().expect("samples");
        h.push(&state(last + 0.5, 0.45, JointStatus::Tracking));
        assert!(h.traced());
        h.push(&state(last + 1.5, 0.45, JointStatus::Tracking));
        assert!(!h.traced());
        assert_eq!(h.series(0, 10).current.last(), Some(&0.45));
        h.push_traces(&TraceBatch {
            samples: Vec::new(),
            lost: 3,
        });
        assert!(!h.traced(), "an empty batch changes nothing");
    }

    #[test]
    fn a_faster_loop_is_thinned_to_fit() {
        let mut h = History::default();
        let one = batch(0, 1, 0.4).samples[0];
        let fast = TraceBatch {
            samples: (0..40_000)
                .map(|k| TraceSample {
                    t: f64::from(k) * 2.5e-4,
                    ..one
                })
                .collect(),
            lost: 0,
        };
        h.push_traces(&fast);
        assert!(h.len() <= MAX_SAMPLES);
        let s = h.series(0, usize::MAX);
        let span = s.t.last().copied().unwrap_or(0.0) - s.t.first().copied().unwrap_or(0.0);
        assert!(span >= WINDOW_S - 0.01, "{span}");
    }
}
