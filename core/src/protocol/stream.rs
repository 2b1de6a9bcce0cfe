//! What the server sends over a WebSocket: a hello, state frames at the client's rate, replies to
//! its commands, notices of dropped frames, and full-rate trace batches.

use serde::{Deserialize, Serialize};

use super::{Ack, ErrorFrame, State};
use crate::robot::RobotDescription;

/// A message from the server over the WebSocket.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// First frame on every connection: what the server drives.
    Hello(Hello),
    /// A state snapshot, sent at the stream rate.
    State(State),
    /// A command was accepted.
    Ack(Ack),
    /// A message was refused; nothing changed.
    Error(ErrorFrame),
    /// State frames this client was too slow to take were dropped.
    Dropped(Dropped),
    /// A batch of full-rate loop samples (after `{"type": "traces", "enabled": true}`).
    Trace(TraceBatch),
}

/// Frames dropped for a slow client.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dropped {
    /// Dropped since the last notice.
    pub frames: u64,
    /// Dropped on this connection in all.
    pub total: u64,
}

/// A batch of loop samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceBatch {
    /// The samples, oldest first.
    pub samples: Vec<TraceSample>,
    /// Samples lost since the last batch (the client fell behind).
    pub lost: u64,
}

/// One loop sample, trimmed to what a plot needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TraceSample {
    /// Loop cycle.
    pub seq: u64,
    /// s since the loop started.
    pub t: f64,
    /// Wall clock, ns since the Unix epoch.
    pub t_ns: u64,
    /// Measured current per joint, A.
    pub current: [f64; 3],
    /// Expected current per joint, A.
    pub current_expected: [f64; 3],
    /// θ1 per joint, rad.
    pub theta: [f64; 3],
    /// PWM per joint.
    pub pwm: [i16; 3],
}

impl From<&State> for TraceSample {
    fn from(s: &State) -> Self {
        Self {
            seq: s.seq,
            t: s.t,
            t_ns: s.t_ns,
            current: s.joints.map(|j| j.current),
            current_expected: s.joints.map(|j| j.current_expected),
            theta: s.joints.map(|j| j.theta),
            pwm: s.joints.map(|j| j.pwm),
        }
    }
}

/// What the server drives, sent once per connection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// [`PROTOCOL_VERSION`](super::PROTOCOL_VERSION) of the server.
    pub protocol: u32,
    /// The server's crate version.
    pub server: String,
    /// Which driver the loop owns (`sim`, `serial`).
    pub driver: String,
    /// The full robot description, so clients can draw it.
    pub robot: RobotDescription,
}
