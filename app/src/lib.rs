//! `delta-app`: the egui + wgpu front end of delta-teleop, as a native window, in the browser
//! (WASM, served by `delta-server` at `/`), and as an offscreen renderer of single frames.
//!
//! - [`app`]: [`DeltaApp`], the eframe app: side panel, 3D view, current plots, link;
//! - [`backdrop`]: the window cleared to the panels' colour instead of the panels filling it;
//! - [`connection`]: the WebSocket to the server (ewebsock on both targets), or an offline outbox;
//! - [`panel`]: readouts and controls; [`jog`]: jog directions, keys, steps, continuous jogs;
//! - [`status`]: a joint's status word and colour, shared by the panel, plots and 3D view;
//! - [`history`] (in a fixed [`ring`]) and [`plot`]: the last 30 s of currents, angles,
//!   end-effector and forces, plotted per joint or axis ([`decimate`]d to the pixels), exported as CSV;
//! - [`offline_demo`]: the supervisor and simulator running in the app when there is no server;
//! - [`lag`]: how far behind its stream the app is, and the traces turned off while it is behind;
//! - [`latency`]: the state's age and the jog round trip, for the top bar;
//! - [`tally`]: limit events and the share of time limiting, beside the joints' badges;
//! - [`gamepad`]: jogging with a gamepad (Linux joystick device natively, the Gamepad API on the web);
//! - [`page`]: the title, and in the browser a status on `<body>` that tests wait on;
//! - [`push`]: pushing the platform, from the push panel or by shift+drag on the 3D view;
//! - [`session`]: who holds control, and what may be sent (a replay is read-only);
//! - [`timeline`]: the replay's timeline (play, pause, speed, seek);
//! - [`view3d`]: the robot drawn with wgpu through an egui paint callback;
//! - `snapshot` (native): one frame of the UI to a PNG, with no window (`--snapshot`);
//! - `web` (wasm32): the `start(canvas_id)` entry point the page calls.

pub mod app;
pub mod backdrop;
pub mod connection;
pub mod decimate;
pub mod gamepad;
pub mod history;
pub mod jog;
pub mod lag;
pub mod latency;
pub mod offline_demo;
pub mod page;
pub mod panel;
pub mod plot;
pub mod push;
pub mod ring;
pub mod session;
pub mod status;
pub mod tally;
pub mod timeline;
pub mod view3d;

#[cfg(not(target_arch = "wasm32"))]
pub mod snapshot;

#[cfg(target_arch = "wasm32")]
mod web;

pub use app::DeltaApp;
pub use connection::{Connection, LinkStatus};
#[cfg(target_arch = "wasm32")]
pub use web::start;

/// Where the native app looks for the server unless told otherwise.
pub const DEFAULT_SERVER: &str = "ws://127.0.0.1:8080/ws?encoding=msgpack";
