//! The link to `delta-server`: one WebSocket (ewebsock, native and browser alike) that reconnects
//! on its own, the offline demo's simulated robot in its place, or an offline outbox for tests
//! and snapshots.
//!
//! The UI never talks to the socket directly. It hands [`ClientMessage`]s to [`Connection::send`]
//! and takes parsed [`Incoming`] frames from [`Connection::poll`]; the [`Connection::Offline`]
//! variant keeps what would have been sent, so tests can check the exact commands a click produces.
//!
//! A page that finds no server turns into the offline demo ([`Connection::live_or_demo`]): when
//! no socket has opened within [`FALLBACK_AFTER_S`] of the first dial, the link becomes a
//! [`Connection::Local`]. Only then: a link that was ever up stays a link, and after a drop shows
//! `disconnected` and redials, so a robot that went away is never silently replaced by a
//! simulated one.

use delta_core::protocol::{ClientMessage, Encoding, ServerMessage};
use ewebsock::{WsEvent, WsMessage, WsReceiver, WsSender};

pub use crate::offline_demo::FALLBACK_AFTER_S;
use crate::offline_demo::LocalSim;

/// How long to wait after a drop before dialling again, s.
pub const RECONNECT_DELAY_S: f64 = 1.0;

/// What the link is doing, for the panel and the browser tab title.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkStatus {
    /// Dialling the server; nothing can be sent yet.
    Connecting,
    /// The socket is open.
    Connected,
    /// The socket dropped or could not be opened; a retry is scheduled.
    Disconnected,
    /// No server at all: a rendered snapshot or a test.
    Offline,
    /// No server: the offline demo's simulated robot runs in the app.
    Demo,
}

impl LinkStatus {
    /// One word for people, also the suffix of the browser tab title.
    pub fn label(self) -> &'static str {
        match self {
            LinkStatus::Connecting => "connecting",
            LinkStatus::Connected => "connected",
            LinkStatus::Disconnected => "disconnected",
            LinkStatus::Offline => "offline",
            LinkStatus::Demo => "offline demo",
        }
    }

    /// Whether commands can go out: to a server, to the demo, or to a test's outbox.
    pub fn can_send(self) -> bool {
        matches!(
            self,
            LinkStatus::Connected | LinkStatus::Offline | LinkStatus::Demo
        )
    }

    /// The browser tab title for this status; end-to-end tests wait on these exact strings.
    pub fn title(self) -> String {
        format!("delta-teleop: {}", self.label())
    }
}

/// Something that came in over the link.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// The status changed (to the value given).
    Status(LinkStatus),
    /// A frame from the server.
    Message(Box<ServerMessage>),
    /// A text frame that could not be read (already logged), with its `"type"` when it had one.
    Unreadable {
        /// The frame's `"type"`, when it was a tagged object.
        kind: Option<String>,
        /// Why it could not be read.
        error: String,
    },
}

/// The link to the server, or its stand-in.
pub enum Connection {
    /// A WebSocket to the server.
    Live(Live),
    /// No server: the offline demo's simulated robot answers instead.
    Local(Box<LocalSim>),
    /// No server: commands collect in `outbox`.
    Offline {
        /// Everything [`Connection::send`] was given, oldest first.
        outbox: Vec<ClientMessage>,
    },
}

impl Connection {
    /// A live connection to `url` (`ws://…/ws`); dialling starts at the first [`Self::poll`].
    /// `wake` is called from the socket's thread on every event so the UI repaints.
    pub fn live(url: impl Into<String>, wake: impl Fn() + Send + Sync + 'static) -> Self {
        Self::live_with_token(url, None, wake)
    }

    /// [`Self::live`], presenting `token` (see [`check_token`]) to a server that wants one, as
    /// `Authorization: Bearer TOKEN`. Native only: a browser cannot set headers on a WebSocket and
    /// carries the server's cookie instead, so there the token is ignored.
    pub fn live_with_token(
        url: impl Into<String>,
        token: Option<String>,
        wake: impl Fn() + Send + Sync + 'static,
    ) -> Self {
        Connection::Live(Live::new(url.into(), token, std::sync::Arc::new(wake)))
    }

    /// [`Self::live`], that turns into the offline demo when no socket has opened within
    /// [`FALLBACK_AFTER_S`] of the first dial (and never once one has).
    pub fn live_or_demo(url: impl Into<String>, wake: impl Fn() + Send + Sync + 'static) -> Self {
        let mut live = Live::new(url.into(), None, std::sync::Arc::new(wake));
        live.fallback = Fallback::After(FALLBACK_AFTER_S);
        Connection::Live(live)
    }

    /// The offline demo: the default robot simulated in the app, no server.
    pub fn demo() -> Self {
        match LocalSim::vca_delta() {
            Ok(sim) => Connection::Local(Box::new(sim)),
            // The shipped robot has a home pose (its tests say so); reaching this is a defect.
            Err(e) => {
                log::error!("the offline demo cannot start: {e}");
                Self::offline()
            }
        }
    }

    /// No server: sent commands are kept for inspection.
    pub fn offline() -> Self {
        Connection::Offline { outbox: Vec::new() }
    }

    /// The current status.
    pub fn status(&self) -> LinkStatus {
        match self {
            Connection::Live(live) => live.status,
            Connection::Local(_) => LinkStatus::Demo,
            Connection::Offline { .. } => LinkStatus::Offline,
        }
    }

    /// The server URL, when there is one.
    pub fn url(&self) -> Option<&str> {
        match self {
            Connection::Live(live) => Some(&live.url),
            Connection::Local(_) | Connection::Offline { .. } => None,
        }
    }

    /// Sends `message`. Returns false when it could not go out (not connected): commands are
    /// dropped rather than queued, so a stale jog never moves the robot after a reconnect.
    pub fn send(&mut self, message: ClientMessage) -> bool {
        match self {
            Connection::Live(live) => live.send(&message),
            Connection::Local(sim) => sim.send(message),
            Connection::Offline { outbox } => {
                outbox.push(message);
                true
            }
        }
    }

    /// What would have been sent, for an offline connection; empty for a live one.
    pub fn outbox(&self) -> &[ClientMessage] {
        match self {
            Connection::Live(_) | Connection::Local(_) => &[],
            Connection::Offline { outbox } => outbox,
        }
    }

    /// Why the link last failed, while it is down (for the panel: a refused token, say).
    pub fn last_error(&self) -> Option<&str> {
        match self {
            Connection::Live(live) if live.status != LinkStatus::Connected => {
                live.last_error.as_deref()
            }
            _ => None,
        }
    }

    /// True for a robot that streams (a server, or the demo's), as opposed to the offline
    /// stand-in of tests and snapshots.
    pub fn is_live(&self) -> bool {
        matches!(self, Connection::Live(_) | Connection::Local(_))
    }

    /// Drains socket events and (re)dials when due, or runs the demo's loop up to `now`. `now` is
    /// any monotonic clock in seconds (egui's input time). Never blocks.
    pub fn poll(&mut self, now: f64) -> Vec<Incoming> {
        if let Connection::Live(live) = self
            && live.fallback_due(now)
        {
            log::info!(
                "no server at {} within {FALLBACK_AFTER_S} s: running the offline demo",
                live.url
            );
            *self = Self::demo();
        }
        match self {
            Connection::Live(live) => live.poll(now),
            Connection::Local(sim) => {
                // The demo is up from its first poll on, as a socket is once it opens.
                let status = (!sim.started()).then_some(Incoming::Status(LinkStatus::Demo));
                let messages = sim.poll(now).into_iter();
                status
                    .into_iter()
                    .chain(messages.map(|m| Incoming::Message(Box::new(m))))
                    .collect()
            }
            Connection::Offline { .. } => Vec::new(),
        }
    }

    /// Seconds until the app should poll again although nothing woke it: the next dial or the
    /// demo fallback of a link, the next frame (0) for the demo's loop; `None` when only events
    /// matter.
    pub fn poll_in(&self, now: f64) -> Option<f64> {
        match self {
            Connection::Live(live) => live.redial_in(now),
            Connection::Local(_) => Some(0.0),
            Connection::Offline { .. } => None,
        }
    }
}

/// Whether a link turns into the offline demo when no server answers.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fallback {
    /// Never (the native app, and any link once it has been up).
    Never,
    /// After this many seconds from the first dial.
    After(f64),
    /// At this app time, s, unless a socket opens first.
    At(f64),
}

/// A WebSocket that redials [`RECONNECT_DELAY_S`] after every drop.
pub struct Live {
    url: String,
    /// Sent as `Authorization: Bearer TOKEN` on every dial (native only).
    token: Option<String>,
    /// Why the last dial or socket failed; cleared when one opens.
    last_error: Option<String>,
    wake: std::sync::Arc<dyn Fn() + Send + Sync>,
    socket: Option<(WsSender, WsReceiver)>,
    status: LinkStatus,
    /// When to dial next; `None` while a socket is up or being opened.
    redial_at: Option<f64>,
    /// When to give up on the server and run the demo.
    fallback: Fallback,
}

impl Live {
    fn new(
        url: String,
        token: Option<String>,
        wake: std::sync::Arc<dyn Fn() + Send + Sync>,
    ) -> Self {
        Self {
            url,
            token,
            last_error: None,
            wake,
            socket: None,
            status: LinkStatus::Connecting,
            redial_at: Some(f64::NEG_INFINITY),
            fallback: Fallback::Never,
        }
    }

    /// True once the demo fallback is due: no socket has opened by its time.
    fn fallback_due(&mut self, now: f64) -> bool {
        match self.fallback {
            Fallback::After(wait) => {
                self.fallback = Fallback::At(now + wait);
                false
            }
            Fallback::At(at) => self.status != LinkStatus::Connected && now >= at,
            Fallback::Never => false,
        }
    }

    fn send(&mut self, message: &ClientMessage) -> bool {
        let (LinkStatus::Connected, Some((sender, _))) = (self.status, self.socket.as_mut()) else {
            log::warn!("not connected: {} dropped", message.kind());
            return false;
        };
        match serde_json::to_string(message) {
            Ok(text) => {
                sender.send(WsMessage::Text(text));
                true
            }
            Err(e) => {
                log::error!("cannot encode {}: {e}", message.kind());
                false
            }
        }
    }

    fn poll(&mut self, now: f64) -> Vec<Incoming> {
        let mut incoming = Vec::new();
        if self.redial_at.is_some_and(|at| now >= at) {
            self.dial(now, &mut incoming);
        }
        while let Some(event) = self.socket.as_ref().and_then(|(_, rx)| rx.try_recv()) {
            match event {
                WsEvent::Opened => {
                    log::info!("connected to {}", self.url);
                    self.last_error = None;
                    // A robot was here: losing it must show, not turn into a simulation.
                    self.fallback = Fallback::Never;
                    self.set_status(LinkStatus::Connected, &mut incoming);
                }
                WsEvent::Message(WsMessage::Text(text)) => incoming.push(parse_frame(&text)),
                WsEvent::Message(WsMessage::Binary(bytes)) => {
                    incoming.push(parse_binary_frame(&bytes));
                }
                WsEvent::Message(other) => log::debug!("ignoring a control frame: {other:?}"),
                WsEvent::Error(e) => {
                    log::warn!("connection to {}: {e}", self.url);
                    self.last_error = Some(e);
                    self.drop_socket(now, &mut incoming);
                }
                WsEvent::Closed => {
                    log::info!("connection to {} closed", self.url);
                    self.drop_socket(now, &mut incoming);
                }
            }
        }
        incoming
    }

    fn dial(&mut self, now: f64, incoming: &mut Vec<Incoming>) {
        self.redial_at = None;
        self.set_status(LinkStatus::Connecting, incoming);
        let wake = self.wake.clone();
        match ewebsock::connect_with_wakeup(&self.url, self.options(), move || wake()) {
            Ok(socket) => self.socket = Some(socket),
            Err(e) => {
                log::warn!("cannot connect to {}: {e}", self.url);
                self.last_error = Some(e);
                self.drop_socket(now, incoming);
            }
        }
    }

    /// The socket options: the token as a bearer header, where there is one (ewebsock ignores
    /// headers in the browser, where the cookie does the job).
    fn options(&self) -> ewebsock::Options {
        let mut options = ewebsock::Options::default();
        if let Some(token) = &self.token {
            options
                .additional_headers
                .push(("Authorization".to_owned(), format!("Bearer {token}")));
        }
        options
    }

    fn drop_socket(&mut self, now: f64, incoming: &mut Vec<Incoming>) {
        self.socket = None;
        self.redial_at = Some(now + RECONNECT_DELAY_S);
        self.set_status(LinkStatus::Disconnected, incoming);
    }

    fn set_status(&mut self, status: LinkStatus, incoming: &mut Vec<Incoming>) {
        if self.status != status {
            self.status = status;
            incoming.push(Incoming::Status(status));
        }
    }

    /// Seconds until the next dial or the demo fallback, whichever is sooner, while one is
    /// scheduled (so the UI can wake up for it).
    pub fn redial_in(&self, now: f64) -> Option<f64> {
        let fallback = match self.fallback {
            Fallback::At(at) => Some(at),
            Fallback::After(_) | Fallback::Never => None,
        };
        let next = match (self.redial_at, fallback) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        next.map(|at| (at - now).max(0.0))
    }
}

/// Checks a token for `--token` or `DELTA_TOKEN`: it goes into an HTTP header, so it must be
/// printable ASCII with no spaces (what `delta-server` issues). Returns it unchanged.
pub fn check_token(token: &str) -> Result<String, String> {
    if token.is_empty() {
        return Err("the token is empty".to_owned());
    }
    if !token.bytes().all(|b| b.is_ascii_graphic()) {
        return Err("a token is printable ASCII without spaces".to_owned());
    }
    Ok(token.to_owned())
}

/// True when `url` would send a token in the clear to another machine: `ws://` to a host that
/// is not this one (the server wants a token only off loopback, where `wss://` belongs).
pub fn exposes_token(url: &str) -> bool {
    let Some(rest) = url.strip_prefix("ws://") else {
        return false;
    };
    let authority = rest.split(['/', '?', '#']).next().unwrap_or_default();
    let host = match authority.strip_prefix('[') {
        Some(v6) => v6.split(']').next().unwrap_or_default(),
        None => authority.split(':').next().unwrap_or_default(),
    };
    !matches!(host, "localhost" | "::1") && !host.starts_with("127.")
}

/// Parses one server text frame. Unknown fields are ignored (the protocol only ever adds fields);
/// unknown or malformed frames are logged and reported as [`Incoming::Unreadable`], never fatal.
pub fn parse_frame(text: &str) -> Incoming {
    match serde_json::from_str::<ServerMessage>(text) {
        Ok(message) => Incoming::Message(Box::new(message)),
        Err(e) => {
            let kind = serde_json::from_str::<serde_json::Value>(text)
                .ok()
                .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_owned));
            match &kind {
                Some(kind) => log::warn!("ignoring a `{kind}` frame: {e}"),
                None => log::warn!("ignoring a frame that is not a tagged JSON object: {e}"),
            }
            Incoming::Unreadable {
                kind,
                error: e.to_string(),
            }
        }
    }
}

/// Parses one server binary frame (`?encoding=msgpack`: MessagePack with the JSON's fields), as
/// [`parse_frame`] does a text one.
pub fn parse_binary_frame(bytes: &[u8]) -> Incoming {
    match Encoding::Msgpack.decode(bytes) {
        Ok(message) => Incoming::Message(Box::new(message)),
        Err(e) => {
            log::warn!("ignoring a binary frame: {e}");
            Incoming::Unreadable {
                kind: None,
                error: e.to_string(),
            }
        }
    }
}

#[cfg(test)]
mod tests;
