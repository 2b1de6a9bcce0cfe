//! Who is connected and who may move the robot.
//!
//! Any number of viewers, one operator. While nobody holds control, any authorised client may command
//! the robot (a script on the bench just works). A client that claims control becomes the operator;
//! then commands from anyone else are refused, naming who holds control. A WebSocket operator holds
//! control for as long as its connection lives; an HTTP client gets a lease (send it back as
//! `X-Delta-Lease`) that lapses after a minute unused. The e-stop is always allowed to the operator
//! and to clients on this machine. Commands are rate-limited per client, in this shared registry
//! rather than per connection, so reconnecting does not reset the budget.
//!
//! A lease is a secret like the token: it is never logged or recorded, and its `Debug` is redacted.
//! Who sent a command is told by [`Clients::label`] (a claimed name, or a client id and address).

use std::collections::{BTreeMap, HashMap};
use std::net::{IpAddr, SocketAddr};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::auth;

/// A connected WebSocket client.
pub type ClientId = u64;

/// An HTTP lease unused for this long lapses.
const LEASE_IDLE: Duration = Duration::from_secs(60);
/// Commands per second a client may send, sustained.
pub const COMMAND_RATE: f64 = 200.0;
/// Commands a client may send in a burst.
pub const COMMAND_BURST: f64 = 100.0;

/// An HTTP client's hold on control, sent back as `X-Delta-Lease`. A secret: compared in constant
/// time, shown by `Debug` as `Lease(<redacted>)`, and read out only by [`Lease::reveal`].
#[derive(Clone)]
pub struct Lease(String);

impl Lease {
    /// A lease as a client presented it.
    pub fn new(text: impl Into<String>) -> Self {
        Self(text.into())
    }

    /// The secret itself, for the one reply that hands it to the client that claimed control.
    pub fn reveal(&self) -> &str {
        &self.0
    }
}

impl PartialEq for Lease {
    fn eq(&self, other: &Self) -> bool {
        auth::constant_time_eq(&self.0, &other.0)
    }
}

impl Eq for Lease {}

impl std::fmt::Debug for Lease {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Lease(<redacted>)")
    }
}

/// Who sent a command. Its `Display` names the connection (`client 3 (ADDR)`, `http client
/// (ADDR)`) and never shows a lease.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Who {
    /// A WebSocket connection.
    Socket {
        /// Its id.
        id: ClientId,
        /// Its peer address.
        addr: SocketAddr,
    },
    /// An HTTP request, with the lease it presented, if any.
    Http {
        /// Its peer address.
        addr: SocketAddr,
        /// The `X-Delta-Lease` header.
        lease: Option<Lease>,
    },
}

impl std::fmt::Display for Who {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Who::Socket { id, addr } => write!(f, "client {id} ({addr})"),
            Who::Http { addr, .. } => write!(f, "http client ({addr})"),
        }
    }
}

impl Who {
    fn addr(&self) -> SocketAddr {
        match self {
            Who::Socket { addr, .. } | Who::Http { addr, .. } => *addr,
        }
    }

    fn rate_key(&self) -> RateKey {
        match self {
            Who::Socket { id, .. } => RateKey::Socket(*id),
            Who::Http { addr, .. } => RateKey::Host(addr.ip()),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum RateKey {
    Socket(ClientId),
    Host(IpAddr),
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Holder {
    Socket(ClientId),
    Lease(Lease),
}

#[derive(Debug, Clone)]
struct Operator {
    holder: Holder,
    name: String,
    last_used: Instant,
}

#[derive(Debug, Clone)]
struct Entry {
    name: String,
    addr: SocketAddr,
    hz: f64,
    dropped: u64,
}

#[derive(Debug, Clone, Copy)]
struct Bucket {
    tokens: f64,
    at: Instant,
}

/// Why a client may not do what it asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    /// Someone else holds control.
    #[error("control is held by {holder}; ask them to release it")]
    Held {
        /// Their name.
        holder: String,
    },
    /// The client is not the operator (for release).
    #[error("you do not hold control")]
    NotHolder,
    /// Too many commands.
    #[error("too many commands: at most {rate} a second")]
    RateLimited {
        /// The limit.
        rate: f64,
    },
}

/// A connected client, for the metrics.
#[derive(Debug, Clone, Serialize)]
pub struct ClientInfo {
    /// Connection id.
    pub id: ClientId,
    /// Name (claimed, or made from the address).
    pub name: String,
    /// Peer address.
    pub addr: String,
    /// Stream rate, Hz.
    pub hz: f64,
    /// State frames dropped because it was too slow.
    pub dropped: u64,
    /// Holds control.
    pub operator: bool,
}

#[derive(Default)]
struct Inner {
    next: ClientId,
    connected: BTreeMap<ClientId, Entry>,
    operator: Option<Operator>,
    buckets: HashMap<RateKey, Bucket>,
}

/// The registry, shared by every handler.
#[derive(Default)]
pub struct Clients {
    inner: Mutex<Inner>,
}

impl Clients {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panic while holding this lock cannot leave it inconsistent (every update is a single
        // assignment), so a poisoned lock is still usable.
        self.inner
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Registers a WebSocket client streaming at `hz`.
    pub fn connect(&self, addr: SocketAddr, hz: f64) -> ClientId {
        let mut inner = self.lock();
        inner.next += 1;
        let id = inner.next;
        inner.connected.insert(
            id,
            Entry {
                name: Who::Socket { id, addr }.to_string(),
                addr,
                hz,
                dropped: 0,
            },
        );
        id
    }

    /// Forgets a client; true when it held control (which it no longer does).
    pub fn disconnect(&self, id: ClientId) -> bool {
        let mut inner = self.lock();
        inner.connected.remove(&id);
        inner.buckets.remove(&RateKey::Socket(id));
        let held = inner
            .operator
            .as_ref()
            .is_some_and(|o| o.holder == Holder::Socket(id));
        if held {
            inner.operator = None;
        }
        held
    }

    /// Counts frames dropped for slow clients: `(client, frames)` pairs, under one lock (the stream
    /// writer reports all of one state's drops at once).
    pub fn dropped(&self, drops: &[(ClientId, u64)]) {
        let mut inner = self.lock();
        for &(id, frames) in drops {
            if let Some(e) = inner.connected.get_mut(&id) {
                e.dropped += frames;
            }
        }
    }

    /// The operator's name, if anyone holds control.
    pub fn operator(&self) -> Option<String> {
        let mut inner = self.lock();
        expire(&mut inner);
        inner.operator.as_ref().map(|o| o.name.clone())
    }

    /// The name `who` goes by, for logs and recordings: the name it claimed control under while it
    /// holds control, else its connection's name (claimed, or its id and address). Never a lease.
    pub fn label(&self, who: &Who) -> String {
        let mut inner = self.lock();
        expire(&mut inner);
        if let Some(op) = inner.operator.as_ref().filter(|op| holds(op, who)) {
            return op.name.clone();
        }
        match who {
            Who::Socket { id, .. } => inner
                .connected
                .get(id)
                .map_or_else(|| who.to_string(), |e| e.name.clone()),
            Who::Http { .. } => who.to_string(),
        }
    }

    /// Everyone connected.
    pub fn list(&self) -> Vec<ClientInfo> {
        let inner = self.lock();
        let operator = inner.operator.as_ref().map(|o| o.holder.clone());
        inner
            .connected
            .iter()
            .map(|(&id, e)| ClientInfo {
                id,
                name: e.name.clone(),
                addr: e.addr.to_string(),
                hz: e.hz,
                dropped: e.dropped,
                operator: operator == Some(Holder::Socket(id)),
            })
            .collect()
    }

    /// Takes control for `who`; returns the lease an HTTP client must send back.
    pub fn claim(&self, who: &Who, name: Option<&str>) -> Result<Option<Lease>, Refusal> {
        let mut inner = self.lock();
        expire(&mut inner);
        if let Some(op) = &inner.operator
            && !holds(op, who)
        {
            return Err(Refusal::Held {
                holder: op.name.clone(),
            });
        }
        let (holder, lease) = match who {
            Who::Socket { id, .. } => (Holder::Socket(*id), None),
            Who::Http { lease: Some(l), .. }
                if inner
                    .operator
                    .as_ref()
                    .is_some_and(|o| o.holder == Holder::Lease(l.clone())) =>
            {
                (Holder::Lease(l.clone()), Some(l.clone()))
            }
            Who::Http { .. } => {
                let lease = Lease::new(
                    auth::random_token().unwrap_or_else(|_| format!("{:x}", rand_fallback())),
                );
                (Holder::Lease(lease.clone()), Some(lease))
            }
        };
        let default_name = match who {
            Who::Socket { id, .. } => inner
                .connected
                .get(id)
                .map_or_else(|| who.to_string(), |e| e.name.clone()),
            Who::Http { .. } => who.to_string(),
        };
        let name = name
            .map(str::trim)
            .filter(|n| !n.is_empty())
            .map_or(default_name, |n| n.chars().take(64).collect());
        if let Who::Socket { id, .. } = who
            && let Some(e) = inner.connected.get_mut(id)
        {
            e.name.clone_from(&name);
        }
        inner.operator = Some(Operator {
            holder,
            name,
            last_used: Instant::now(),
        });
        Ok(lease)
    }

    /// Gives control back.
    pub fn release(&self, who: &Who) -> Result<(), Refusal> {
        let mut inner = self.lock();
        expire(&mut inner);
        match &inner.operator {
            Some(op) if holds(op, who) => {
                inner.operator = None;
                Ok(())
            }
            Some(_) => Err(Refusal::NotHolder),
            None => Ok(()),
        }
    }

    /// Whether `who` may send a command now: the rate limit, then control (the e-stop is always
    /// allowed to the operator and to clients on this machine).
    pub fn permit(&self, who: &Who, estop: bool) -> Result<(), Refusal> {
        let mut inner = self.lock();
        let now = Instant::now();
        let bucket = inner.buckets.entry(who.rate_key()).or_insert(Bucket {
            tokens: COMMAND_BURST,
            at: now,
        });
        bucket.tokens =
            (bucket.tokens + COMMAND_RATE * (now - bucket.at).as_secs_f64()).min(COMMAND_BURST);
        bucket.at = now;
        if bucket.tokens < 1.0 {
            return Err(Refusal::RateLimited { rate: COMMAND_RATE });
        }
        bucket.tokens -= 1.0;
        expire(&mut inner);
        match &mut inner.operator {
            None => Ok(()),
            Some(op) if holds(op, who) => {
                op.last_used = now;
                Ok(())
            }
            Some(_) if estop && who.addr().ip().is_loopback() => Ok(()),
            Some(op) => Err(Refusal::Held {
                holder: op.name.clone(),
            }),
        }
    }
}

fn holds(op: &Operator, who: &Who) -> bool {
    match (&op.holder, who) {
        (Holder::Socket(a), Who::Socket { id, .. }) => a == id,
        (Holder::Lease(a), Who::Http { lease: Some(b), .. }) => a == b,
        _ => false,
    }
}

/// Lapses an HTTP lease left unused.
fn expire(inner: &mut Inner) {
    if inner
        .operator
        .as_ref()
        .is_some_and(|o| matches!(o.holder, Holder::Lease(_)) && o.last_used.elapsed() > LEASE_IDLE)
    {
        inner.operator = None;
    }
}

/// Only if the operating system's generator fails: a lease that is at least unique.
fn rand_fallback() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos())
}

#[cfg(test)]
mod tests;
