//! `delta-server replay FILE.mcap`: serves a recording's states to the UI as if live, with pause,
//! speed and seek. The states carry a `replay` field (position, duration, speed, paused) so the app
//! shows a timeline; commands that would move the robot are refused.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Context, bail};
use delta_core::protocol::{ReplayControl, ReplayStatus, State};
use tokio::sync::{broadcast, mpsc, watch};

/// How often the replay publishes.
const TICK: Duration = Duration::from_millis(2);

/// Reads every state of a recording (a file cut short by a crash reads up to where it ends).
pub fn load(path: &Path) -> anyhow::Result<Vec<State>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .with_context(|| format!("{} is not an MCAP file", path.display()))?;
    let mut states = Vec::new();
    for message in stream {
        // A truncated last chunk ends the stream; everything before it is good.
        let Ok(message) = message else { break };
        if message.channel.topic == "/delta/state"
            && let Ok(state) = serde_json::from_slice::<State>(&message.data)
        {
            states.push(state);
        }
    }
    if states.is_empty() {
        bail!("{} holds no /delta/state messages", path.display());
    }
    Ok(states)
}

/// The running replay's handle.
#[derive(Clone)]
pub struct ReplayHandle {
    state: watch::Receiver<Arc<State>>,
    samples: broadcast::Sender<Arc<State>>,
    control: mpsc::UnboundedSender<ReplayControl>,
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

    /// Play, pause or seek.
    pub fn control(&self, command: ReplayControl) -> Result<(), String> {
        delta_core::supervisor::check_fields(&command.numeric_fields())
            .map_err(|e| e.to_string())?;
        self.control
            .send(command)
            .map_err(|_| "the replay has stopped".to_owned())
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
    let (control, mut inbox) = mpsc::unbounded_channel();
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
