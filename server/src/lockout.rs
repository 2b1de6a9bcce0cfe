//! Failed token checks, counted per peer: after [`MAX_FAILURES`] wrong tokens within
//! [`FAILURE_WINDOW`], the peer is locked out (429 with `Retry-After` on every route) for the
//! configured time, right token or not, so a 128-bit token cannot be guessed at the speed of the
//! network. Peers are IP addresses (an IPv6 peer by its /64, which one host usually owns whole).
//!
//! Bounded in memory: at most [`MAX_PEERS`] peers are tracked; an entry expires once its window and
//! its lock-out have passed, and when the table is full the entry that expires first makes room.

use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Wrong tokens a peer may show within [`FAILURE_WINDOW`] before it is locked out.
pub const MAX_FAILURES: u32 = 5;
/// Failures older than this are forgotten.
pub const FAILURE_WINDOW: Duration = Duration::from_secs(60);
/// The lock-out's length unless configured (`--token-lockout-s`).
pub const DEFAULT_LOCKOUT: Duration = Duration::from_secs(15);
/// Peers tracked at most.
pub const MAX_PEERS: usize = 4096;

/// A peer's record.
#[derive(Debug, Clone, Copy)]
struct Entry {
    failures: u32,
    /// The first failure of the current window.
    since: Instant,
    locked_until: Option<Instant>,
}

impl Entry {
    /// When this entry no longer says anything.
    fn expires(&self) -> Instant {
        let window = self.since + FAILURE_WINDOW;
        self.locked_until.map_or(window, |l| l.max(window))
    }
}

/// The per-peer record of failed token checks.
#[derive(Debug)]
pub struct Lockout {
    lockout: Duration,
    peers: Mutex<HashMap<IpAddr, Entry>>,
}

impl Default for Lockout {
    fn default() -> Self {
        Self::new(DEFAULT_LOCKOUT)
    }
}

/// The key a peer is tracked by: its IPv4 address, or its IPv6 /64.
fn peer_key(ip: IpAddr) -> IpAddr {
    match ip {
        IpAddr::V4(_) => ip,
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => {
                let bits = u128::from(v6) & !((1u128 << 64) - 1);
                IpAddr::V6(bits.into())
            }
        },
    }
}

impl Lockout {
    /// A record whose lock-outs last `lockout`.
    pub fn new(lockout: Duration) -> Self {
        Self {
            lockout,
            peers: Mutex::new(HashMap::new()),
        }
    }

    fn peers(&self) -> std::sync::MutexGuard<'_, HashMap<IpAddr, Entry>> {
        // A poisoned map is still a map: the worst a panic mid-update leaves is one stale count.
        self.peers
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// How long `ip` stays locked out from `now`, if it is.
    pub fn locked(&self, ip: IpAddr, now: Instant) -> Option<Duration> {
        let peers = self.peers();
        let until = peers.get(&peer_key(ip))?.locked_until?;
        (until > now).then(|| until - now)
    }

    /// Counts a wrong token from `ip`; returns the lock-out's length when this failure starts one.
    pub fn failed(&self, ip: IpAddr, now: Instant) -> Option<Duration> {
        let key = peer_key(ip);
        let mut peers = self.peers();
        if !peers.contains_key(&key) && peers.len() >= MAX_PEERS {
            peers.retain(|_, e| e.expires() > now);
            if peers.len() >= MAX_PEERS
                && let Some(first) = peers
                    .iter()
                    // Unlocked peers make room first, the one that would expire soonest.
                    .min_by_key(|(_, e)| (e.locked_until.is_some_and(|l| l > now), e.expires()))
                    .map(|(k, _)| *k)
            {
                peers.remove(&first);
            }
        }
        let entry = peers.entry(key).or_insert(Entry {
            failures: 0,
            since: now,
            locked_until: None,
        });
        if entry.locked_until.is_some_and(|l| l <= now) || entry.since + FAILURE_WINDOW <= now {
            // A lock-out served, or a window passed: a fresh count.
            *entry = Entry {
                failures: 0,
                since: now,
                locked_until: None,
            };
        }
        entry.failures += 1;
        if entry.failures >= MAX_FAILURES && entry.locked_until.is_none() {
            entry.locked_until = Some(now + self.lockout);
            return Some(self.lockout);
        }
        None
    }

    /// Peers tracked now (for tests of the bound).
    pub fn tracked(&self) -> usize {
        self.peers().len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(s: &str) -> IpAddr {
        s.parse().expect("ip")
    }

    #[test]
    fn locked_after_the_fifth_failure_for_the_lockout_only() {
        let l = Lockout::new(Duration::from_secs(10));
        let t0 = Instant::now();
        for _ in 1..MAX_FAILURES {
            assert_eq!(l.failed(ip("10.0.0.1"), t0), None);
            assert_eq!(l.locked(ip("10.0.0.1"), t0), None);
        }
        assert_eq!(l.failed(ip("10.0.0.1"), t0), Some(Duration::from_secs(10)));
        assert_eq!(
            l.locked(ip("10.0.0.1"), t0 + Duration::from_secs(4)),
            Some(Duration::from_secs(6))
        );
        assert_eq!(l.locked(ip("10.0.0.2"), t0), None, "another peer is not");
        let after = t0 + Duration::from_secs(10);
        assert_eq!(l.locked(ip("10.0.0.1"), after), None);
        // A served lock-out starts a fresh count.
        assert_eq!(l.failed(ip("10.0.0.1"), after), None);
    }

    #[test]
    fn failures_spread_wider_than_the_window_never_lock() {
        let l = Lockout::default();
        let mut t = Instant::now();
        for _ in 0..20 {
            assert_eq!(l.failed(ip("10.0.0.1"), t), None);
            t += FAILURE_WINDOW / (MAX_FAILURES - 1);
        }
    }

    #[test]
    fn ipv6_peers_are_their_64() {
        let l = Lockout::default();
        let t = Instant::now();
        for i in 0..MAX_FAILURES {
            l.failed(ip(&format!("2001:db8::{i}")), t);
        }
        assert!(l.locked(ip("2001:db8::ffff"), t).is_some());
        assert!(l.locked(ip("2001:db8:0:1::1"), t).is_none());
    }

    #[test]
    fn the_table_is_bounded() {
        let l = Lockout::default();
        let t = Instant::now();
        l.failed(ip("10.255.255.255"), t);
        for _ in 0..MAX_FAILURES - 1 {
            l.failed(ip("10.255.255.255"), t + Duration::from_millis(1));
        }
        for i in 0..(MAX_PEERS as u32 + 100) {
            l.failed(
                IpAddr::V4((0x0b00_0000 + i).into()),
                t + Duration::from_secs(1),
            );
        }
        assert_eq!(l.tracked(), MAX_PEERS);
        // A locked peer is kept while unlocked ones make room.
        assert!(
            l.locked(ip("10.255.255.255"), t + Duration::from_secs(2))
                .is_some()
        );
    }
}
