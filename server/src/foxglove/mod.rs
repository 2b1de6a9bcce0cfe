//! `serve --foxglove ADDR`: the live robot in Foxglove, over the Foxglove WebSocket protocol of the
//! official SDK (`foxglove` 0.30, subprotocols `foxglove.sdk.v1` and `foxglove.sdk.v1.1`).
//!
//! Channels (docs/SERVER.md, "Foxglove"):
//! - `/delta/state`: every loop sample, [`State`] as JSON with its JSON schema (`delta.State`, the
//!   schema of the recorder's `/delta/state`, so one Foxglove layout serves a live robot and a
//!   recording alike);
//! - `/delta/scene`: `foxglove.SceneUpdate`, the robot drawn ([`scene::scene`]), at most
//!   [`SCENE_HZ`];
//! - `/delta/ee`: `foxglove.PoseInFrame`, the end-effector in frame `base`, at most [`SCENE_HZ`];
//! - `/delta/log`: `foxglove.Log`, one line when the mode, the e-stop or the fault changes.
//!
//! The control loop never waits on it: a thread of its own (`delta-foxglove`) drains the loop's
//! sample broadcast every few milliseconds, as the recorder does, and falls behind by losing the
//! oldest samples (counted in a warning), never by holding the loop up. The SDK queues each
//! client's messages and drops the oldest for a slow one (its `message_backlog_size`, 1024).
//!
//! The SDK's server offers no hook that sees a client's request before it is accepted (its
//! `ServerListener::on_client_connect` has no arguments), so it cannot check the token the rest of
//! the API asks for off loopback. It is therefore served on a loopback address only, and not with
//! `--private` (where even the state needs the token): [`check`] refuses anything else at start.

pub mod scene;

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ::foxglove::schemas::{Log, PoseInFrame, SceneUpdate, log};
use ::foxglove::{Channel, Context, Encode, WebSocketServer, WebSocketServerHandle};
use anyhow::{Context as _, bail};
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::State;
use delta_core::robot::RobotDescription;
use delta_core::supervisor::{Fault, Mode};
use tokio::sync::broadcast::{self, error::TryRecvError};

/// How often the forwarding thread wakes to drain samples (the recorder's interval): 200 wake-ups
/// a second instead of one per sample.
const POLL: Duration = Duration::from_millis(5);
pub use scene::SCENE_HZ;
/// How long shutdown waits for the SDK's connections to close.
const STOP_GRACE: Duration = Duration::from_millis(500);

/// Refuses a `--foxglove` address the SDK's server could not guard (see the module's doc).
pub fn check(addr: SocketAddr, private: bool) -> anyhow::Result<()> {
    if !addr.ip().is_loopback() {
        bail!(
            "--foxglove {addr}: the Foxglove server listens on a loopback address only \
             (127.0.0.1 or [::1]): the Foxglove SDK cannot check the API token when a client \
             connects, and off loopback every route needs the token. To watch from another \
             machine, forward the port (ssh -L 8765:127.0.0.1:8765 HOST) and open \
             ws://127.0.0.1:8765 there"
        );
    }
    if private {
        bail!(
            "--foxglove cannot be used with --private: --private puts the state behind the token, \
             and the Foxglove SDK cannot check the token when a client connects"
        );
    }
    Ok(())
}

/// The channels, on their own [`Context`] (not the SDK's global one), so nothing else in the
/// process logs to the server by accident.
struct Channels {
    /// Held for as long as the channels are used: the SDK closes a context's channels when the
    /// last handle to it goes (the server holds none).
    _ctx: Arc<Context>,
    state: Channel<State>,
    scene: Channel<SceneUpdate>,
    ee: Channel<PoseInFrame>,
    log: Channel<Log>,
}

impl Channels {
    fn new(ctx: Arc<Context>) -> Self {
        // The SDK's schema for a `JsonSchema` type (draft 7, definitions inlined: Foxglove follows
        // no `$ref`), under the recorder's name instead of the Rust path.
        let state_schema = <State as Encode>::get_schema().map(|mut s| {
            s.name = "delta.State".into();
            s
        });
        Self {
            state: ctx
                .channel_builder("/delta/state")
                .schema(state_schema)
                .build(),
            scene: ctx.channel_builder("/delta/scene").build(),
            ee: ctx.channel_builder("/delta/ee").build(),
            log: ctx.channel_builder("/delta/log").build(),
            _ctx: ctx,
        }
    }
}

/// The running Foxglove server and its forwarding thread.
pub struct Foxglove {
    addr: SocketAddr,
    server: WebSocketServerHandle,
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<()>,
}

impl Foxglove {
    /// Binds `addr` (port 0 picks a free one), then forwards `samples` of the robot `robot` to
    /// whoever connects. Call inside the tokio runtime the server should run on.
    pub async fn start(
        addr: SocketAddr,
        samples: broadcast::Receiver<Arc<State>>,
        robot: &RobotDescription,
    ) -> anyhow::Result<Self> {
        let ctx = Context::new();
        let channels = Channels::new(ctx.clone());
        // The SDK formats `host:port` itself: an IPv6 host needs its brackets.
        let host = match addr {
            SocketAddr::V4(a) => a.ip().to_string(),
            SocketAddr::V6(a) => format!("[{}]", a.ip()),
        };
        let server = WebSocketServer::new()
            .context(&ctx)
            .name(format!(
                "delta-server {} ({})",
                env!("CARGO_PKG_VERSION"),
                robot.name
            ))
            .bind(host, addr.port())
            .start()
            .await
            .with_context(|| format!("cannot start the Foxglove server on {addr}"))?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        let stop = Arc::new(AtomicBool::new(false));
        let kin = DeltaKinematics::new(&robot.geometry);
        let thread = std::thread::Builder::new()
            .name("delta-foxglove".into())
            .spawn({
                let stop = stop.clone();
                move || forward(samples, &channels, &kin, &stop)
            })
            .context("cannot start the Foxglove forwarding thread")?;
        Ok(Self {
            addr: bound,
            server,
            stop,
            thread,
        })
    }

    /// Where it listens (the port chosen, where 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Ends the forwarding thread, closes every client and the listener.
    pub async fn shutdown(self) {
        self.stop.store(true, Ordering::Release);
        let thread = self.thread;
        if tokio::task::spawn_blocking(move || thread.join().is_err())
            .await
            .unwrap_or(true)
        {
            tracing::error!("the Foxglove forwarding thread panicked");
        }
        if tokio::time::timeout(STOP_GRACE, self.server.stop().wait())
            .await
            .is_err()
        {
            tracing::warn!("Foxglove clients did not close in time; leaving anyway");
        }
    }
}

/// What `/delta/log` last said, to say it again only when it changes.
#[derive(Default)]
struct Said {
    mode: Option<Mode>,
    estop: Option<bool>,
    fault: Option<Option<Fault>>,
}

/// The forwarding thread: every sample to `/delta/state`; the newest of each wake-up to
/// `/delta/scene` and `/delta/ee` when one is due; changes to `/delta/log`.
///
/// The state goes at the loop rate, every sample, not decimated: it is what Foxglove's plots of
/// currents and angles show, and the limit's and the faults' transients last a few cycles (as in
/// the recording, which has every sample too). It is encoded only while a client subscribes.
fn forward(
    mut samples: broadcast::Receiver<Arc<State>>,
    channels: &Channels,
    kin: &DeltaKinematics,
    stop: &AtomicBool,
) {
    let scene_period = Duration::from_secs_f64(1.0 / SCENE_HZ);
    // On a schedule, not a minimum gap after the last: with 5 ms wake-ups a gap of 16.7 ms would
    // round up to 20 ms, 50 Hz; the schedule averages 60 Hz, each one up to a wake-up late.
    let mut next_scene = Instant::now();
    let mut said = Said::default();
    let mut lost = 0u64;
    loop {
        std::thread::sleep(POLL);
        // Read before draining: once told to stop (after the loop's last sample), one more drain
        // that starts after it forwards the last samples, the e-stopped ones, too.
        let stopping = stop.load(Ordering::Acquire);
        let mut newest = None;
        loop {
            match samples.try_recv() {
                Ok(state) => {
                    if channels.state.has_sinks() {
                        channels.state.log_with_time(&state, state.t_ns);
                    }
                    tell_changes(&channels.log, &mut said, &state);
                    newest = Some(state);
                }
                Err(TryRecvError::Lagged(n)) => {
                    lost += n;
                    tracing::warn!("Foxglove fell behind: {n} samples lost ({lost} in all)");
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Closed) => return,
            }
        }
        // The newest sample's scene and pose when due, and the last ones always.
        let now = Instant::now();
        if let Some(state) = newest
            && (stopping || now >= next_scene)
        {
            // Never a burst to catch up after a stall: at most one a wake-up, 60 a second.
            next_scene = (next_scene + scene_period).max(now);
            if channels.scene.has_sinks() {
                channels
                    .scene
                    .log_with_time(&scene::scene(kin, &state), state.t_ns);
            }
            if channels.ee.has_sinks() {
                channels
                    .ee
                    .log_with_time(&scene::ee_pose(&state), state.t_ns);
            }
        }
        if stopping {
            return;
        }
    }
}

/// Logs to `/delta/log` what changed since the last sample: the mode, the e-stop, the fault.
fn tell_changes(channel: &Channel<Log>, said: &mut Said, state: &State) {
    let at = state.t_ns;
    if said.mode != Some(state.mode) {
        said.mode = Some(state.mode);
        say(
            channel,
            at,
            log::Level::Info,
            format!("mode: {}", state.mode.name()),
        );
    }
    if said.estop != Some(state.estop) {
        said.estop = Some(state.estop);
        let (level, text) = if state.estop {
            (log::Level::Warning, "e-stop latched: coils unpowered")
        } else {
            (log::Level::Info, "e-stop clear")
        };
        say(channel, at, level, text.into());
    }
    if said.fault.as_ref() != Some(&state.fault) {
        said.fault = Some(state.fault.clone());
        match &state.fault {
            Some(fault) => say(channel, at, log::Level::Error, format!("fault: {fault}")),
            None => say(channel, at, log::Level::Info, "no fault".into()),
        }
    }
}

fn say(channel: &Channel<Log>, t_ns: u64, level: log::Level, message: String) {
    channel.log_with_time(
        &Log {
            timestamp: Some(scene::timestamp(t_ns)),
            level: level as i32,
            message,
            name: "delta-server".into(),
            file: String::new(),
            line: 0,
        },
        t_ns,
    );
}
