//! The wire protocol between `delta-server` and its clients (the app, scripts, tests).
//!
//! JSON everywhere. REST bodies are the bare structs ([`Jog`], [`Target`], [`ModeRequest`], ...);
//! WebSocket messages are tagged by a `"type"` field ([`ClientMessage`], [`ServerMessage`]). All
//! quantities are SI: metres, radians, amperes, seconds. Fields are only ever added, so clients ignore
//! the ones they do not know.
//!
//! The wire *uses* the domain types, it does not define them: a state frame ([`State`]) is the
//! supervisor's [`Snapshot`] plus what only the server knows; the settings requests are the
//! supervisor's; a client message converts into a domain [`Command`](crate::supervisor::Command),
//! never the other way round. The domain types the wire shows are re-exported here, so a client
//! needs only this module.
//!
//! - [`state`]: the state frame;
//! - [`command`]: what clients send, its kinds, and the replies to it;
//! - [`stream`]: what the server sends on a WebSocket.

pub mod command;
pub mod encoding;
pub mod state;
pub mod stream;

pub use command::{
    Ack, Claim, ClientMessage, CommandKind, ErrorFrame, Jog, JogVelocity, Push, ReplayControl,
    SimFaultRequest, Target, TracesRequest,
};
pub use encoding::{DecodeError, Encoding};
pub use state::{JointState, ReplayStatus, State};
pub use stream::{Dropped, Hello, ServerMessage, TraceBatch, TraceSample};

pub use crate::control::haptics::Wall;
pub use crate::control::{Compliance, Gains, JointStatus};
pub use crate::driver::SimFault;
pub use crate::motion::{TrajectoryKind, TrajectoryState};
pub use crate::supervisor::{
    ComplianceRequest, Fault, FaultKind, GainsRequest, JointSnapshot, Mode, ModeRequest, Snapshot,
    TrajectoryRequest, WallRequest,
};

/// Bumped when a change would break an existing client.
pub const PROTOCOL_VERSION: u32 = 1;

#[cfg(test)]
mod tests;
#[cfg(test)]
mod validation_tests;
