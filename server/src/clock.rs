//! The server's one wall clock: every `t_ns` it stamps (loop samples, recorded commands) and every
//! latency the bench measures against them come from here.

use std::time::{SystemTime, UNIX_EPOCH};

/// Wall-clock time, ns since the Unix epoch (0 before 1970; saturates in the year 2554).
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}
