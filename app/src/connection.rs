//! The link to `delta-server`: one WebSocket (ewebsock, native and browser alike) that reconnects
//! on its own, or an offline outbox for tests and snapshots.
//!
//! The UI never talks to the socket directly. It hands [`ClientMessage`]s to [`Connection::send`]
//! and takes parsed [`Incoming`] frames from [`Connection::poll`]; the [`Connection::Offline`]
//! variant keeps what would have been sent, so tests can check the exact commands a click produces.

use delta_core::protocol::{ClientMessage, ServerMessage};
use ewebsock::{WsEvent, WsMessage, WsReceiver, WsSender};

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
}

impl LinkStatus {
    /// One word for people, also the suffix of the browser tab title.
    pub fn label(self) -> &'static str {
        match self {
            LinkStatus::Connecting => "connecting",
            LinkStatus::Connected => "connected",
            LinkStatus::Disconnected => "disconnected",
            LinkStatus::Offline => "offline",
        }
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

    /// No server: sent commands are kept for inspection.
    pub fn offline() -> Self {
        Connection::Offline { outbox: Vec::new() }
    }

    /// The current status.
    pub fn status(&self) -> LinkStatus {
        match self {
            Connection::Live(live) => live.status,
            Connection::Offline { .. } => LinkStatus::Offline,
        }
    }

    /// The server URL, when there is one.
    pub fn url(&self) -> Option<&str> {
        match self {
            Connection::Live(live) => Some(&live.url),
            Connection::Offline { .. } => None,
        }
    }

    /// Sends `message`. Returns false when it could not go out (not connected): commands are
    /// dropped rather than queued, so a stale jog never moves the robot after a reconnect.
    pub fn send(&mut self, message: ClientMessage) -> bool {
        match self {
            Connection::Live(live) => live.send(&message),
            Connection::Offline { outbox } => {
                outbox.push(message);
                true
            }
        }
    }

    /// What would have been sent, for an offline connection; empty for a live one.
    pub fn outbox(&self) -> &[ClientMessage] {
        match self {
            Connection::Live(_) => &[],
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

    /// True for a connection to a server (as opposed to the offline stand-in).
    pub fn is_live(&self) -> bool {
        matches!(self, Connection::Live(_))
    }

    /// Drains socket events and (re)dials when due. `now` is any monotonic clock in seconds
    /// (egui's input time). Never blocks.
    pub fn poll(&mut self, now: f64) -> Vec<Incoming> {
        match self {
            Connection::Live(live) => live.poll(now),
            Connection::Offline { .. } => Vec::new(),
        }
    }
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
                    self.set_status(LinkStatus::Connected, &mut incoming);
                }
                WsEvent::Message(WsMessage::Text(text)) => incoming.push(parse_frame(&text)),
                WsEvent::Message(other) => log::debug!("ignoring a non-text frame: {other:?}"),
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

    /// Seconds until the next dial, while one is scheduled (so the UI can wake up for it).
    pub fn redial_in(&self, now: f64) -> Option<f64> {
        self.redial_at.map(|at| (at - now).max(0.0))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_frames_are_dropped() {
        for bad in [
            "",
            "nope",
            "{}",
            r#"{"type":"fly"}"#,
            r#"{"type":"state","seq":"x"}"#,
            "[1,2]",
        ] {
            assert!(
                matches!(parse_frame(bad), Incoming::Unreadable { .. }),
                "{bad}"
            );
        }
    }

    #[test]
    fn unknown_fields_are_ignored() {
        let frame = r#"{"type":"ack","command":"jog","target":[0,0,0.16],"clamped":false,"new":1}"#;
        let Incoming::Message(message) = parse_frame(frame) else {
            panic!("refused")
        };
        assert!(matches!(*message, ServerMessage::Ack(_)));
        let Incoming::Unreadable { kind, .. } = parse_frame(r#"{"type":"fly"}"#) else {
            panic!("read")
        };
        assert_eq!(kind.as_deref(), Some("fly"));
    }

    #[test]
    fn offline_keeps_what_is_sent() {
        let mut c = Connection::offline();
        assert!(c.send(ClientMessage::Home));
        assert_eq!(c.outbox(), [ClientMessage::Home]);
        assert_eq!(c.status(), LinkStatus::Offline);
        assert!(c.poll(0.0).is_empty());
    }

    #[test]
    fn titles_are_exact() {
        assert_eq!(LinkStatus::Connected.title(), "delta-teleop: connected");
        assert_eq!(LinkStatus::Connecting.title(), "delta-teleop: connecting");
        assert_eq!(
            LinkStatus::Disconnected.title(),
            "delta-teleop: disconnected"
        );
    }

    #[test]
    fn tokens_must_fit_a_header() {
        assert_eq!(check_token("s3cret-_.~"), Ok("s3cret-_.~".to_owned()));
        for bad in ["", "two words", "line\nbreak", "tab\t", "naïve"] {
            assert!(check_token(bad).is_err(), "{bad:?}");
        }
        let live = Live::new(
            "ws://x/ws".into(),
            Some("abc".into()),
            std::sync::Arc::new(|| {}),
        );
        assert_eq!(
            live.options().additional_headers,
            [("Authorization".to_owned(), "Bearer abc".to_owned())]
        );
        assert!(exposes_token("ws://10.0.0.2:8080/ws"));
        assert!(exposes_token("ws://robot.local/ws"));
        for safe in [
            "ws://127.0.0.1:8080/ws",
            "ws://localhost/ws",
            "ws://[::1]:8080/ws",
            "wss://robot.example/ws",
        ] {
            assert!(!exposes_token(safe), "{safe}");
        }
    }

    #[test]
    fn a_refused_dial_schedules_a_retry() {
        // Port 9 (discard) on localhost: nothing listens, so the dial fails fast.
        let mut c = Connection::live("ws://127.0.0.1:9/ws", || {});
        let mut seen = Vec::new();
        for i in 0..200 {
            seen.extend(c.poll(f64::from(i) * 0.01));
            if c.status() == LinkStatus::Disconnected {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert!(
            seen.contains(&Incoming::Status(LinkStatus::Disconnected)),
            "{seen:?}"
        );
        let Connection::Live(live) = &c else {
            unreachable!()
        };
        assert!(live.redial_in(0.0).is_some());
        assert!(c.last_error().is_some(), "the panel can say why");
        assert!(
            !c.send(ClientMessage::Home),
            "nothing goes out while disconnected"
        );
    }
}
