//! The accept loop: HTTP/1.1 connections, each served by hyper with two limits axum's own
//! `serve` does not set, so that no client can hold the server's sockets without limit:
//!
//! - **headers within [`HEADER_TIMEOUT`]** (10 s): a request whose headers are not complete by
//!   then (a slow or partial request, or a connection that sends nothing) is closed; so is a
//!   keep-alive connection idle that long between requests.
//! - **at most `--max-connections` open at once** ([`DEFAULT_MAX_CONNECTIONS`], 256): a connection
//!   past the cap is closed at once, unanswered. An upgraded WebSocket counts for as long as it
//!   lives: the slot travels with the socket.
//!
//! Every request carries its peer's address as axum's [`ConnectInfo`]. On shutdown the loop stops
//! accepting, asks every connection to finish its request and close, and waits for them.

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::ConnectInfo;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};
use tower::ServiceExt;

use crate::socket::Counted;

/// How long a request's headers may take to arrive.
pub const HEADER_TIMEOUT: Duration = Duration::from_secs(10);
/// Connections open at once unless configured (`--max-connections`): five times the 50 clients
/// the load tests and the bench run.
pub const DEFAULT_MAX_CONNECTIONS: usize = 256;

/// The accept loop's limits.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Connections open at once, WebSockets included.
    pub max_connections: usize,
    /// How long a request's headers may take.
    pub header_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_connections: DEFAULT_MAX_CONNECTIONS,
            header_timeout: HEADER_TIMEOUT,
        }
    }
}

/// Serves `app` on `listener` until `shutdown` completes, then lets the open connections finish.
pub async fn serve(
    listener: TcpListener,
    app: Router,
    limits: Limits,
    shutdown: impl Future<Output = ()>,
) {
    let slots = Arc::new(Semaphore::new(limits.max_connections));
    let (stop_tx, stop_rx) = watch::channel(false);
    // Every connection's task holds a clone of `alive`; all dropped means all are done.
    let (alive_tx, alive) = watch::channel(());
    let mut shutdown = std::pin::pin!(shutdown);
    // Connections closed for the cap since the last warning: a flood is told once every 10 s, not
    // once per connection (stderr is written on the runtime's threads).
    let (mut refused, mut warned) = (0u64, None::<std::time::Instant>);
    loop {
        let (tcp, addr) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                Err(e) => {
                    // Out of file descriptors, say: wait a moment rather than spin.
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let Ok(slot) = slots.clone().try_acquire_owned() else {
            drop(tcp);
            refused += 1;
            if warned.is_none_or(|w| w.elapsed() >= Duration::from_secs(10)) {
                tracing::warn!(
                    "{refused} connection(s) closed at once, the last from {addr}: {} are open \
                     already (--max-connections)",
                    limits.max_connections
                );
                (refused, warned) = (0, Some(std::time::Instant::now()));
            }
            continue;
        };
        // State frames are small and latency matters more than packet count.
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!("cannot set TCP_NODELAY: {e}");
        }
        let io = TokioIo::new(Counted::new(tcp, slot));
        let app = app.clone();
        let service = hyper::service::service_fn(move |mut request: hyper::Request<Incoming>| {
            request.extensions_mut().insert(ConnectInfo(addr));
            app.clone().oneshot(request)
        });
        let mut stop = stop_rx.clone();
        let alive = alive.clone();
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(TokioTimer::new())
                .header_read_timeout(limits.header_timeout);
            let mut connection =
                std::pin::pin!(builder.serve_connection(io, service).with_upgrades());
            tokio::select! {
                served = connection.as_mut() => {
                    if let Err(e) = served {
                        tracing::debug!("{addr}: connection ended: {e}");
                    }
                }
                _ = stop.changed() => {
                    connection.as_mut().graceful_shutdown();
                    let _ = connection.await;
                }
            }
            drop(alive);
        });
    }
    drop(listener);
    let _ = stop_tx.send(true);
    drop(alive);
    alive_tx.closed().await;
}
