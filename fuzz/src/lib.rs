//! The fuzz targets of delta-teleop, as plain functions of a byte slice: the libFuzzer harness in
//! `fuzz/libfuzzer/` (a crate outside the workspace, built only by `cargo xtask fuzz`) calls them,
//! and so does the corpus replay test (`tests/replay.rs`, an ordinary `cargo test`), so what the
//! fuzzer found is rerun on every CI run without the fuzz engine being built.
//!
//! A target returns normally for any input: bad input must end in a typed error. A panic (an
//! `assert!` here included: the properties each target checks) is a finding. Each target caps its
//! input at the size the real entry point accepts ([`Target::max_len`]), so no input is larger than
//! what the server, loader or link could be handed.
//!
//! - [`Target::WsCommand`]: WebSocket text messages, one per line, through the server's one command
//!   path as far as it is pure ([`command::ws_command`]);
//! - [`Target::RestBody`]: the JSON body of a command route ([`command::rest_body`]);
//! - [`Target::RobotToml`]: the robot description loader ([`robot::robot_toml`]);
//! - [`Target::LinkDecoder`]: the PC's streaming frame decoder ([`link::link_decoder`]);
//! - [`Target::BoardFrames`]: the board model fed PC → board bytes ([`link::board_frames`]).

pub mod command;
pub mod link;
pub mod robot;

/// One fuzz target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// WebSocket command messages.
    WsCommand,
    /// REST command bodies.
    RestBody,
    /// Robot description TOML.
    RobotToml,
    /// The serial link's streaming decoder.
    LinkDecoder,
    /// The board model's handling of PC frames.
    BoardFrames,
}

impl Target {
    /// Every target, in the order `cargo xtask fuzz` runs them.
    pub const ALL: [Target; 5] = [
        Target::WsCommand,
        Target::RestBody,
        Target::RobotToml,
        Target::LinkDecoder,
        Target::BoardFrames,
    ];

    /// The name: of the libFuzzer target (`fuzz/libfuzzer/fuzz_targets/<name>.rs`) and of its
    /// corpus (`fuzz/corpus/<name>/`).
    pub fn name(self) -> &'static str {
        match self {
            Target::WsCommand => "ws_command",
            Target::RestBody => "rest_body",
            Target::RobotToml => "robot_toml",
            Target::LinkDecoder => "link_decoder",
            Target::BoardFrames => "board_frames",
        }
    }

    /// The largest input the target looks at, bytes; the rest is ignored. The server refuses
    /// bodies and WebSocket messages over 16 KiB before parsing them; a robot file of 64 KiB is ten
    /// times the shipped ones; the link targets need a few frames.
    pub fn max_len(self) -> usize {
        match self {
            Target::WsCommand | Target::RestBody => command::MAX_MESSAGE,
            Target::RobotToml => robot::MAX_TOML,
            Target::LinkDecoder | Target::BoardFrames => link::MAX_STREAM,
        }
    }

    /// Runs the target on `data` (cut to [`Target::max_len`]).
    pub fn run(self, data: &[u8]) {
        let data = &data[..data.len().min(self.max_len())];
        match self {
            Target::WsCommand => command::ws_command(data),
            Target::RestBody => command::rest_body(data),
            Target::RobotToml => robot::robot_toml(data),
            Target::LinkDecoder => link::link_decoder(data),
            Target::BoardFrames => link::board_frames(data),
        }
    }
}
