//! `GET /ws[?hz=N][&encoding=json|msgpack]`: one WebSocket per client. The server sends a `hello`,
//! then `state` frames at the client's rate (default 60 Hz, at most the loop rate) from the shared
//! hub; the client sends the same commands as the REST API, each answered by an `ack` or an `error`
//! frame. Every server frame is JSON text, or with `encoding=msgpack` MessagePack binary with the
//! same fields (`delta_core::protocol::Encoding`); commands are JSON text either way. A refused or garbled message
//! never closes the connection; one over 16 KiB closes that connection only, with 1009. Commands are read while frames wait on the socket, so a client too
//! slow for its stream is still heard at once. A client too slow for its frames loses the oldest and
//! is told (`dropped`); one whose socket stays stalled is disconnected. On shutdown every client gets
//! a close frame.

use std::net::SocketAddr;
use std::task::Poll;
use std::time::Duration;

use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade, close_code};
use axum::extract::{ConnectInfo, Query, State as AppState};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use delta_core::protocol::{
    Ack, ClientMessage, CommandKind, Dropped, Encoding, ErrorFrame, Hello, ServerMessage,
    TraceBatch, TraceSample,
};
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use tokio::sync::broadcast::error::{RecvError, TryRecvError};
use tokio::sync::mpsc;

use crate::auth::SUBPROTOCOL_PREFIX;
use crate::clients::{COMMAND_BURST, COMMAND_RATE, ClientId, Who};
use crate::commands::{self, Reply};
use crate::shared::Shared;
use crate::streams::frame;

/// Largest message a client may send, bytes: commands are tiny.
pub const MAX_MESSAGE: usize = 16 * 1024;
/// Bytes read from a socket at a time. Small on purpose: tungstenite zero-fills this much of its
/// read buffer on every poll of the socket (128 KiB by default), and a client's socket is polled
/// for every frame sent to it, which at 50 clients × 1 kHz made the zero-filling a fifth of the
/// server's CPU. Commands are far smaller; a larger message just takes several reads.
const READ_CHUNK: usize = 4 * 1024;
/// A socket that takes longer than this to accept one frame is stalled, and is closed.
const STALL_TIMEOUT: Duration = Duration::from_secs(3);
/// How often trace batches go out.
const TRACE_EVERY: Duration = Duration::from_millis(33);
/// Replies waiting for the writer before the reader stops taking commands: more than a client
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
    upgrade: WebSocketUpgrade,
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
    // A browser that offered the token as a subprotocol needs it chosen back.
    let offered: Vec<String> = headers
        .get_all(axum::http::header::SEC_WEBSOCKET_PROTOCOL)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(',').map(|p| p.trim().to_owned()))
        .filter(|p| p.starts_with(SUBPROTOCOL_PREFIX))
        .collect();
    upgrade
        .protocols(offered)
        .max_message_size(MAX_MESSAGE)
        .max_frame_size(MAX_MESSAGE)
        .read_buffer_size(READ_CHUNK)
        .on_upgrade(move |socket| async move {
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

async fn serve(
    socket: WebSocket,
    shared: &Shared,
    who: &Who,
    authorised: bool,
    stream: Stream,
) -> Result<(), String> {
    let Who::Socket { id, .. } = *who else {
        return Ok(());
    };
    let (tx, rx) = socket.split();
    let (answers_tx, answers_rx) = mpsc::channel(ANSWERS_QUEUED);
    // The two halves run side by side in this task, so the client's commands are read, and reach
    // the loop, while its frames wait on a slow socket. One task did both in turn before: a
    // browser too slow for its stream filled its TCP receive buffer, the task sat in a frame's
    // write, read no command for seconds (a jog, or an e-stop, waited unread), and closed the socket
    // as stalled with the command still in it. Whichever half ends first ends both.
    tokio::select! {
        read = read_commands(rx, shared, who, authorised, answers_tx) => read,
        written = write_frames(tx, shared, id, stream, answers_rx) => written,
    }
}

/// What the reading half hands the writing half: the reply to a command, and whether the client
/// asked to start (true) or stop (false) its traces; or the close frame that ends a connection
/// whose client broke the protocol.
enum Answer {
    Reply {
        reply: ServerMessage,
        traces: Option<bool>,
    },
    Close(CloseFrame),
}

/// The close frame for a message the socket could not read. Over [`MAX_MESSAGE`] is 1009 (the
/// WebSocket library says so only in its error's text, "Space limit exceeded: Message too long");
/// anything else, a broken frame, is 1002.
fn close_for(error: &axum::Error) -> CloseFrame {
    let text = error.to_string();
    if text.contains("Space limit exceeded") || text.contains("too long") {
        CloseFrame {
            code: close_code::SIZE,
            reason: format!("a message may be at most {MAX_MESSAGE} bytes").into(),
        }
    } else {
        CloseFrame {
            code: close_code::PROTOCOL,
            reason: "unreadable frame".into(),
        }
    }
}

/// The reading half: runs each command as it arrives and queues its reply. A message it cannot
/// read (too big, or broken) ends this connection only, with a close frame that says why.
async fn read_commands(
    mut rx: SplitStream<WebSocket>,
    shared: &Shared,
    who: &Who,
    authorised: bool,
    answers: mpsc::Sender<Answer>,
) -> Result<(), String> {
    while let Some(incoming) = rx.next().await {
        let incoming = match incoming {
            Ok(incoming) => incoming,
            Err(e) => {
                // The writer sends the close frame and ends, which drops its receiver.
                if answers.send(Answer::Close(close_for(&e))).await.is_ok() {
                    answers.closed().await;
                }
                return Err(e.to_string());
            }
        };
        let answer = match incoming {
            Message::Text(body) => {
                let (reply, traces) = answer(shared, who, authorised, body.as_str()).await;
                Answer::Reply { reply, traces }
            }
            Message::Binary(_) => Answer::Reply {
                reply: error("binary frames are not accepted; send JSON text", None),
                traces: None,
            },
            Message::Close(_) => return Ok(()),
            Message::Ping(_) | Message::Pong(_) => continue,
        };
        // A full queue means the writer has been stuck on the socket for longer than a client
        // within its rate limit can fill it: this client's next commands wait.
        if answers.send(answer).await.is_err() {
            return Ok(());
        }
    }
    Ok(())
}

/// The writing half: the hello, then state frames, trace batches and the replies to commands.
async fn write_frames(
    mut tx: SplitSink<WebSocket, Message>,
    shared: &Shared,
    id: ClientId,
    stream: Stream,
    mut answers: mpsc::Receiver<Answer>,
) -> Result<(), String> {
    let encoding = stream.encoding;
    let mut frames = shared.hub.subscribe(stream.hz, encoding);
    let mut samples = stream.traces.then(|| shared.source.samples());
    let mut trace_ticker = tokio::time::interval(TRACE_EVERY);
    let mut shutdown_signal = shared.shutdown.clone();
    // Made once, not once a frame: a fresh `changed()` would register with, and on being dropped
    // unregister from, the shutdown signal every client shares, under its lock, each wake-up.
    let mut shutdown = std::pin::pin!(shutdown_signal.changed());
    // Reused from frame to frame.
    let mut burst = Vec::new();
    let mut dropped_total = 0u64;

    let hello = frame(&ServerMessage::Hello(Hello::clone(&shared.hello)), encoding);
    timed_send(&mut tx, hello).await?;
    loop {
        tokio::select! {
            _ = &mut shutdown => {
                let close = Message::Close(Some(CloseFrame { code: close_code::AWAY, reason: "server shutting down".into() }));
                let _ = tokio::time::timeout(Duration::from_millis(500), tx.send(close)).await;
                return Ok(());
            }
            received = frames.recv() => {
                // Every frame already waiting goes out with this one, in one write: a client that
                // fell behind catches up with one system call instead of one per frame.
                let mut next = received.map_err(Missed::from);
                loop {
                    match next {
                        Ok(f) => burst.push(f),
                        Err(Missed::Lagged(n)) => {
                            dropped_total += n;
                            shared.clients.dropped(id, n);
                            let notice = frame(&ServerMessage::Dropped(Dropped { frames: n, total: dropped_total }), encoding);
                            burst.push(notice);
                        }
                        Err(Missed::Empty) => break,
                        Err(Missed::Closed) => {
                            timed_send_all(&mut tx, &mut burst).await?;
                            return Ok(());
                        }
                    }
                    next = frames.try_recv().map_err(Missed::from);
                }
                timed_send_all(&mut tx, &mut burst).await?;
            },
            _ = trace_ticker.tick(), if samples.is_some() => {
                if let Some(batch) = samples.as_mut().map(drain) {
                    timed_send(&mut tx, frame(&ServerMessage::Trace(batch), encoding)).await?;
                }
            }
            answer = answers.recv() => match answer {
                None => return Ok(()),
                Some(Answer::Reply { reply, traces }) => {
                    if let Some(on) = traces {
                        samples = on.then(|| shared.source.samples());
                    }
                    timed_send(&mut tx, frame(&reply, encoding)).await?;
                }
                Some(Answer::Close(close)) => {
                    let _ = tokio::time::timeout(Duration::from_millis(500), tx.send(Message::Close(Some(close)))).await;
                    return Ok(());
                }
            }
        }
    }
}

/// Sends one frame, giving up on a socket that will not take it.
async fn timed_send<S>(tx: &mut S, message: Message) -> Result<(), String>
where
    S: futures_util::Sink<Message, Error = axum::Error> + Unpin,
{
    within_stall_timeout(tx.send(message)).await
}

/// Sends `messages` (leaving it empty) in one write, giving up on a socket that will not take them.
async fn timed_send_all<S>(tx: &mut S, messages: &mut Vec<Message>) -> Result<(), String>
where
    S: futures_util::Sink<Message, Error = axum::Error> + Unpin,
{
    within_stall_timeout(async {
        for message in messages.drain(..) {
            tx.feed(message).await?;
        }
        tx.flush().await
    })
    .await
}

/// Runs a send, closing the connection as stalled if it takes over [`STALL_TIMEOUT`]. The timer is
/// armed only for a send that does not finish at once: a socket with room takes a frame in its
/// first poll (nearly always), and a timer armed and cancelled for every frame, 50 000 a second at
/// 50 clients × 1 kHz, showed in the server's profile (timer-wheel locking, `drop_in_place<Timeout>`).
async fn within_stall_timeout(
    send: impl Future<Output = Result<(), axum::Error>>,
) -> Result<(), String> {
    let mut send = std::pin::pin!(send);
    let first = std::future::poll_fn(|cx| Poll::Ready(send.as_mut().poll(cx))).await;
    let sent = match first {
        Poll::Ready(sent) => sent,
        Poll::Pending => match tokio::time::timeout(STALL_TIMEOUT, send).await {
            Ok(sent) => sent,
            Err(_) => return Err("stalled: closing".into()),
        },
    };
    sent.map_err(|e| e.to_string())
}

/// What a broadcast receive gave instead of a frame, whether it waited or not.
enum Missed {
    /// This many frames were lost to this client.
    Lagged(u64),
    /// Nothing more is waiting.
    Empty,
    /// The stream ended.
    Closed,
}

impl From<RecvError> for Missed {
    fn from(e: RecvError) -> Self {
        match e {
            RecvError::Lagged(n) => Self::Lagged(n),
            RecvError::Closed => Self::Closed,
        }
    }
}

impl From<TryRecvError> for Missed {
    fn from(e: TryRecvError) -> Self {
        match e {
            TryRecvError::Lagged(n) => Self::Lagged(n),
            TryRecvError::Empty => Self::Empty,
            TryRecvError::Closed => Self::Closed,
        }
    }
}

/// Every sample waiting, as one trace batch.
fn drain(
    samples: &mut tokio::sync::broadcast::Receiver<std::sync::Arc<delta_core::protocol::State>>,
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
