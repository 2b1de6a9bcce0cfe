//! Where the states come from: the live control loop, or a recording being replayed. The API and the
//! streams see one interface; a replay refuses to move the robot.

use std::sync::Arc;

use delta_core::protocol::State;
use delta_core::supervisor::{Command, CommandError, Outcome};
use tokio::sync::broadcast;

use crate::control_loop::stats::LoopStats;
use crate::control_loop::{LoopHandle, SubmitError};
use crate::replay::ReplayHandle;

/// The server's source of states.
#[derive(Clone)]
pub enum Source {
    /// The control loop driving a robot.
    Live(LoopHandle),
    /// A recording.
    Replay(ReplayHandle),
}

impl Source {
    /// The latest state.
    pub fn state(&self) -> Arc<State> {
        match self {
            Source::Live(l) => l.state(),
            Source::Replay(r) => r.state(),
        }
    }

    /// Every sample from now on.
    pub fn samples(&self) -> broadcast::Receiver<Arc<State>> {
        match self {
            Source::Live(l) => l.samples(),
            Source::Replay(r) => r.samples(),
        }
    }

    /// Runs a command on the robot.
    pub async fn submit(&self, command: Command) -> Result<Outcome, SubmitError> {
        match self {
            Source::Live(l) => l.submit(command).await,
            Source::Replay(_) => Err(SubmitError::Refused(CommandError::Unsupported(
                "this is a replay of a recording: it cannot move the robot".into(),
            ))),
        }
    }

    /// Runs a command on the robot; also returns the `t_ns` of the first cycle it acted in.
    pub async fn submit_stamped(&self, command: Command) -> Result<(Outcome, u64), SubmitError> {
        match self {
            Source::Live(l) => l.submit_stamped(command).await,
            Source::Replay(_) => self.submit(command).await.map(|o| (o, 0)),
        }
    }

    /// The faults the simulator acts out (none in a replay).
    pub fn injected(&self) -> Arc<Vec<delta_core::injection::InjectedFault>> {
        match self {
            Source::Live(l) => l.injected(),
            Source::Replay(_) => Arc::new(Vec::new()),
        }
    }

    /// The loop's timing, when live.
    pub fn stats(&self) -> Option<LoopStats> {
        match self {
            Source::Live(l) => Some(l.stats()),
            Source::Replay(_) => None,
        }
    }

    /// The replay, when this is one.
    pub fn replay(&self) -> Option<&ReplayHandle> {
        match self {
            Source::Live(_) => None,
            Source::Replay(r) => Some(r),
        }
    }
}
