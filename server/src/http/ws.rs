//! `GET /ws[?hz=N][&encoding=json|msgpack]`: one WebSocket per client. The server sends a `hello`,
//! then `state` frames at the client's rate (default 60 Hz, at most the loop rate) from the shared
//! hub; the client sends the same commands as the REST API, each answered by an `ack` or an `error`
//! frame. Every server frame is JSON text, or with `encoding=msgpack` MessagePack binary with the
//! same fields (`delta_core::protocol::Encoding`); commands are JSON text either way. A refused or garbled message
//! never closes the connection; one over 16 KiB closes that connection only, with 1009.
//!
//! The stream's writer ([`crate::fanout`]) writes the frames to the socket; the connection's own task
//! reads its commands and queues their replies (and trace batches) for the writer. So commands are
//! read while frames wait on the socket, and a client too slow for its stream is still heard at once.
//! A client too slow for its frames loses the oldest and is told (`dropped`); one whose socket stays
//! stalled is disconnected. On shutdown every client gets a close frame.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::{ConnectInfo, Query, State as AppState};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use delta_core::protocol::{
    Ack, ClientMessage, CommandKind, Encoding, ErrorFrame, Hello, ServerMessage, TraceBatch,
    TraceSample,
};
use futures_util::StreamExt;
use serde::Deserialize;
use tokio::sync::broadcast::error::TryRecvError;
use tokio_tungstenite::WebSocketStream;
use tungstenite::error::CapacityError;
use tungstenite::protocol::frame::coding::CloseCode;
use tungstenite::protocol::{Message, Role, WebSocketConfig};

use crate::auth::SUBPROTOCOL_PREFIX;
use crate::clients::{COMMAND_BURST, COMMAND_RATE, Who};
use crate::commands::{self, Reply};
use crate::fanout::{ClientIo, STALL_TIMEOUT, encode};
use crate::shared::Shared;
use crate::upgrade::{Upgrade, Upgraded};
use crate::wsframe;

/// Largest message a client may send, bytes: commands are tiny.
pub const MAX_MESSAGE: usize = 16 * 1024;
/// Bytes read from a socket at a time: commands are far smaller; a larger message just takes
/// several reads (and a large read buffer is zero-filled on every read).
const READ_CHUNK: usize = 4 * 1024;
/// How often trace batches go out.
const TRACE_EVERY: Duration = Duration::from_millis(33);
/// Frames waiting for the writer before the reader stops taking commands: more than a client
/// within its rate limit can send while a write waits the [`STALL_TIMEOUT`] out (a burst of 100,
/// then 200 a second: 700), so such a client is heard until its socket is given up. A client that
/// floods past the limit (each refusal is a reply too) is held back here.
const ANSWERS_QUEUED: usize = 1024;
const _: () =
    assert!(ANSWERS_QUEUED as f64 >= COMMAND_BURST + COMMAND_RATE * STALL_TIMEOUT.as_secs() as f64);

/// `?hz=`, `?traces=` and `?encoding=` (an unknown encoding is a 400 naming the ones there are).
#[derive(Debug, Deserialize)]
pub struct StreamQuery {
    hz: Option<f64>,
    #[serde(default)]
    traces: bool,
    #[serde(default)]
    encoding: Encoding,
}

/// How one connection's frames go out.
#[derive(Debug, Clone, Copy)]
struct Stream {
    hz: f64,
    traces: bool,
    encoding: Encoding,
}

/// The upgrade handler: checks the origin (on a private server the router's guard has checked the
/// token already).
pub async fn upgrade(
    upgrade: Upgrade,
    AppState(shared): AppState<Shared>,
    ConnectInfo(addr): ConnectInfo<SocketAddr>,
    headers: HeaderMap,
    Query(query): Query<StreamQuery>,
) -> Response {
    if !shared.access.origin_allowed(&headers) {
        return (
            StatusCode::FORBIDDEN,
            "this page's origin may not connect; see --allow-origin",
        )
            .into_response();
    }
    let authorised = shared.access.authorised(&headers);
    let hz = query.hz.unwrap_or(shared.stream_hz);
    if !(hz.is_finite() && (1.0..=shared.max_hz).contains(&hz)) {
        let message = format!(
            "hz = {hz} is outside the allowed range [1, {}]",
            shared.max_hz
        );
        return (StatusCode::UNPROCESSABLE_ENTITY, message).into_response();
    }
    // A browser that offered the token as a subprotocol needs it chosen back: the first it offered.
    let chosen = headers
        .get_all(axum::http::header::SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(',').map(|p| p.trim().to_owned()))
        .find(|p| p.starts_with(SUBPROTOCOL_PREFIX));
    upgrade.on_upgrade(chosen, move |socket| async move {
        let id = shared.clients.connect(addr, hz);
        let who = Who::Socket { id, addr };
        let stream = Stream {
            hz,
            traces: query.traces,
            encoding: query.encoding,
        };
        let outcome = serve(socket, &shared, &who, authorised, stream).await;
        if shared.clients.disconnect(id) {
            // The operator went away: stop any motion and hold.
            tracing::info!("operator {addr} disconnected: holding position");
            let _ = shared
                .source
                .submit(delta_core::supervisor::Command::Hold)
                .await;
        }
        if let Err(e) = outcome {
            tracing::debug!("websocket {addr} closed: {e}");
        }
    })
}

/// One connection: its socket joins the stream's writer, and this task reads the client's
/// commands and queues their replies and its trace batches, until the client leaves, breaks the
/// protocol, or the writer is done with the socket (stalled, failed, or the server shutting down).
async fn serve(
    upgraded: Upgraded,
    shared: &Shared,
    who: &Who,
    authorised: bool,
    stream: Stream,
) -> Result<(), String> {
    let Who::Socket { id, .. } = *who else {
        return Ok(());
    };
    let Upgraded {
        socket,
        read_ahead,
        slot: _slot,
    } = upgraded;
    let socket = Arc::new(socket);
    let encoding = stream.encoding;
    let hello = encode(&ServerMessage::Hello(Hello::clone(&shared.hello)), encoding);
    let joined = shared.hub.join(
        stream.hz,
        encoding,
        id,
        socket.clone(),
        hello,
        ANSWERS_QUEUED,
    );
    let outbox = joined.outbox;
    let mut gone = joined.gone;
    let config = WebSocketConfig::default()
        .max_message_size(Some(MAX_MESSAGE))
        .max_frame_size(Some(MAX_MESSAGE))
        .read_buffer_size(READ_CHUNK);
    let io = ClientIo::new(socket, outbox.clone());
    let mut rx =
        WebSocketStream::from_partially_read(io, read_ahead.to_vec(), Role::Server, Some(config))
            .await;
    let mut samples = stream.traces.then(|| shared.source.samples());
    let mut trace_ticker = tokio::time::interval(TRACE_EVERY);
    let ended = loop {
        tokio::select! {
            _ = &mut gone => break Ok(()),
            incoming = rx.next() => {
                let incoming = match incoming {
                    None => break Ok(()),
                    Some(Ok(incoming)) => incoming,
                    Some(Err(e)) => {
                        let (code, reason) = close_for(&e);
                        let _ = outbox.push(wsframe::close(code, &reason));
                        break Err(e.to_string());
                    }
                };
                let reply = match incoming {
                    Message::Text(body) => {
                        let (reply, traces) = answer(shared, who, authorised, body.as_str()).await;
                        if let Some(on) = traces {
                            samples = on.then(|| shared.source.samples());
                        }
                        reply
                    }
                    Message::Binary(_) => error("binary frames are not accepted; send JSON text", None),
                    // The library has queued its reply to the close.
                    Message::Close(_) => break Ok(()),
                    Message::Ping(_) | Message::Pong(_) | Message::Frame(_) => continue,
                };
                // A full outbox means the writer has been stuck on the socket for longer than a
                // client within its rate limit can fill it: this client's next commands wait.
                tokio::select! {
                    _ = &mut gone => break Ok(()),
                    () = outbox.push_when_room(encode(&reply, encoding)) => {}
                }
            }
            _ = trace_ticker.tick(), if samples.is_some() => {
                if let Some(batch) = samples.as_mut().map(drain) {
                    let _ = outbox.push(encode(&ServerMessage::Trace(batch), encoding));
                }
            }
        }
    };
    // The writer sends what is queued (a close frame, say), then closes the socket.
    outbox.finish();
    ended
}

/// The close frame for a message the socket could not read. Over [`MAX_MESSAGE`] is 1009;
/// anything else, a broken frame, is 1002.
fn close_for(error: &tungstenite::Error) -> (u16, String) {
    match error {
        tungstenite::Error::Capacity(CapacityError::MessageTooLong { .. }) => (
            CloseCode::Size.into(),
            format!("a message may be at most {MAX_MESSAGE} bytes"),
        ),
        _ => (CloseCode::Protocol.into(), "unreadable frame".into()),
    }
}

/// Every sample waiting, as one trace batch.
fn drain(
    samples: &mut tokio::sync::broadcast::Receiver<Arc<delta_core::protocol::State>>,
) -> TraceBatch {
    let mut batch = TraceBatch {
        samples: Vec::new(),
        lost: 0,
    };
    loop {
        match samples.try_recv() {
            Ok(state) => batch.samples.push(TraceSample::from(&*state)),
            Err(TryRecvError::Lagged(n)) => batch.lost += n,
            Err(TryRecvError::Empty | TryRecvError::Closed) => return batch,
        }
    }
}

fn error(message: impl Into<String>, command: Option<CommandKind>) -> ServerMessage {
    ServerMessage::Error(ErrorFrame {
        message: message.into(),
        command,
    })
}

/// Parses one client message, runs it, and builds the reply frame; also says whether the client
/// asked to start (true) or stop (false) traces.
async fn answer(
    shared: &Shared,
    who: &Who,
    authorised: bool,
    body: &str,
) -> (ServerMessage, Option<bool>) {
    let message: ClientMessage = match crate::json_body::parse(body.as_bytes()) {
        Ok(m) => m,
        Err(e) => return (error(e.message(), None), None),
    };
    if let ClientMessage::Traces(t) = &message {
        let ack = ServerMessage::Ack(Ack {
            command: CommandKind::Traces,
            target: shared.source.state().target,
            clamped: false,
        });
        return (ack, Some(t.enabled));
    }
    let reply = match commands::handle(shared, who, authorised, &message).await {
        Ok(Reply::Moved(outcome)) => ServerMessage::Ack(Ack {
            command: message.kind(),
            target: outcome.target.into(),
            clamped: outcome.clamped,
        }),
        Ok(_) => ServerMessage::Ack(Ack {
            command: message.kind(),
            target: shared.source.state().target,
            clamped: false,
        }),
        Err(e) => error(e.message(), Some(message.kind())),
    };
    (reply, None)
}
