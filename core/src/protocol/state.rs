//! The state frame: the supervisor's snapshot of a control cycle, stamped by the loop that ran it,
//! with who holds control and where a replay is.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::supervisor::{JointSnapshot, Snapshot};

/// One joint in a state frame: the supervisor's [`JointSnapshot`], under its wire name.
pub type JointState = JointSnapshot;

/// One snapshot of the robot, as the control loop took it (`GET /api/state`, `{"type": "state"}`).
///
/// On the wire the snapshot's fields sit at the top level beside the server's (`seq`, `t`, `t_ns`,
/// `mode`, ..., `joints`): the snapshot is flattened, so the supervisor's type stays the one
/// definition of them. It reads through to the snapshot (`state.joints`), as a frame is a snapshot
/// with a stamp.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct State {
    /// The robot.
    #[serde(flatten)]
    pub snapshot: Snapshot,
    /// Wall-clock time at which the loop took this sample, ns since the Unix epoch (0 where no clock
    /// was read, as in simulations run faster than real time).
    #[serde(default)]
    pub t_ns: u64,
    /// Who holds control (filled in by the server), if anyone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<String>,
    /// Where a replay is (filled in by `delta-server replay`); absent when live.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replay: Option<ReplayStatus>,
}

impl State {
    /// The frame for `snapshot`, taken at `t_ns` (ns since the Unix epoch).
    pub fn stamped(snapshot: Snapshot, t_ns: u64) -> Self {
        Self {
            snapshot,
            t_ns,
            operator: None,
            replay: None,
        }
    }
}

impl From<Snapshot> for State {
    fn from(snapshot: Snapshot) -> Self {
        Self::stamped(snapshot, 0)
    }
}

impl std::ops::Deref for State {
    type Target = Snapshot;

    fn deref(&self) -> &Snapshot {
        &self.snapshot
    }
}

impl std::ops::DerefMut for State {
    fn deref_mut(&mut self) -> &mut Snapshot {
        &mut self.snapshot
    }
}

/// Where a replay is.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct ReplayStatus {
    /// Position in the recording, s from its start.
    pub position: f64,
    /// Length of the recording, s.
    pub duration: f64,
    /// Playback speed (1 is real time).
    pub speed: f64,
    /// Paused.
    pub paused: bool,
}
