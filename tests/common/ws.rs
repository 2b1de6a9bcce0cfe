//! A blocking WebSocket client for the tests.

use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::Value;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

pub type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// Connects to `url` with extra request headers.
pub fn connect_with(url: &str, headers: &[(&str, &str)]) -> Result<Socket, tungstenite::Error> {
    let mut request = url.into_client_request()?;
    for (k, v) in headers {
        request.headers_mut().insert(
            tungstenite::http::HeaderName::from_bytes(k.as_bytes()).expect("header name"),
            tungstenite::http::HeaderValue::from_str(v).expect("header value"),
        );
    }
    let (socket, _) = tungstenite::connect(request)?;
    if let MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
    }
    Ok(socket)
}

/// This end's address (`127.0.0.1:PORT`), as the server lists the client.
pub fn local_addr(socket: &Socket) -> String {
    match socket.get_ref() {
        MaybeTlsStream::Plain(tcp) => tcp.local_addr().expect("local address").to_string(),
        _ => panic!("not a plain TCP WebSocket"),
    }
}

/// Connects to `url`.
pub fn connect(url: &str) -> Socket {
    connect_with(url, &[]).expect("connect")
}

/// The next frame, parsed: a text frame as JSON, a binary one (`?encoding=msgpack`) as MessagePack,
/// into the same value.
pub fn next(socket: &mut Socket) -> Value {
    loop {
        match socket.read().expect("read") {
            Message::Text(text) => return serde_json::from_str(&text).expect("JSON frame"),
            Message::Binary(bytes) => return rmp_serde::from_slice(&bytes).expect("MessagePack"),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("unexpected frame {other:?}"),
        }
    }
}

/// State frames until one for which `condition` holds, skipping every other frame; fails after
/// [`TIMEOUT`](super::TIMEOUT) saying `what` never came.
pub fn next_state_where(
    socket: &mut Socket,
    what: &str,
    condition: impl Fn(&Value) -> bool,
) -> Value {
    let deadline = Instant::now() + super::TIMEOUT;
    loop {
        let frame = next(socket);
        if frame["type"] == "state" && condition(&frame) {
            return frame;
        }
        assert!(
            Instant::now() < deadline,
            "no state frame with {what} in {:?}; the last frame: {frame}",
            super::TIMEOUT
        );
    }
}

/// Frames until one of type `kind`, skipping hello, state, dropped and trace frames.
pub fn next_of(socket: &mut Socket, kind: &str) -> Value {
    let start = Instant::now();
    loop {
        let frame = next(socket);
        if frame["type"] == kind {
            return frame;
        }
        assert!(
            ["state", "hello", "dropped", "trace"]
                .contains(&frame["type"].as_str().unwrap_or_default()),
            "unexpected {frame}"
        );
        assert!(start.elapsed() < Duration::from_secs(5), "no {kind} frame");
    }
}

/// Sends a text message.
pub fn send(socket: &mut Socket, message: &str) {
    socket.send(Message::text(message)).expect("send");
}
