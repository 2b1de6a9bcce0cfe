//! State streams: one task per requested rate and encoding serialises each state due at that rate
//! once and broadcasts the frame to every client at that rate in that encoding. Live, the states due are loop samples picked in
//! loop time; in a replay, the replay's present state on a clock. A client too slow to take its
//! frames falls behind in the broadcast and loses the oldest ones (it is told how many); nobody else,
//! and never the control loop, waits for it.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::ws::{Message, Utf8Bytes};
use delta_core::protocol::{Encoding, ServerMessage, State};
use tokio::sync::broadcast;
use tokio::sync::broadcast::error::RecvError;
use tokio::time::MissedTickBehavior;

use crate::clients::Clients;
use crate::source::Source;

/// Frames buffered per client before the oldest are dropped for it.
const FRAMES_BUFFERED: usize = 16;

/// A serialised server message: a text frame in JSON, a binary one in MessagePack (cheap to clone:
/// every client at a rate shares one buffer).
pub type Frame = Message;

/// Serialises a server message in `encoding` (our own types always serialise).
pub fn frame(message: &ServerMessage, encoding: Encoding) -> Frame {
    match encoding {
        Encoding::Json => Message::Text(Utf8Bytes::from(
            serde_json::to_string(message).unwrap_or_default(),
        )),
        Encoding::Msgpack => Message::Binary(encoding.encode(message).into()),
    }
}

/// A broadcaster's key: the rate in mHz, and the encoding.
type Key = (u64, Encoding);

/// The per-rate broadcasters.
pub struct Hub {
    source: Source,
    clients: Arc<Clients>,
    rates: Mutex<HashMap<Key, broadcast::Sender<Frame>>>,
}

impl Hub {
    /// A hub over `source`.
    pub fn new(source: Source, clients: Arc<Clients>) -> Arc<Self> {
        Arc::new(Self {
            source,
            clients,
            rates: Mutex::new(HashMap::new()),
        })
    }

    /// State frames at `hz` in `encoding`, from a broadcaster shared with every other client at
    /// that rate and encoding.
    pub fn subscribe(self: &Arc<Self>, hz: f64, encoding: Encoding) -> broadcast::Receiver<Frame> {
        let key = ((hz * 1000.0).round() as u64, encoding);
        let mut rates = self
            .rates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(tx) = rates.get(&key) {
            return tx.subscribe();
        }
        let (tx, rx) = broadcast::channel(FRAMES_BUFFERED);
        rates.insert(key, tx.clone());
        let hub = self.clone();
        tokio::spawn(async move { hub.broadcast(key, hz, tx).await });
        rx
    }

    async fn broadcast(self: Arc<Self>, key: Key, hz: f64, tx: broadcast::Sender<Frame>) {
        match &self.source {
            Source::Live(_) => self.clone().from_loop(key, hz, tx).await,
            Source::Replay(_) => self.clone().from_replay(key, hz, tx).await,
        }
    }

    /// Live: every loop sample arrives here, and the stream takes those due at its rate, counted in
    /// loop time. So a stream at the loop's rate carries every sample and a slower one evenly spaced
    /// samples, whatever the jitter in when the loop publishes (a timer of the stream's own, out of
    /// phase with the loop, would skip some samples and find others twice).
    async fn from_loop(self: Arc<Self>, key: Key, hz: f64, tx: broadcast::Sender<Frame>) {
        let mut samples = self.source.samples();
        let mut pace = Pace::new(1.0 / hz);
        loop {
            let state = match samples.recv().await {
                Ok(state) => state,
                // This task fell behind the loop: go on from the oldest sample still buffered.
                Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => return,
            };
            if !pace.take(state.t) {
                continue;
            }
            if self.retire_if_unwatched(key, &tx) {
                return;
            }
            self.send(key, &tx, &state);
        }
    }

    /// Replay: the replay moves at its own speed and may pause, so the stream ticks at its rate
    /// on the clock and sends the replay's present state whenever it has moved.
    async fn from_replay(self: Arc<Self>, key: Key, hz: f64, tx: broadcast::Sender<Frame>) {
        let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
        ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
        let mut last_seq = None;
        loop {
            ticker.tick().await;
            if self.retire_if_unwatched(key, &tx) {
                return;
            }
            let state = self.source.state();
            if last_seq == Some(state.seq) {
                continue;
            }
            last_seq = Some(state.seq);
            self.send(key, &tx, &state);
        }
    }

    /// Removes the broadcaster for `key` once no client listens; says whether it did.
    fn retire_if_unwatched(&self, key: Key, tx: &broadcast::Sender<Frame>) -> bool {
        if tx.receiver_count() > 0 {
            return false;
        }
        let mut rates = self
            .rates
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        // Re-checked under the lock: a subscriber may have arrived meanwhile.
        if tx.receiver_count() > 0 {
            return false;
        }
        rates.remove(&key);
        true
    }

    /// Serialises `state`, with who holds control now, once for every client at this rate and
    /// encoding.
    fn send(&self, key: Key, tx: &broadcast::Sender<Frame>, state: &State) {
        let mut state = state.clone();
        state.operator = self.clients.operator();
        let _ = tx.send(frame(&ServerMessage::State(state), key.1));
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
