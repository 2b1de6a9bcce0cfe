//! State streams: one task per requested rate and encoding serialises each state due at that rate
//! once, frames it once, and writes it to every client at that rate in that encoding
//! ([`crate::fanout`]). Live, the states due are loop samples picked in loop time; in a replay, the
//! replay's present state on a clock. A client too slow to take its frames loses the oldest ones
//! (it is told how many); nobody else, and never the control loop, waits for it.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use bytes::Bytes;
use delta_core::protocol::{Encoding, ServerMessage, State};
use tokio::net::TcpStream;
use tokio::sync::broadcast::error::RecvError;
use tokio::sync::{Notify, broadcast, mpsc, oneshot, watch};
use tokio::time::MissedTickBehavior;

use crate::clients::{ClientId, Clients};
use crate::control_loop::Interest;
use crate::fanout::{self, Fanout, Outbox, Outlet};
use crate::source::Source;

/// Clients joining a stream that its writer has not yet taken in, before the next is closed at once
/// (the writer takes them in as soon as it runs: each join wakes it).
const JOINS_WAITING: usize = 64;

/// How long before a slow stream's next sample is due its task wakes to wait for it: two loop
/// periods and the timer's millisecond of resolution, so that the sample is there when due.
const WAKE_BEFORE_DUE: Duration = Duration::from_millis(3);

/// A writer's key: the rate in mHz, and the encoding.
type Key = (u64, Encoding);

/// Where new clients of one stream's writer go.
struct Writer {
    joins: mpsc::Sender<Outlet>,
    /// Wakes the writer: a client's task queued a frame, or is done.
    wake: Arc<Notify>,
}

/// A client on a stream: where its task queues its frames, and a receiver that resolves once the
/// writer is done with its socket (the client stalled, its socket failed, or the server is
/// shutting down).
pub struct Joined {
    pub outbox: Arc<Outbox>,
    pub gone: oneshot::Receiver<()>,
}

/// The per-rate writers.
pub struct Hub {
    source: Source,
    clients: Arc<Clients>,
    shutdown: watch::Receiver<bool>,
    rates: Mutex<HashMap<Key, Writer>>,
}

impl Hub {
    /// A hub over `source`, whose streams close when `shutdown` turns true.
    pub fn new(
        source: Source,
        clients: Arc<Clients>,
        shutdown: watch::Receiver<bool>,
    ) -> Arc<Self> {
        Arc::new(Self {
            source,
            clients,
            shutdown,
            rates: Mutex::new(HashMap::new()),
        })
    }

    /// Puts client `id`'s `socket` on the stream at `hz` in `encoding` (its writer shared with
    /// every other client at that rate and encoding), `first` the first frame it gets; its outbox
    /// holds `capacity` frames before its task waits.
    pub fn join(
        self: &Arc<Self>,
        hz: f64,
        encoding: Encoding,
        id: ClientId,
        socket: Arc<TcpStream>,
        first: Bytes,
        capacity: usize,
    ) -> Joined {
        let key = ((hz * 1000.0).round() as u64, encoding);
        let mut rates = self
            .rates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let writer = rates.entry(key).or_insert_with(|| {
            let (joins, joined) = mpsc::channel(JOINS_WAITING);
            let wake = Arc::new(Notify::new());
            let hub = self.clone();
            let woken = wake.clone();
            tokio::spawn(async move { hub.write(key, hz, joined, woken).await });
            Writer { joins, wake }
        });
        let outbox = Outbox::new(writer.wake.clone(), capacity);
        let _ = outbox.push(first);
        let (outlet, gone) = Outlet::new(id, socket, outbox.clone());
        // Sent under the lock: a writer retires only under it, with no join waiting.
        if let Err(e) = writer.joins.try_send(outlet) {
            // More clients joining at once than the writer has taken in: this one is closed.
            tracing::warn!("client {id}: closed at once: {e}");
        }
        Joined { outbox, gone }
    }

    /// The stream's task: states due in, frames out to every client, until the last one leaves
    /// or the server shuts down.
    async fn write(
        self: Arc<Self>,
        key: Key,
        hz: f64,
        mut joins: mpsc::Receiver<Outlet>,
        wake: Arc<Notify>,
    ) {
        let mut fanout = Fanout::new(key.1, self.clients.clone());
        let mut states = States::new(&self.source, hz);
        let mut shutdown = self.shutdown.clone();
        let mut stopping = std::pin::pin!(async move {
            let _ = shutdown.wait_for(|stopped| *stopped).await;
        });
        let mut retry = tokio::time::interval(fanout::RETRY_EVERY);
        retry.set_missed_tick_behavior(MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                biased;
                () = &mut stopping => {
                    fanout.close_all(1001, "server shutting down").await;
                    return;
                }
                joined = joins.recv() => match joined {
                    Some(outlet) => fanout.add(outlet),
                    None => return,
                },
                () = wake.notified() => fanout.service(),
                _ = retry.tick(), if fanout.waiting() => fanout.service(),
                state = states.next(&self.source) => match state {
                    Some(state) => fanout.send(&self.frame(&state, key.1)),
                    None => return,
                },
            }
            if fanout.is_empty() && self.retire_if_unwatched(key, &joins) {
                return;
            }
        }
    }

    /// Removes the writer for `key` once it has no client and none is joining; says whether it did.
    fn retire_if_unwatched(&self, key: Key, joins: &mpsc::Receiver<Outlet>) -> bool {
        let mut rates = self
            .rates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // Checked under the lock, under which every join is sent.
        if !joins.is_empty() {
            return false;
        }
        rates.remove(&key);
        true
    }

    /// `state`, with who holds control now, as a frame in `encoding`.
    fn frame(&self, state: &State, encoding: Encoding) -> Bytes {
        let mut state = state.clone();
        state.operator = self.clients.operator();
        fanout::encode(&ServerMessage::State(state), encoding)
    }
}

/// The states a stream sends.
enum States {
    /// Live: every loop sample arrives here, and the stream takes those due at its rate, counted
    /// in loop time. So a stream at the loop's rate carries every sample and a slower one evenly
    /// spaced samples, whatever the jitter in when the loop publishes (a timer of the stream's
    /// own, out of phase with the loop, would skip some samples and find others twice).
    Live {
        samples: broadcast::Receiver<Arc<State>>,
        /// Tells the loop when this stream is due its next sample, so that the publisher wakes
        /// for it.
        interest: Interest,
        pace: Pace,
        /// A stream slower than the loop sleeps until shortly before its next sample is due, and
        /// then takes the samples buffered meanwhile: a 60 Hz stream's task wakes about 60 times a
        /// second, not once per loop cycle.
        resume_at: Option<tokio::time::Instant>,
    },
    /// Replay: the replay moves at its own speed and may pause, so the stream ticks at its rate
    /// on the clock and sends the replay's present state whenever it has moved.
    Replay {
        ticker: tokio::time::Interval,
        last_seq: Option<u64>,
    },
}

impl States {
    fn new(source: &Source, hz: f64) -> Self {
        match source {
            Source::Live(live) => Self::Live {
                samples: live.samples(),
                interest: live.interest(),
                pace: Pace::new(1.0 / hz),
                resume_at: None,
            },
            Source::Replay(_) => {
                let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
                ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
                Self::Replay {
                    ticker,
                    last_seq: None,
                }
            }
        }
    }

    /// The next state due; `None` once the source has ended. Cancel-safe: it waits only in a
    /// broadcast receive or a tick.
    async fn next(&mut self, source: &Source) -> Option<Arc<State>> {
        match self {
            Self::Live {
                samples,
                interest,
                pace,
                resume_at,
            } => loop {
                // An absolute deadline, kept across a cancelled call: re-entered, the wait goes on.
                if let Some(at) = *resume_at {
                    tokio::time::sleep_until(at).await;
                    *resume_at = None;
                }
                match samples.recv().await {
                    Ok(state) if pace.take(state.t) => {
                        if let Some(due) = pace.due {
                            interest.due_at(due);
                        }
                        let early =
                            Duration::from_secs_f64(pace.period).saturating_sub(WAKE_BEFORE_DUE);
                        if !early.is_zero() {
                            *resume_at = Some(tokio::time::Instant::now() + early);
                        }
                        return Some(state);
                    }
                    Ok(_) => {}
                    // This stream fell behind the loop: go on from the oldest sample buffered.
                    Err(RecvError::Lagged(_)) => {}
                    Err(RecvError::Closed) => return None,
                }
            },
            Self::Replay { ticker, last_seq } => loop {
                ticker.tick().await;
                let state = source.state();
                if *last_seq != Some(state.seq) {
                    *last_seq = Some(state.seq);
                    return Some(state);
                }
            },
        }
    }
}

/// Which loop samples a stream takes: the first sample at or after each due time (to within
/// [`Pace::ROUNDING`]), the due times a period apart in loop time.
/// After a gap in the samples longer than a period (the loop skipped cycles), the schedule starts
/// afresh from the next sample instead of catching up.
#[derive(Debug)]
struct Pace {
    /// s.
    period: f64,
    /// Loop time at which the next sample is due, s.
    due: Option<f64>,
}

impl Pace {
    /// Slack for rounding in the loop's time, which sums its period cycle by cycle, s.
    const ROUNDING: f64 = 1e-6;

    fn new(period: f64) -> Self {
        Self { period, due: None }
    }

    /// Whether the sample taken at loop time `t` goes out.
    fn take(&mut self, t: f64) -> bool {
        let next = match self.due {
            Some(due) if t + Self::ROUNDING < due => return false,
            Some(due) if t < due + self.period => due + self.period,
            _ => t + self.period,
        };
        self.due = Some(next);
        true
    }
}

#[cfg(test)]
mod tests {
    use super::Pace;

    /// The indices of the samples of a 1 kHz loop that a stream at `hz` takes out of `samples`.
    fn taken(hz: f64, samples: impl Iterator<Item = u64>) -> Vec<u64> {
        let mut pace = Pace::new(1.0 / hz);
        samples.filter(|&k| pace.take(k as f64 * 1e-3)).collect()
    }

    #[test]
    fn a_stream_at_the_loop_rate_takes_every_sample() {
        assert_eq!(taken(1000.0, 0..10_000).len(), 10_000);
    }

    #[test]
    fn a_slower_stream_takes_evenly_spaced_samples_at_its_rate() {
        let quarter = taken(250.0, 0..10_000);
        assert_eq!(quarter.len(), 2500);
        assert!(quarter.windows(2).all(|w| w[1] - w[0] == 4));
        let sixty = taken(60.0, 0..10_000);
        assert!((600..=601).contains(&sixty.len()), "{}", sixty.len());
        assert!(sixty.windows(2).all(|w| (16..=17).contains(&(w[1] - w[0]))));
    }

    #[test]
    fn after_skipped_cycles_the_stream_goes_on_without_a_burst() {
        // The loop skips 50 cycles after sample 499: the stream takes the next sample and then
        // keeps its spacing.
        let after_gap = taken(250.0, (0..500).chain(550..1000));
        let gap_at = after_gap
            .iter()
            .position(|&k| k >= 550)
            .expect("samples after the gap");
        assert_eq!(after_gap[gap_at], 550);
        assert!(after_gap[gap_at..].windows(2).all(|w| w[1] - w[0] == 4));
    }
}
