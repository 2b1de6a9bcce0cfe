//! `delta-server` as a library: the control loop, the recorder, the HTTP/WebSocket API and the
//! start-up that ties them together. The `delta-server` binary (`main.rs`) parses the command line
//! and calls [`serve`] (or [`emulator::run`] for `emulate-board`); its offline tools (`report`,
//! `tune`, `info`/`ik`/`fk`/`statics`) live in the binary's `tools/` tree, so this library does not
//! link `plotters`. The end-to-end tests and the benches link it too. It is the workspace's, not a
//! published API.
//!
//! # Layers
//!
//! Imports run one way, down this list: a module uses only modules on lines below its own, never
//! one above it or beside it on the same line. So there is no import cycle, and each layer can be
//! read knowing only what lies under it. The test `layering::imports_run_one_way` reads this list
//! from this file and checks every `crate::` path in `src/` against it.
//!
//! ```text
//! serve                      start-up and shutdown: loop, recorder, listener, signals
//! accept                     the accept loop: connection cap, header timeout, peer addresses
//! calibration                the calibration sweep in the control loop, on any driver
//! router                     which routes exist; all but the page are behind the guard
//! http::api http::ws http::metrics http::web http::guard http::token_limit   the handlers, one per surface
//! caller json_body upgrade   extractors: who is calling; a JSON body; a WebSocket upgrade
//! commands                   the one command path, REST and WebSocket alike
//! error                      ApiError: the one refusal, a status and a message
//! shared                     Shared: what every handler can reach
//! streams                    one state writer per stream rate and encoding
//! fanout                     a frame framed once and written to every client's socket
//! source                     live loop or replayed recording, behind one interface
//! clients                    who is connected, who holds control, leases, rate limits
//! auth                       tokens and origins
//! lockout                    failed token checks per peer
//! foxglove                   `--foxglove`: the Foxglove WebSocket server and its forwarding thread
//! replay                     a recording played back (its robot as the recorder wrote it)
//! record                     the MCAP recorder thread
//! foxglove::scene            the robot as a Foxglove SceneUpdate, the end-effector as a PoseInFrame
//! control_loop               the control loop thread
//! drivers                    the drivers the server adds to delta-core's simulator
//! drivers::serial            the board on a serial port: the link session over a port thread
//! drivers::serial::port      the port's thread: read, write, reopen
//! control_loop::publisher    the loop's hand-off: a lock-free queue to its publishing thread
//! control_loop::planning     the thread that checks trajectories before they reach the loop
//! control_loop::demand       when the loop wakes its publisher: the streams' due times
//! control_loop::stats        the loop's timing histograms
//! emulator                   the board emulator: the board model on a pty against the physics
//! emulator::wire             the line: pace, UART ring (its pty is delta-pty's, corruption core's)
//! realtime                   SCHED_FIFO and mlockall requests
//! clock                      the one wall clock (now_ns)
//! socket wsframe             a socket with its connection slot; a server's WebSocket frame bytes
//! cli                        the command line's options
//! ```

pub mod accept;
pub mod auth;
pub mod calibration;
pub mod caller;
pub mod cli;
pub mod clients;
pub mod clock;
pub mod commands;
pub mod control_loop;
pub mod drivers;
pub mod emulator;
pub mod error;
pub mod fanout;
pub mod foxglove;
pub mod http;
pub mod json_body;
pub mod lockout;
pub mod realtime;
pub mod record;
pub mod replay;
pub mod router;
pub mod serve;
pub mod shared;
pub mod socket;
pub mod source;
pub mod streams;
pub mod upgrade;
pub mod wsframe;

#[cfg(test)]
mod layering;
