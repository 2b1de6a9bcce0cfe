//! Decimation that keeps what it computed: each frame only the samples new since the last one
//! are scanned, and the window's two cut buckets (its first and its last, still filling).
//!
//! Decimating the whole window every frame cost the Currents tab 1.2 ms of its frame on the CI
//! machine (30 000 rows × 12 channels; 0.8 ms for the six channels of the other tabs), more than
//! half of egui's pass (`docs/PERFORMANCE.md`). Buckets are fixed in absolute time
//! ([`super::bucket_of`]), so as the window slides a bucket holds the same rows from frame to
//! frame: once complete it is kept and reused until it leaves the window. The result is the
//! same as a fresh cache's ([`super::decimate`]), bucket for bucket (the tests check it).

use std::collections::BTreeMap;

use egui::{Id, Ui};

use super::{Bucket, Decimated, bucket_of, bucket_width, scan};
use crate::history::{Channel, History};

/// The complete buckets of one set of channels over one run of samples.
#[derive(Debug, Clone, Default)]
pub struct Cache {
    /// The history's epoch, the channels' columns and the bucket width (its bits) the buckets
    /// are for.
    key: Option<(u64, Vec<usize>, u64)>,
    /// Complete buckets by their index ([`bucket_of`]), each with the number of rows it holds
    /// (so the next frame steps over them without looking at a row).
    done: BTreeMap<i64, (Bucket, usize)>,
}

impl Cache {
    /// Decimates as [`super::decimate`] says, reusing the buckets computed before.
    pub fn decimate(
        &mut self,
        history: &History,
        channels: &[Channel],
        t0: f64,
        t1: f64,
        buckets: usize,
    ) -> Decimated {
        let range = history.window(t1, t1 - t0);
        let columns: Vec<usize> = channels.iter().map(|c| c.index()).collect();
        let width = bucket_width(t0, t1, buckets);
        let key = Some((history.epoch(), columns.clone(), width.to_bits()));
        if self.key != key {
            self.key = key;
            self.done.clear();
        }
        let mut out = Decimated {
            last: range.end.checked_sub(1).and_then(|i| history.row(i)),
            ..Decimated::default()
        };
        let (Some(first), Some(last)) = (history.row(range.start), out.last) else {
            return out;
        };
        // Only the buckets strictly between the window's first and last are reused or kept:
        // those lie whole inside the window (its first may be cut by the window's start, or, at
        // the history's start, by the samples dropped as too old), and are complete (its last
        // may still be filling). A row once older than the newest never changes within an
        // epoch (`History::epoch`), so such a bucket is the same whenever it is computed.
        let [first, last] = [first.t, last.t].map(|t| bucket_of(t, width));
        self.done = self.done.split_off(&first);
        let mut from = range.start;
        while from < range.end {
            let index = history.row(from).map_or(first, |r| bucket_of(r.t, width));
            let keep = first < index && index < last;
            if let Some((bucket, rows)) = self.done.get(&index).filter(|_| keep) {
                out.buckets.push(bucket.clone());
                from += rows;
                continue;
            }
            let (bucket, to) = scan(history, from..range.end, &columns, width);
            if let Some(bucket) = bucket {
                if keep {
                    self.done.insert(index, (bucket.clone(), to - from));
                }
                out.buckets.push(bucket);
            }
            from = to;
        }
        out
    }
}

/// [`Cache::decimate`] with the cache kept in `ui`'s memory under `id` (one per call site and
/// set of channels), taken out for the call and put back after.
pub fn decimate(
    ui: &Ui,
    id: Id,
    history: &History,
    channels: &[Channel],
    span: [f64; 2],
    buckets: usize,
) -> Decimated {
    let mut cache: Cache = ui.data_mut(|d| d.remove_temp(id)).unwrap_or_default();
    let out = cache.decimate(history, channels, span[0], span[1], buckets);
    ui.data_mut(|d| d.insert_temp(id, cache));
    out
}

#[cfg(test)]
mod tests {
    use delta_core::protocol::{Snapshot, State};
    use proptest::prelude::*;

    use super::*;

    fn push(h: &mut History, t: f64, i: f64) {
        let mut s = State::from(Snapshot::default());
        s.snapshot.t = t;
        s.snapshot.joints[0].current = i;
        s.snapshot.joints[1].current = -i;
        h.push(&s);
    }

    proptest! {
        /// Fed frame by frame (with steps back in time, a paused copy, and windows and widths
        /// that change), the cache gives what decimating from scratch (a fresh cache, nothing
        /// kept) gives, every frame.
        #[test]
        fn the_cache_gives_what_a_fresh_decimation_gives(
            frames in prop::collection::vec(
                (prop::collection::vec((0u32..40, -5.0f64..5.0), 0..60), 0.5f64..3.0, 5usize..40),
                1..40,
            ),
        ) {
            let channels = [Channel::Current(0), Channel::Current(1)];
            let (mut h, mut cache) = (History::default(), Cache::default());
            let mut t = 100.0;
            for (n, (steps, window, buckets)) in frames.iter().enumerate() {
                for &(dt, v) in steps {
                    // A zero step replaces the newest row.
                    t += f64::from(dt) * 1e-3;
                    push(&mut h, t, v);
                }
                // Now and then time goes back: the history starts again.
                if n % 13 == 12 {
                    t -= 1.0;
                    push(&mut h, t, 0.0);
                }
                // Now and then a (paused) copy is shown.
                let copy;
                let shown = if n % 7 == 3 {
                    copy = h.clone();
                    &copy
                } else {
                    &h
                };
                let end = shown.latest_t().unwrap_or(0.0);
                let w = if n % 5 == 0 { *window } else { 2.0 };
                let b = if n % 6 == 0 { *buckets } else { 20 };
                let want = super::super::decimate(shown, &channels, end - w, end, b);
                let got = cache.decimate(shown, &channels, end - w, end, b);
                // As text: the rows hold NaNs (the band, with the limit off), never equal.
                prop_assert_eq!(format!("{got:?}"), format!("{want:?}"));
            }
        }
    }
}
