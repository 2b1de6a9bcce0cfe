//! `delta-server replay FILE.mcap`: serves a recording's states to the UI as if live, with pause,
//! speed and seek. The states carry a `replay` field (position, duration, speed, paused) so the app
//! shows a timeline; commands that would move the robot are refused.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};
use delta_core::driver::{DriverInfo, DriverKind, Startup};
use delta_core::protocol::{ReplayControl, ReplayStatus, State};
use tokio::sync::{broadcast, mpsc, watch};

/// How often the replay publishes (and takes in the controls waiting).
const TICK: Duration = Duration::from_millis(2);
/// Controls waiting for the replay at most; more than this and callers are told it is busy. Each
/// tick takes in every control waiting, so this is 64 controls within 2 ms: far more than people
/// send, and bounded whatever scripts send.
const CONTROL_QUEUE: usize = 64;

/// Why a replay control was not taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// A speed or position out of range.
    #[error("{0}")]
    Invalid(String),
    /// The control queue is full.
    #[error("the replay is busy; try again")]
    Busy,
    /// The replay task has ended.
    #[error("the replay has stopped")]
    Stopped,
}

/// What a recording holds for a replay.
#[derive(Debug)]
pub struct Recording {
    /// Every state, in order.
    pub states: Vec<State>,
    /// The TOML of the robot it was recorded with ([`crate::record::ROBOT_ATTACHMENT`]); `None`
    /// in a recording made before recordings carried it.
    pub robot_toml: Option<String>,
}

/// Reads every state of a recording, and its robot (a file cut short by a crash reads up to where
/// it ends).
pub fn load(path: &Path) -> anyhow::Result<Recording> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let robot_toml = robot_toml(&bytes);
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let mut states = Vec::new();
    for message in stream {
        // A truncated last chunk ends the stream; everything before it is good.
        let Ok(message) = message else { break };
        if message.channel.topic == "/delta/state"
            && let Ok(mut state) = serde_json::from_slice::<State>(&message.data)
        {
            // What drives the states now is the recording, whatever drove the robot then.
            state.driver = DriverInfo {
                kind: DriverKind::Replay,
                ..DriverInfo::default()
            };
            state.startup = Startup::Ready;
            states.push(state);
        }
    }
    if states.is_empty() {
        bail!("{} holds no /delta/state messages", path.display());
    }
    Ok(Recording { states, robot_toml })
}

/// The robot description's TOML in a recording's top-level records: the attachment, or failing
/// that the metadata record (a tool that rewrote the file may keep only one of them).
fn robot_toml(bytes: &[u8]) -> Option<String> {
    use crate::record::{ROBOT_ATTACHMENT, ROBOT_METADATA};
    use mcap::records::Record;
    let records = mcap::read::LinearReader::new_with_options(
        bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .ok()?;
    let mut from_metadata = None;
    // A truncated record ends the walk; the robot is written before any message, so it is found
    // in any file that holds a state.
    for record in records.map_while(Result::ok) {
        match record {
            Record::Attachment { header, data, .. } if header.name == ROBOT_ATTACHMENT => {
                return String::from_utf8(data.into_owned()).ok();
            }
            Record::Metadata(m) if m.name == ROBOT_METADATA && from_metadata.is_none() => {
                from_metadata = m.metadata.get("toml").cloned();
            }
            _ => {}
        }
    }
    from_metadata
}

/// The running replay's handle.
#[derive(Clone)]
pub struct ReplayHandle {
    state: watch::Receiver<Arc<State>>,
    samples: broadcast::Sender<Arc<State>>,
    control: mpsc::Sender<ReplayControl>,
}

impl ReplayHandle {
    /// The state at the replay's position.
    pub fn state(&self) -> Arc<State> {
        self.state.borrow().clone()
    }

    /// Every sample as it is replayed.
    pub fn samples(&self) -> broadcast::Receiver<Arc<State>> {
        self.samples.subscribe()
    }

    /// Play, pause or seek. Never waits: a full queue is [`ReplayError::Busy`].
    pub fn control(&self, command: ReplayControl) -> Result<(), ReplayError> {
        delta_core::supervisor::check_fields(&command.numeric_fields())
            .map_err(|e| ReplayError::Invalid(e.to_string()))?;
        self.control.try_send(command).map_err(|e| match e {
            mpsc::error::TrySendError::Full(_) => ReplayError::Busy,
            mpsc::error::TrySendError::Closed(_) => ReplayError::Stopped,
        })
    }
}

/// Starts replaying `states` (at speed 1, playing).
pub fn spawn(states: Vec<State>) -> ReplayHandle {
    let t0 = states.first().map_or(0.0, |s| s.t);
    let duration = states.last().map_or(0.0, |s| s.t - t0);
    let status = ReplayStatus {
        position: 0.0,
        duration,
        speed: 1.0,
        paused: false,
    };
    let mut first = states.first().cloned().unwrap_or_default();
    first.replay = Some(status);
    let (publish, state) = watch::channel(Arc::new(first));
    let (samples, _) = broadcast::channel(4096);
    let (control, mut inbox) = mpsc::channel(CONTROL_QUEUE);
    let handle = ReplayHandle {
        state,
        samples: samples.clone(),
        control,
    };
    tokio::spawn(async move {
        let mut status = status;
        let mut index = 0usize;
        let mut ticker = tokio::time::interval(TICK);
        ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut last = tokio::time::Instant::now();
        loop {
            ticker.tick().await;
            while let Ok(command) = inbox.try_recv() {
                match command {
                    ReplayControl::Play { speed } => {
                        status.paused = false;
                        status.speed = speed.unwrap_or(status.speed);
                    }
                    ReplayControl::Pause => status.paused = true,
                    ReplayControl::Seek { position } => {
                        status.position = position.clamp(0.0, duration);
                        index = states
                            .partition_point(|s| s.t - t0 < status.position)
                            .min(states.len() - 1);
                    }
                }
            }
            let now = tokio::time::Instant::now();
            if !status.paused {
                status.position =
                    (status.position + (now - last).as_secs_f64() * status.speed).min(duration);
            }
            last = now;
            // Every sample passed since the last tick goes out as a trace sample, in order.
            while index + 1 < states.len() && states[index + 1].t - t0 <= status.position {
                index += 1;
                let _ = samples.send(Arc::new(states[index].clone()));
            }
            let mut state = states[index].clone();
            state.replay = Some(status);
            publish.send_replace(Arc::new(state));
            if publish.is_closed() {
                return;
            }
        }
    });
    handle
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The control queue is bounded: past it, controls are refused as busy, not queued.
    #[tokio::test(flavor = "current_thread")]
    async fn a_full_control_queue_answers_busy() {
        let states: Vec<State> = (0..3)
            .map(|i| {
                State::from(delta_core::protocol::Snapshot {
                    t: f64::from(i),
                    ..Default::default()
                })
            })
            .collect();
        // On a current-thread runtime the replay task does not run before this test yields, so
        // nothing drains the queue.
        let replay = spawn(states);
        for _ in 0..CONTROL_QUEUE {
            replay.control(ReplayControl::Pause).expect("room");
        }
        assert_eq!(replay.control(ReplayControl::Pause), Err(ReplayError::Busy));
        assert!(matches!(
            replay.control(ReplayControl::Play { speed: Some(100.0) }),
            Err(ReplayError::Invalid(_))
        ));
        // Once the task has run a tick, the queue has room again.
        let mut state = replay.state.clone();
        state.changed().await.expect("the replay publishes");
        replay.control(ReplayControl::Pause).expect("drained");
    }
}
