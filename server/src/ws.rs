//! `GET /ws`: one WebSocket per client. The server sends a `hello`, then `state` frames at the stream
//! rate; the client sends the same commands as the REST API, each answered by an `ack` or an
//! `error` frame. A refused or garbled message never closes the connection.

use std::time::Duration;

use axum::extract::State as AppState;
use axum::extract::ws::{Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::response::Response;
use delta_core::protocol::{Ack, ClientMessage, ErrorFrame, Hello, ServerMessage, State};
use futures_util::{SinkExt, StreamExt};
use tokio::time::MissedTickBehavior;

use crate::api;
use crate::serve::Shared;

/// Largest message a client may send, bytes: commands are tiny.
pub const MAX_MESSAGE: usize = 16 * 1024;

/// The upgrade handler.
pub async fn upgrade(upgrade: WebSocketUpgrade, AppState(shared): AppState<Shared>) -> Response {
    upgrade
        .max_message_size(MAX_MESSAGE)
        .max_frame_size(MAX_MESSAGE)
        .on_upgrade(move |socket| async move {
            if let Err(e) = serve(socket, shared).await {
                tracing::debug!("websocket closed: {e}");
            }
        })
}

fn text(message: &ServerMessage) -> Message {
    // Serialising our own protocol types cannot fail: they hold only strings, numbers and enums.
    Message::Text(Utf8Bytes::from(
        serde_json::to_string(message).unwrap_or_default(),
    ))
}

async fn serve(socket: WebSocket, shared: Shared) -> Result<(), axum::Error> {
    let (mut tx, mut rx) = socket.split();
    tx.send(text(&ServerMessage::Hello(Hello::clone(&shared.hello))))
        .await?;

    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / shared.stream_hz));
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut last_seq = None;
    loop {
        tokio::select! {
            _ = ticker.tick() => {
                let state = shared.control.state();
                if last_seq != Some(state.seq) {
                    last_seq = Some(state.seq);
                    tx.send(text(&ServerMessage::State(State::clone(&state)))).await?;
                }
            }
            incoming = rx.next() => {
                let Some(incoming) = incoming else { return Ok(()) };
                let reply = match incoming? {
                    Message::Text(body) => answer(&shared, body.as_str()).await,
                    Message::Binary(_) => error("binary frames are not accepted; send JSON text", None),
                    Message::Close(_) => return Ok(()),
                    Message::Ping(_) | Message::Pong(_) => continue,
                };
                tx.send(text(&reply)).await?;
            }
        }
    }
}

fn error(message: impl Into<String>, command: Option<&str>) -> ServerMessage {
    ServerMessage::Error(ErrorFrame {
        message: message.into(),
        command: command.map(str::to_owned),
    })
}

/// Parses one client message, runs it, and builds the reply frame.
async fn answer(shared: &Shared, body: &str) -> ServerMessage {
    let message: ClientMessage = match crate::json_body::parse(body.as_bytes()) {
        Ok(m) => m,
        Err(e) => return error(e.message(), None),
    };
    match api::submit(shared, &message).await {
        Ok(outcome) => ServerMessage::Ack(Ack {
            command: message.kind().to_owned(),
            target: outcome.target.into(),
            clamped: outcome.clamped,
        }),
        Err(e) => error(e.message(), Some(message.kind())),
    }
}
