//! When the loop wakes its publisher. Waking it every cycle cost a thread wake-up a millisecond
//! (1.3-2.8% of a core on this project's 2-core machine) even when nobody was due a sample: a
//! 60 Hz stream takes one sample in 17. So each stream says, through an [`Interest`], the loop
//! time its next sample is due, and the loop wakes the publisher only for a cycle that has
//! answers to deliver, one a stream is due, or once [`STALE`] has passed since the last wake
//! (so that the latest value, the traces, the recorder and Foxglove lag by at most that). Every
//! sample still goes into the broadcast, the ones in between in the next wake's batch.
//!
//! The loop's side reads a fixed table of atomics and takes no lock; a stream that finds the
//! table full makes every cycle wake the publisher, the old behaviour, instead of waiting.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Streams with a slot at most: one per rate and encoding in use.
const SLOTS: usize = 32;

/// A slot nobody holds.
const FREE: u64 = u64::MAX;

/// The longest the publisher is left asleep while the loop runs, s of loop time (which only goes
/// forward, where the wall clock may be stepped back).
pub const STALE: f64 = 0.010;

/// Slack for rounding in the loop's time, which sums its period cycle by cycle, s (as the
/// streams' pacing allows).
const ROUNDING: f64 = 1e-6;

/// The streams' due times, shared by the loop and the streams.
#[derive(Debug)]
pub struct Demand {
    /// Each held slot: the loop time (s, as `f64` bits) its stream's next sample is due.
    slots: [AtomicU64; SLOTS],
    /// Streams that found no free slot: while any, every cycle is due.
    unslotted: AtomicUsize,
}

impl Default for Demand {
    fn default() -> Self {
        Self {
            slots: std::array::from_fn(|_| AtomicU64::new(FREE)),
            unslotted: AtomicUsize::new(0),
        }
    }
}

impl Demand {
    /// Whether a stream is due the sample the loop took at loop time `t` (s). A stream that has not
    /// yet taken the sample it was due keeps this true, so a late stream costs wake-ups, never a
    /// sample held back.
    pub fn due(&self, t: f64) -> bool {
        if self.unslotted.load(Ordering::Relaxed) > 0 {
            return true;
        }
        self.slots.iter().any(|slot| {
            let bits = slot.load(Ordering::Relaxed);
            bits != FREE && t + ROUNDING >= f64::from_bits(bits)
        })
    }

    /// A new stream's interest, due at once (its first sample is the next one).
    pub fn interest(self: &Arc<Self>) -> Interest {
        let now = f64::NEG_INFINITY.to_bits();
        let slot = self.slots.iter().position(|slot| {
            slot.compare_exchange(FREE, now, Ordering::Relaxed, Ordering::Relaxed)
                .is_ok()
        });
        if slot.is_none() {
            self.unslotted.fetch_add(1, Ordering::Relaxed);
        }
        Interest {
            demand: self.clone(),
            slot,
        }
    }
}

/// One stream's say in when the publisher wakes; released when dropped.
#[derive(Debug)]
pub struct Interest {
    demand: Arc<Demand>,
    /// `None`: the table was full, and every cycle is due while this lives.
    slot: Option<usize>,
}

impl Interest {
    /// The stream's next sample is the first one taken at or after loop time `t` (s).
    pub fn due_at(&self, t: f64) {
        if let Some(i) = self.slot {
            // NaN would never be due: such a stream is due every cycle instead.
            let t = if t.is_nan() { f64::NEG_INFINITY } else { t };
            self.demand.slots[i].store(t.to_bits(), Ordering::Relaxed);
        }
    }
}

impl Drop for Interest {
    fn drop(&mut self) {
        match self.slot {
            Some(i) => self.demand.slots[i].store(FREE, Ordering::Relaxed),
            None => {
                self.demand.unslotted.fetch_sub(1, Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nobody_interested_is_never_due() {
        let demand = Demand::default();
        assert!(!demand.due(0.0));
        assert!(!demand.due(1e9));
    }

    #[test]
    fn a_new_stream_is_due_at_once_then_at_the_time_it_names() {
        let demand = Arc::new(Demand::default());
        let interest = demand.interest();
        assert!(demand.due(0.0));
        interest.due_at(0.5);
        assert!(!demand.due(0.4));
        assert!(demand.due(0.5 - ROUNDING / 2.0), "within the rounding");
        assert!(demand.due(0.6), "stays due until the stream names the next");
        drop(interest);
        assert!(!demand.due(0.6), "a dropped interest frees its slot");
    }

    #[test]
    fn the_earliest_of_several_streams_counts() {
        let demand = Arc::new(Demand::default());
        let (slow, fast) = (demand.interest(), demand.interest());
        slow.due_at(1.0);
        fast.due_at(0.2);
        assert!(!demand.due(0.1));
        assert!(demand.due(0.2));
        fast.due_at(0.3);
        assert!(!demand.due(0.25));
    }

    #[test]
    fn streams_past_the_table_make_every_cycle_due_until_they_go() {
        let demand = Arc::new(Demand::default());
        let held: Vec<Interest> = (0..SLOTS).map(|_| demand.interest()).collect();
        for interest in &held {
            interest.due_at(10.0);
        }
        assert!(!demand.due(1.0));
        let extra = demand.interest();
        extra.due_at(10.0);
        assert!(
            demand.due(1.0),
            "an unslotted stream cannot say when it is due"
        );
        drop(extra);
        assert!(!demand.due(1.0));
        drop(held);
        let again = demand.interest();
        assert!(again.slot.is_some(), "freed slots are taken again");
    }

    #[test]
    fn a_nan_due_time_means_every_cycle() {
        let demand = Arc::new(Demand::default());
        let interest = demand.interest();
        interest.due_at(f64::NAN);
        assert!(demand.due(0.0));
    }
}
