//! State streams: one ticking task per requested rate serialises the latest state once and broadcasts
//! the frame to every client at that rate. A client too slow to take its frames falls behind in the
//! broadcast and loses the oldest ones (it is told how many); nobody else, and never the control loop,
//! waits for it.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::extract::ws::Utf8Bytes;
use delta_core::protocol::{ServerMessage, State};
use tokio::sync::broadcast;
use tokio::time::MissedTickBehavior;

use crate::clients::Clients;
use crate::source::Source;

/// Frames buffered per client before the oldest are dropped for it.
const FRAMES_BUFFERED: usize = 16;

/// A serialised server message.
pub type Frame = Utf8Bytes;

/// Serialises a server message (our own types always serialise).
pub fn frame(message: &ServerMessage) -> Frame {
    Utf8Bytes::from(serde_json::to_string(message).unwrap_or_default())
}

/// The per-rate broadcasters.
pub struct Hub {
    source: Source,
    clients: Arc<Clients>,
    rates: Mutex<HashMap<u64, broadcast::Sender<Frame>>>,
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

    /// State frames at `hz`, from a broadcaster shared with every other client at that rate.
    pub fn subscribe(self: &Arc<Self>, hz: f64) -> broadcast::Receiver<Frame> {
        let key = (hz * 1000.0).round() as u64;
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

    async fn broadcast(self: Arc<Self>, key: u64, hz: f64, tx: broadcast::Sender<Frame>) {
        let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / hz));
        ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
        let mut last_seq = None;
        loop {
            ticker.tick().await;
            if tx.receiver_count() == 0 {
                let mut rates = self
                    .rates
                    .lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                // Re-checked under the lock: a subscriber may have arrived meanwhile.
                if tx.receiver_count() == 0 {
                    rates.remove(&key);
                    return;
                }
            }
            let state = self.source.state();
            if last_seq == Some(state.seq) {
                continue;
            }
            last_seq = Some(state.seq);
            let mut state = State::clone(&state);
            state.operator = self.clients.operator();
            let _ = tx.send(frame(&ServerMessage::State(state)));
        }
    }
}
