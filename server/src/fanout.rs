//! The stream writer's side of every client socket: each state frame is framed once
//! ([`crate::wsframe`]) and written to each client's socket with one non-blocking `send()`, from the
//! one task that serves the stream ([`crate::streams`]). No task wakes per client per frame, no
//! frame is formatted or copied per client: at 50 clients × 1 kHz that per-client work (a task
//! wake-up, a broadcast receive, a `select!`, a frame formatted and copied through a WebSocket
//! library per connection) was most of what the server spent above the kernel (docs/PERFORMANCE.md).
//!
//! A client's own task still reads its commands, and puts what it has to send (the hello, replies,
//! trace batches, pongs, a close frame) in its [`Outbox`]; the writer sends those between state
//! frames, never inside one. A client too slow for its frames loses the oldest of
//! [`FRAMES_BUFFERED`] and is told how many (`dropped`); one whose socket takes nothing for
//! [`STALL_TIMEOUT`] is closed. Nobody else, and never the control loop, waits for it.

use std::collections::VecDeque;
use std::io;
use std::pin::Pin;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::task::{Context, Poll, ready};
use std::time::{Duration, Instant};

use bytes::{Buf, Bytes};
use delta_core::protocol::{Dropped, Encoding, ServerMessage};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::TcpStream;
use tokio::sync::{Notify, oneshot};

use crate::clients::{ClientId, Clients};
use crate::wsframe::{self, Opcode};

/// State frames waiting for one client before the oldest are dropped for it.
pub const FRAMES_BUFFERED: usize = 16;
/// A socket that takes nothing for this long is stalled, and is closed.
pub const STALL_TIMEOUT: Duration = Duration::from_secs(3);
/// How long a closing client's last frames (its close frame) may take to go out.
const CLOSING_GRACE: Duration = Duration::from_millis(500);
/// How often the writer retries sockets that were full, while any is.
pub const RETRY_EVERY: Duration = Duration::from_millis(2);

/// `message` in `encoding` as one WebSocket frame: JSON text or MessagePack binary (our own types
/// always serialise). The serialised bytes become the frame's payload as they are.
pub fn encode(message: &ServerMessage, encoding: Encoding) -> Bytes {
    match encoding {
        Encoding::Json => wsframe::frame(
            Opcode::Text,
            serde_json::to_string(message).unwrap_or_default(),
        ),
        Encoding::Msgpack => wsframe::frame(Opcode::Binary, encoding.encode(message)),
    }
}

/// Frames a client's task has for its socket, besides the state frames.
pub struct Outbox {
    queue: Mutex<VecDeque<Bytes>>,
    /// Frames in `queue`: read without the lock on every state frame.
    queued: AtomicUsize,
    /// The client's task is done: send what is queued, then close.
    finished: AtomicBool,
    /// Wakes the stream's writer.
    writer: Arc<Notify>,
    /// Wakes the client's task when the writer has taken frames.
    room: Notify,
    /// Frames queued before [`Outbox::push_when_room`] waits.
    capacity: usize,
}

/// The outbox is over twice its capacity: the client sends faster than its socket takes.
#[derive(Debug)]
pub struct Overflow;

impl Outbox {
    /// An outbox of `capacity` frames whose pushes wake `writer`.
    pub fn new(writer: Arc<Notify>, capacity: usize) -> Arc<Self> {
        Arc::new(Self {
            queue: Mutex::new(VecDeque::new()),
            queued: AtomicUsize::new(0),
            finished: AtomicBool::new(false),
            writer,
            room: Notify::new(),
            capacity,
        })
    }

    fn lock(&self) -> MutexGuard<'_, VecDeque<Bytes>> {
        self.queue
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Queues `frame` at once (past the capacity, up to twice it).
    pub fn push(&self, frame: Bytes) -> Result<(), Overflow> {
        {
            let mut queue = self.lock();
            if queue.len() >= 2 * self.capacity {
                return Err(Overflow);
            }
            queue.push_back(frame);
            self.queued.store(queue.len(), Ordering::Release);
        }
        self.writer.notify_one();
        Ok(())
    }

    /// Queues `frame` once the queue is under its capacity: a client whose socket is stuck is held
    /// back here, not buffered without bound.
    pub async fn push_when_room(&self, frame: Bytes) {
        while self.queued.load(Ordering::Acquire) >= self.capacity {
            self.room.notified().await;
        }
        // Only this client's task pushes, and only it waits: the queue cannot have filled since.
        let _ = self.push(frame);
    }

    /// The client's task is done: the writer sends what is queued, then drops the socket.
    pub fn finish(&self) {
        self.finished.store(true, Ordering::Release);
        self.writer.notify_one();
    }

    fn pop(&self) -> Option<Bytes> {
        if self.queued.load(Ordering::Acquire) == 0 {
            return None;
        }
        let popped = {
            let mut queue = self.lock();
            let popped = queue.pop_front();
            self.queued.store(queue.len(), Ordering::Release);
            popped
        };
        self.room.notify_one();
        popped
    }

    fn clear(&self) {
        self.lock().clear();
        self.queued.store(0, Ordering::Release);
    }
}

/// The client's task's view of its socket, for the WebSocket library that reads its commands:
/// reads come from the socket, writes (pongs, the reply to a close) go through the outbox, whole,
/// so that they reach the socket between the writer's frames.
pub struct ClientIo {
    socket: Arc<TcpStream>,
    outbox: Arc<Outbox>,
}

impl ClientIo {
    /// Reading `socket`, writing into `outbox`.
    pub fn new(socket: Arc<TcpStream>, outbox: Arc<Outbox>) -> Self {
        Self { socket, outbox }
    }
}

impl AsyncRead for ClientIo {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        loop {
            ready!(self.socket.poll_read_ready(cx))?;
            match self.socket.try_read(buf.initialize_unfilled()) {
                Ok(n) => {
                    buf.advance(n);
                    return Poll::Ready(Ok(()));
                }
                // The readiness was stale: the next poll registers for the next.
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {}
                Err(e) => return Poll::Ready(Err(e)),
            }
        }
    }
}

impl AsyncWrite for ClientIo {
    fn poll_write(
        self: Pin<&mut Self>,
        _: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        // The library writes only whole frames it has laid out (it buffers, then flushes all).
        match self.outbox.push(Bytes::copy_from_slice(buf)) {
            Ok(()) => Poll::Ready(Ok(buf.len())),
            Err(Overflow) => Poll::Ready(Err(io::Error::other(
                "the client sends faster than its socket takes the replies",
            ))),
        }
    }

    fn poll_flush(self: Pin<&mut Self>, _: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }

    fn poll_shutdown(self: Pin<&mut Self>, _: &mut Context<'_>) -> Poll<io::Result<()>> {
        Poll::Ready(Ok(()))
    }
}

/// One client as the writer holds it.
pub struct Outlet {
    id: ClientId,
    socket: Arc<TcpStream>,
    outbox: Arc<Outbox>,
    /// Dropped with the outlet: tells the client's task its socket is closed.
    _gone: oneshot::Sender<()>,
    /// What is left of the frame being sent; empty when none is.
    in_flight: Bytes,
    /// State frames not yet sent, oldest first.
    backlog: VecDeque<Bytes>,
    /// State frames dropped since the client was last told, and in all.
    dropped: u64,
    dropped_total: u64,
    /// Since when the socket has taken no whole frame, while one waits.
    blocked_since: Option<Instant>,
    /// Since when the client's task has been done, or the server closing.
    closing_since: Option<Instant>,
}

/// What became of an outlet after a write.
#[derive(Debug, PartialEq, Eq)]
enum Flow {
    Open,
    Closed,
}

impl Outlet {
    /// Client `id`'s socket, with the outbox its task writes to; the receiver resolves when the
    /// writer is done with the socket.
    pub fn new(
        id: ClientId,
        socket: Arc<TcpStream>,
        outbox: Arc<Outbox>,
    ) -> (Self, oneshot::Receiver<()>) {
        let (gone, gone_rx) = oneshot::channel();
        let outlet = Self {
            id,
            socket,
            outbox,
            _gone: gone,
            in_flight: Bytes::new(),
            backlog: VecDeque::new(),
            dropped: 0,
            dropped_total: 0,
            blocked_since: None,
            closing_since: None,
        };
        (outlet, gone_rx)
    }

    /// Writes what is waiting, in order: the rest of a frame begun, the outbox, a `dropped`
    /// notice, then the state frames; until the socket is full or nothing waits.
    fn flush(&mut self, encoding: Encoding, now: Instant) -> Flow {
        let finished = self.outbox.finished.load(Ordering::Acquire);
        if finished && self.closing_since.is_none() {
            self.closing_since = Some(now);
            self.backlog.clear();
        }
        loop {
            if self.in_flight.is_empty() {
                let next = self.outbox.pop().or_else(|| {
                    if self.closing_since.is_some() {
                        None
                    } else if self.dropped > 0 {
                        let notice = Dropped {
                            frames: std::mem::take(&mut self.dropped),
                            total: self.dropped_total,
                        };
                        Some(encode(&ServerMessage::Dropped(notice), encoding))
                    } else {
                        self.backlog.pop_front()
                    }
                });
                match next {
                    Some(frame) => self.in_flight = frame,
                    None => {
                        self.blocked_since = None;
                        // Set only once the client's task is done (or the server closing).
                        return match self.closing_since {
                            Some(_) => Flow::Closed,
                            None => Flow::Open,
                        };
                    }
                }
            }
            match self.socket.try_write(&self.in_flight) {
                Ok(n) if n == self.in_flight.len() => {
                    self.in_flight.clear();
                    self.blocked_since = None;
                }
                Ok(n) => {
                    self.in_flight.advance(n);
                    return self.blocked(now);
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return self.blocked(now),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    tracing::debug!("client {}: socket closed: {e}", self.id);
                    return Flow::Closed;
                }
            }
        }
    }

    /// The socket is full: open unless it has been for too long (a closing client's last frames
    /// get [`CLOSING_GRACE`] from its close, any other frame [`STALL_TIMEOUT`]).
    fn blocked(&mut self, now: Instant) -> Flow {
        let since = *self.blocked_since.get_or_insert(now);
        let (start, limit) = match self.closing_since {
            Some(closing) => (closing, CLOSING_GRACE),
            None => (since, STALL_TIMEOUT),
        };
        if now.duration_since(start) < limit {
            return Flow::Open;
        }
        tracing::debug!("client {}: stalled: closing", self.id);
        Flow::Closed
    }

    /// Whether a write waits on a full socket.
    fn waiting(&self) -> bool {
        self.blocked_since.is_some()
    }
}

/// Every client of one stream.
pub struct Fanout {
    outlets: Vec<Outlet>,
    encoding: Encoding,
    clients: Arc<Clients>,
    /// The frames dropped per client in one [`Fanout::send`], for the registry in one lock: kept
    /// between calls for its allocation.
    drops: Vec<(ClientId, u64)>,
}

impl Fanout {
    /// No clients yet, streaming in `encoding`.
    pub fn new(encoding: Encoding, clients: Arc<Clients>) -> Self {
        Self {
            outlets: Vec::new(),
            encoding,
            clients,
            drops: Vec::new(),
        }
    }

    /// A new client: its hello is in its outbox already.
    pub fn add(&mut self, outlet: Outlet) {
        self.outlets.push(outlet);
        self.service();
    }

    /// One state frame to every client. The drops it makes (one frame at most per client) reach
    /// the client registry after the pass, in one call: one lock per state, not one per slow client.
    pub fn send(&mut self, frame: &Bytes) {
        self.send_at(frame, Instant::now());
    }

    /// [`Fanout::send`] at `now`: the stall's clock, which the tests set.
    fn send_at(&mut self, frame: &Bytes, now: Instant) {
        let (encoding, drops) = (self.encoding, &mut self.drops);
        drops.clear();
        self.outlets.retain_mut(|outlet| {
            if outlet.closing_since.is_none() {
                if outlet.backlog.len() >= FRAMES_BUFFERED {
                    outlet.backlog.pop_front();
                    outlet.dropped += 1;
                    outlet.dropped_total += 1;
                    drops.push((outlet.id, 1));
                }
                outlet.backlog.push_back(frame.clone());
            }
            outlet.flush(encoding, now) == Flow::Open
        });
        if !self.drops.is_empty() {
            self.clients.dropped(&self.drops);
        }
    }

    /// Sends what the clients' tasks queued and retries full sockets; closes those stalled or done.
    pub fn service(&mut self) {
        self.service_at(Instant::now());
    }

    /// [`Fanout::service`] at `now`.
    fn service_at(&mut self, now: Instant) {
        let encoding = self.encoding;
        self.outlets
            .retain_mut(|outlet| outlet.flush(encoding, now) == Flow::Open);
    }

    /// Whether any socket was full at the last write (the writer should retry soon).
    pub fn waiting(&self) -> bool {
        self.outlets.iter().any(Outlet::waiting)
    }

    /// Whether no client is left.
    pub fn is_empty(&self) -> bool {
        self.outlets.is_empty()
    }

    /// The server is shutting down: every client gets a close frame with `code` and `reason`
    /// after the frame it is in the middle of, within [`CLOSING_GRACE`]; then all are dropped.
    pub async fn close_all(&mut self, code: u16, reason: &str) {
        let now = Instant::now();
        for outlet in &mut self.outlets {
            outlet.backlog.clear();
            outlet.outbox.clear();
            let _ = outlet.outbox.push(wsframe::close(code, reason));
            outlet.outbox.finish();
            outlet.closing_since = Some(now);
        }
        while !self.outlets.is_empty() {
            self.service();
            if self.outlets.is_empty() {
                break;
            }
            tokio::time::sleep(RETRY_EVERY).await;
        }
    }
}

#[cfg(test)]
mod tests;
