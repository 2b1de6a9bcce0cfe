//! Display decimation: the samples of a plot's window cut into buckets of equal time (about one
//! per pixel column), each kept as its smallest and largest value, where they occurred. A line
//! through those points (about 2 per pixel) looks as the full line would, spikes included, while
//! 30 000 samples per line would cost the tessellator far more than the screen can show. Only the
//! shown window is computed, in one pass over its rows for all the channels of a plot.

pub mod cache;

use crate::history::{Channel, History, Row};

/// One channel's extremes in one bucket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// The smallest value and its time, s (NaN when the bucket had no finite value).
    pub min: [f64; 2],
    /// The largest value and its time.
    pub max: [f64; 2],
}

impl Extremes {
    const EMPTY: Self = Self {
        min: [f64::NAN, f64::INFINITY],
        max: [f64::NAN, f64::NEG_INFINITY],
    };

    fn take(&mut self, t: f64, v: f64) {
        if !v.is_finite() {
            return;
        }
        // The placeholders are ±∞, so the first finite value replaces both.
        if v < self.min[1] {
            self.min = [t, v];
        }
        if v > self.max[1] {
            self.max = [t, v];
        }
    }

    /// True when the bucket held a finite value.
    pub fn is_finite(&self) -> bool {
        self.min[1].is_finite()
    }
}

/// One bucket of the window.
#[derive(Debug, Clone, PartialEq)]
pub struct Bucket {
    /// The times of its first and last sample, s.
    pub span: [f64; 2],
    /// Per joint: the current limit held it at some sample of the bucket.
    pub limiting: [bool; 3],
    /// Per channel asked for, in the order asked.
    pub extremes: Vec<Extremes>,
}

/// The decimated window of some channels.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Decimated {
    /// The buckets that held samples, oldest first.
    pub buckets: Vec<Bucket>,
    /// The newest sample of the window, which ends every line.
    pub last: Option<Row>,
}

/// The width of a bucket, s, for `buckets` of them over `t0..=t1`, to a microsecond: the
/// window's ends are recomputed every frame and their difference wobbles in its last bits, and
/// the cache ([`cache`]) keeps its buckets only while the width stays exactly the same.
pub fn bucket_width(t0: f64, t1: f64, buckets: usize) -> f64 {
    let width = ((t1 - t0) / buckets.max(1) as f64 * 1e6).round() / 1e6;
    if width > 0.0 { width } else { f64::NAN }
}

/// The bucket that time `t` falls in: buckets are fixed in absolute time (`width` apart from
/// t = 0), not to the window's start, so a bucket holds the same samples from frame to frame as
/// the window slides on and the cache can keep it. A non-positive or NaN width is one bucket.
pub fn bucket_of(t: f64, width: f64) -> i64 {
    if width > 0.0 {
        // Saturating: a NaN time is bucket 0, an absurd one the first or the last.
        (t / width).floor() as i64
    } else {
        0
    }
}

/// Decimates `channels` over the samples of `history` in `t0..=t1` into buckets of
/// [`bucket_width`]: `buckets` of them, one or two more where the window's ends cut a bucket
/// (the first and the last are as much of theirs as the window holds). Keeps nothing: the plots
/// keep their buckets from frame to frame ([`cache`]); this is the same with an empty cache.
pub fn decimate(
    history: &History,
    channels: &[Channel],
    t0: f64,
    t1: f64,
    buckets: usize,
) -> Decimated {
    cache::Cache::default().decimate(history, channels, t0, t1, buckets)
}

/// The bucket of the first row of `range` (the rows from there on that fall in it), and the
/// index of the first row after it.
fn scan(
    history: &History,
    range: std::ops::Range<usize>,
    columns: &[usize],
    width: f64,
) -> (Option<Bucket>, usize) {
    let mut rows = history.rows(range.clone()).peekable();
    let Some(first) = rows.peek() else {
        return (None, range.end);
    };
    let index = bucket_of(first.t, width);
    let mut bucket = Bucket {
        span: [first.t; 2],
        limiting: [false; 3],
        extremes: vec![Extremes::EMPTY; columns.len()],
    };
    let mut next = range.start;
    for row in rows {
        if bucket_of(row.t, width) != index {
            break;
        }
        bucket.span[1] = row.t;
        for j in 0..3 {
            bucket.limiting[j] |= row.limiting[j];
        }
        for (extremes, &column) in bucket.extremes.iter_mut().zip(columns) {
            extremes.take(row.t, f64::from(row.values[column]));
        }
        next += 1;
    }
    (Some(bucket), next)
}

impl Decimated {
    /// The line of the `k`th channel asked for: each bucket's extremes in the order they
    /// occurred, then the newest sample; with each point, whether `joint` was limiting in its
    /// bucket (false when `joint` is none).
    pub fn line(&self, k: usize, channel: Channel, joint: Option<usize>) -> Vec<([f64; 2], bool)> {
        let mut out = Vec::with_capacity(2 * self.buckets.len() + 1);
        for bucket in &self.buckets {
            let Some(e) = bucket.extremes.get(k).filter(|e| e.is_finite()) else {
                continue;
            };
            let limiting = joint.is_some_and(|j| bucket.limiting[j.min(2)]);
            let (a, b) = if e.min[0] <= e.max[0] {
                (e.min, e.max)
            } else {
                (e.max, e.min)
            };
            out.push((a, limiting));
            if b != a {
                out.push((b, limiting));
            }
        }
        if let Some(last) = &self.last {
            let v = f64::from(last.get(channel));
            let newer = out.last().is_none_or(|(p, _)| last.t > p[0]);
            if v.is_finite() && newer {
                let limiting = joint.is_some_and(|j| last.limiting[j.min(2)]);
                out.push(([last.t, v], limiting));
            }
        }
        out
    }

    /// The band between the `low`th channel's minima and the `high`th's maxima, bucket by
    /// bucket, as runs of `(t, low, high)` (a bucket where either is missing splits a run): each
    /// bucket spans from its first to its last sample, so the band covers every sample's.
    pub fn band(&self, low: usize, high: usize) -> Vec<Vec<[f64; 3]>> {
        let mut runs = vec![Vec::new()];
        for bucket in &self.buckets {
            let (Some(l), Some(h)) = (bucket.extremes.get(low), bucket.extremes.get(high)) else {
                continue;
            };
            let run = runs.last_mut().filter(|_| l.is_finite() && h.is_finite());
            let Some(run) = run else {
                runs.push(Vec::new());
                continue;
            };
            let [from, to] = bucket.span;
            run.push([from, l.min[1], h.max[1]]);
            if to > from {
                run.push([to, l.min[1], h.max[1]]);
            }
        }
        runs.retain(|r| r.len() >= 2);
        runs
    }
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{Snapshot, State};
    use proptest::prelude::*;

    use super::*;

    fn history(samples: &[(f64, f64)]) -> History {
        let mut h = History::default();
        for &(t, i) in samples {
            let mut s = State::from(Snapshot::default());
            s.snapshot.t = t;
            s.snapshot.joints[0].current = i;
            h.push(&s);
        }
        h
    }

    proptest! {
        /// Every sample of the window lies within its bucket's min..max, at a time within the
        /// bucket's span; the line has at most two points per bucket and one more.
        #[test]
        fn the_envelope_contains_every_sample(
            steps in prop::collection::vec((1u32..50, -5.0f64..5.0), 1..400),
            buckets in 1usize..60,
            cut in 0.0f64..1.0,
        ) {
            let mut t = 0.0;
            let samples: Vec<(f64, f64)> = steps.iter().map(|&(dt, v)| {
                t += f64::from(dt) * 1e-3;
                (t, v)
            }).collect();
            let h = history(&samples);
            let t1 = t;
            let t0 = t1 * cut;
            let channel = Channel::Current(0);
            let d = decimate(&h, &[channel], t0, t1, buckets);
            prop_assert!(d.buckets.len() <= buckets + 2);
            for &(t, v) in samples.iter().filter(|(t, _)| (t0..=t1).contains(t)) {
                let v = f64::from(v as f32);
                let b = d.buckets.iter().find(|b| b.span[0] <= t && t <= b.span[1]);
                prop_assert!(b.is_some(), "sample at {t} in no bucket");
                let e = b.map(|b| b.extremes[0]).expect("bucket");
                prop_assert!(e.min[1] <= v && v <= e.max[1], "{v} outside {e:?}");
            }
            let line = d.line(0, channel, Some(0));
            prop_assert!(line.len() <= 2 * d.buckets.len() + 1);
            prop_assert!(line.windows(2).all(|w| w[0].0[0] <= w[1].0[0]), "in time order");
        }
    }

    #[test]
    fn a_spike_survives_and_the_line_ends_at_the_newest_sample() {
        let samples: Vec<(f64, f64)> = (0..30_000)
            .map(|k| (f64::from(k) * 1e-3, if k == 12_345 { 9.0 } else { 0.4 }))
            .collect();
        let h = history(&samples);
        let d = decimate(&h, &[Channel::Current(0)], 0.0, 30.0, 400);
        assert!(d.buckets.len() <= 401);
        let line = d.line(0, Channel::Current(0), None);
        assert!(line.len() <= 803, "{}", line.len());
        assert!(
            line.iter()
                .any(|(p, _)| p[1] == 9.0 && (p[0] - 12.345).abs() < 1e-9),
            "the spike"
        );
        let newest = line.last().map_or(0.0, |(p, _)| p[0]);
        assert!((newest - 29.999).abs() < 1e-9, "{newest}");
    }

    #[test]
    fn the_band_splits_where_the_limit_was_off() {
        let mut h = History::default();
        for k in 0..30 {
            let mut s = State::from(Snapshot::default());
            s.snapshot.t = f64::from(k) * 0.1;
            s.snapshot.compliance.enabled = !(10..20).contains(&k);
            s.snapshot.compliance.margin = 0.3;
            s.snapshot.joints[1].current_expected = 0.5;
            h.push(&s);
        }
        let d = decimate(
            &h,
            &[Channel::BandLow(1), Channel::BandHigh(1)],
            0.0,
            2.9,
            30,
        );
        let runs = d.band(0, 1);
        assert_eq!(runs.len(), 2, "{runs:?}");
        for p in runs.iter().flatten() {
            assert!(
                (p[1] - 0.2).abs() < 1e-6 && (p[2] - 0.8).abs() < 1e-6,
                "{p:?}"
            );
        }
    }

    #[test]
    fn buckets_are_fixed_in_time_and_a_flat_window_is_one() {
        assert_eq!(bucket_width(0.0, 1.0, 10), 0.1);
        // 10 s in 150 buckets, to the microsecond.
        assert_eq!(bucket_width(100.0, 110.0, 150), 0.066667);
        assert_eq!(bucket_of(0.55, 0.1), 5);
        assert_eq!(bucket_of(-0.05, 0.1), -1);
        let flat = bucket_width(1.0, 1.0, 10);
        assert!(flat.is_nan());
        assert_eq!(bucket_of(0.5, flat), 0);
        assert_eq!(bucket_of(f64::NAN, 0.1), 0);
    }
}
