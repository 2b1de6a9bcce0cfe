//! The stream writer over real loopback sockets (a `TcpListener` on 127.0.0.1:0, the writer on the
//! accepted side, a client on the other), each client reading what it gets through tungstenite as
//! a browser's library would. The writer's clock is the tests' (`send_at`, `service_at`): a stall
//! of [`STALL_TIMEOUT`] is a later instant passed in, not three seconds waited.

use std::net::SocketAddr;

use futures_util::StreamExt;
use tokio::io::AsyncReadExt;
use tokio::net::TcpListener;
use tokio_tungstenite::WebSocketStream;
use tungstenite::Message;
use tungstenite::protocol::Role;
use tungstenite::protocol::frame::coding::CloseCode;

use super::*;

/// A state frame's payload: 64 KiB, so that a socket fills in some tens of frames; its index first.
const STATE_BYTES: usize = 64 * 1024;

/// The writer's side of a fresh loopback connection, and the client's, with the client's address.
async fn pair() -> (Arc<TcpStream>, TcpStream, SocketAddr) {
    let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind");
    let at = listener.local_addr().expect("address");
    let (client, accepted) = tokio::join!(TcpStream::connect(at), listener.accept());
    let (server, addr) = accepted.expect("accept");
    (Arc::new(server), client.expect("connect"), addr)
}

/// Puts a new client on `fanout` writing to `socket`; its id, and the receiver that resolves once
/// the writer is done with the socket.
fn join(
    fanout: &mut Fanout,
    clients: &Clients,
    socket: Arc<TcpStream>,
    addr: SocketAddr,
) -> (ClientId, oneshot::Receiver<()>) {
    let id = clients.connect(addr, 60.0);
    let outbox = Outbox::new(Arc::new(Notify::new()), 8);
    let (outlet, gone) = Outlet::new(id, socket, outbox);
    fanout.add(outlet);
    (id, gone)
}

/// State frame `index`: a binary frame of [`STATE_BYTES`], the index in its first four bytes.
fn state(index: u32) -> Bytes {
    sized_state(index, STATE_BYTES)
}

/// State frame `index` of `len` bytes.
fn sized_state(index: u32, len: usize) -> Bytes {
    let mut payload = vec![0; len];
    payload[..4].copy_from_slice(&index.to_be_bytes());
    wsframe::frame(Opcode::Binary, payload)
}

/// Sends state frames from `next` on at `now` until a write waits on the full socket; returns the
/// index of the next frame.
fn fill(fanout: &mut Fanout, mut next: u32, now: Instant) -> u32 {
    while !fanout.waiting() {
        fanout.send_at(&state(next), now);
        next += 1;
        assert!(next < 10_000, "the socket never filled");
    }
    next
}

/// What a client read.
#[derive(Debug, PartialEq)]
enum Seen {
    State(u32),
    Dropped(Dropped),
}

fn seen(message: Message) -> Seen {
    match message {
        Message::Binary(b) => Seen::State(u32::from_be_bytes(b[..4].try_into().expect("an index"))),
        Message::Text(t) => {
            match serde_json::from_str::<ServerMessage>(&t).expect("a server message") {
                ServerMessage::Dropped(d) => Seen::Dropped(d),
                other => panic!("not a dropped notice: {other:?}"),
            }
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[tokio::test]
async fn a_client_that_does_not_read_keeps_its_newest_frames_and_is_told_how_many_it_lost() {
    let clients = Arc::new(Clients::default());
    let mut fanout = Fanout::new(Encoding::Json, clients.clone());
    let (server, client, addr) = pair().await;
    let (id, _gone) = join(&mut fanout, &clients, server.clone(), addr);
    let now = Instant::now();
    // The kernel's buffers take the first frames; the last of those is part written.
    let blocked = fill(&mut fanout, 0, now);
    const LOST: u32 = 5;
    let end = blocked + FRAMES_BUFFERED as u32 + LOST;
    for index in blocked..end {
        fanout.send_at(&state(index), now);
    }
    assert_eq!(
        fanout.outlets.len(),
        1,
        "not closed: it has not stalled yet"
    );
    assert_eq!(fanout.outlets[0].backlog.len(), FRAMES_BUFFERED);
    let registered = |clients: &Clients| {
        clients
            .list()
            .iter()
            .find(|c| c.id == id)
            .map(|c| c.dropped)
    };
    assert_eq!(registered(&clients), Some(u64::from(LOST)), "counted");

    // It reads again: the writer goes on as its socket takes more.
    let mut ws = WebSocketStream::from_raw_socket(client, Role::Client, None).await;
    let mut got = Vec::new();
    while got.last() != Some(&Seen::State(end - 1)) {
        tokio::select! {
            message = ws.next() => got.push(seen(message.expect("open").expect("a frame"))),
            ready = server.writable(), if fanout.waiting() => {
                ready.expect("writable");
                fanout.service_at(now);
            }
        }
    }
    // Every frame the socket had begun, whole; the notice; the FRAMES_BUFFERED newest.
    let mut expected: Vec<Seen> = (0..blocked).map(Seen::State).collect();
    expected.push(Seen::Dropped(Dropped {
        frames: LOST.into(),
        total: LOST.into(),
    }));
    expected.extend((blocked + LOST..end).map(Seen::State));
    assert_eq!(got, expected);
    assert!(!fanout.waiting());
}

#[tokio::test]
async fn a_socket_that_takes_nothing_for_the_stall_timeout_is_closed() {
    let clients = Arc::new(Clients::default());
    let mut fanout = Fanout::new(Encoding::Json, clients.clone());
    let (server, mut client, addr) = pair().await;
    let (_, gone) = join(&mut fanout, &clients, server, addr);
    let blocked_at = Instant::now();
    fill(&mut fanout, 0, blocked_at);
    fanout.service_at(blocked_at + STALL_TIMEOUT - Duration::from_millis(1));
    assert!(!fanout.is_empty(), "open until the stall timeout");
    fanout.service_at(blocked_at + STALL_TIMEOUT);
    assert!(fanout.is_empty(), "closed at the stall timeout");
    gone.await
        .expect_err("the writer is done with the socket (its outlet dropped)");
    // The client reads what was sent, then the end of the stream: the socket is closed.
    let mut rest = Vec::new();
    client
        .read_to_end(&mut rest)
        .await
        .expect("read to the end");
    assert!(rest.len() > STATE_BYTES, "{} bytes", rest.len());
}

#[tokio::test]
async fn on_shutdown_every_client_gets_a_close_frame_1001() {
    let clients = Arc::new(Clients::default());
    let mut fanout = Fanout::new(Encoding::Json, clients.clone());
    let mut readers = Vec::new();
    let mut gones = Vec::new();
    for _ in 0..3 {
        let (server, client, addr) = pair().await;
        gones.push(join(&mut fanout, &clients, server, addr).1);
        // Each reads its frames until the close frame.
        readers.push(tokio::spawn(async move {
            let mut ws = WebSocketStream::from_raw_socket(client, Role::Client, None).await;
            let mut states = 0;
            loop {
                match ws.next().await.expect("open").expect("a frame") {
                    Message::Close(frame) => return (states, frame),
                    other => {
                        assert_eq!(seen(other), Seen::State(states));
                        states += 1;
                    }
                }
            }
        }));
    }
    // Small frames: every socket takes them, and the close frame, at once (a blocked one would get
    // CLOSING_GRACE of the wall clock for its close frame).
    for index in 0..3 {
        fanout.send(&sized_state(index, 100));
    }
    assert!(!fanout.waiting());
    fanout.close_all(1001, "server shutting down").await;
    assert!(fanout.is_empty());
    for (reader, gone) in readers.into_iter().zip(gones) {
        let (states, close) = reader.await.expect("the reader");
        let close = close.expect("a code and a reason");
        assert_eq!(close.code, CloseCode::Away);
        assert_eq!(close.reason.as_str(), "server shutting down");
        assert_eq!(states, 3, "every state, then the close");
        gone.await.expect_err("done with the socket");
    }
}
