//! What the link's counters say: frames and bytes each way, frames dropped and why, the telemetry
//! rate on the board's own clock, the round trip of `Ping`, reconnections, and the corrupt-frame
//! window that decides a flood. The metrics (`GET /api/metrics`'s `link`) and the state's brief
//! [`LinkQuality`] are both read from here.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::driver::LinkQuality;
use crate::link::DecoderStats;

/// Round trips kept for the percentiles.
const RTT_SAMPLES: usize = 256;
/// Telemetry board times kept for the rate: over a second at 1 kHz.
const RATE_SAMPLES: usize = 1024;
/// The window the rate is measured over, µs of board time.
const RATE_WINDOW_US: u64 = 1_000_000;

/// The corrupt-frame flood: more than this share of the frames in [`FLOOD_WINDOW_US`] corrupt.
pub const FLOOD_SHARE: f64 = 0.25;
/// The flood's window, µs.
pub const FLOOD_WINDOW_US: u64 = 200_000;
/// Fewer frames than this in the window decide nothing (a link that is nearly silent is the link
/// timeout's business).
pub const FLOOD_MIN_FRAMES: u64 = 10;
const FLOOD_BUCKETS: usize = 10;
const FLOOD_BUCKET_US: u64 = FLOOD_WINDOW_US / FLOOD_BUCKETS as u64;

/// p50 and p99 of the round trip, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct RttPercentiles {
    /// Median, µs.
    pub p50: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// Round trips measured (of the last 256).
    pub samples: usize,
}

/// The link's figures (`GET /api/metrics` → `link`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct LinkMetrics {
    /// Valid frames received.
    pub frames_rx: u64,
    /// Frames sent.
    pub frames_tx: u64,
    /// Bytes received.
    pub bytes_rx: u64,
    /// Bytes sent.
    pub bytes_tx: u64,
    /// Frames dropped for a bad CRC.
    pub crc_errors: u64,
    /// Other frames dropped (COBS, size, version, type, length, field) plus frames lost whole (gaps
    /// in the board's sequence numbers).
    pub dropped: u64,
    /// Frames the server could not send (its queue full, or the port gone).
    pub tx_dropped: u64,
    /// Telemetry frames received per second of the board's clock, over the last second.
    pub telemetry_hz: f64,
    /// The rate the configuration asks for (`loop_hz / telemetry_divisor`).
    pub telemetry_expected_hz: f64,
    /// `Ping` → `Pong`, µs.
    pub rtt_us: RttPercentiles,
    /// Reconnections since start.
    pub reconnects: u64,
    /// Frames the board reported dropping (its `rx_errors`, unwrapped).
    pub board_rx_errors: u64,
}

/// The running counters.
#[derive(Debug, Clone)]
pub struct LinkStats {
    decoded: DecoderStats,
    /// Decoder counts of connections before the present one.
    earlier: DecoderStats,
    pub(crate) seq_lost: u64,
    pub(crate) frames_tx: u64,
    pub(crate) bytes_tx: u64,
    pub(crate) tx_dropped: u64,
    pub(crate) reconnects: u64,
    pub(crate) expected_hz: f64,
    board_rx_errors: u64,
    last_board_rx_errors: Option<u8>,
    rtt: [u32; RTT_SAMPLES],
    rtt_len: usize,
    rtt_next: usize,
    times: [u64; RATE_SAMPLES],
    times_len: usize,
    times_next: usize,
    /// The board clock unwrapped: the last raw value and the running total.
    clock: Option<(u32, u64)>,
    flood: [(u64, u64); FLOOD_BUCKETS],
    flood_bucket: u64,
}

impl Default for LinkStats {
    fn default() -> Self {
        Self {
            decoded: DecoderStats::default(),
            earlier: DecoderStats::default(),
            seq_lost: 0,
            frames_tx: 0,
            bytes_tx: 0,
            tx_dropped: 0,
            reconnects: 0,
            expected_hz: 0.0,
            board_rx_errors: 0,
            last_board_rx_errors: None,
            rtt: [0; RTT_SAMPLES],
            rtt_len: 0,
            rtt_next: 0,
            times: [0; RATE_SAMPLES],
            times_len: 0,
            times_next: 0,
            clock: None,
            flood: [(0, 0); FLOOD_BUCKETS],
            flood_bucket: 0,
        }
    }
}

fn add(a: &DecoderStats, b: &DecoderStats) -> DecoderStats {
    DecoderStats {
        bytes: a.bytes + b.bytes,
        frames: a.frames + b.frames,
        crc_errors: a.crc_errors + b.crc_errors,
        framing_errors: a.framing_errors + b.framing_errors,
        oversize: a.oversize + b.oversize,
        wrong_version: a.wrong_version + b.wrong_version,
        unknown_type: a.unknown_type + b.unknown_type,
        bad_length: a.bad_length + b.bad_length,
        invalid_field: a.invalid_field + b.invalid_field,
    }
}

impl LinkStats {
    /// The present decoder's counts.
    pub(crate) fn set_decoded(&mut self, stats: &DecoderStats) {
        self.decoded = *stats;
    }

    /// A new decoder starts (a new connection): keep what the old one counted.
    pub(crate) fn new_decoder(&mut self) {
        self.earlier = add(&self.earlier, &self.decoded);
        self.decoded = DecoderStats::default();
        self.clock = None;
        self.times_len = 0;
        self.last_board_rx_errors = None;
    }

    /// Every decoder count so far.
    pub fn decoder(&self) -> DecoderStats {
        add(&self.earlier, &self.decoded)
    }

    /// A telemetry frame at board time `board_us` (raw, wrapping) with the board's `rx_errors`.
    pub(crate) fn telemetry(&mut self, board_us: u32, rx_errors: u8) {
        let t = match self.clock {
            Some((raw, total)) => total + u64::from(board_us.wrapping_sub(raw)),
            None => 0,
        };
        self.clock = Some((board_us, t));
        self.times[self.times_next] = t;
        self.times_next = (self.times_next + 1) % RATE_SAMPLES;
        self.times_len = (self.times_len + 1).min(RATE_SAMPLES);
        if let Some(last) = self.last_board_rx_errors {
            self.board_rx_errors += u64::from(rx_errors.wrapping_sub(last));
        }
        self.last_board_rx_errors = Some(rx_errors);
    }

    /// The board's clock, unwrapped, µs since this connection's first telemetry.
    pub fn board_clock_us(&self) -> Option<u64> {
        self.clock.map(|(_, t)| t)
    }

    /// Telemetry per second of board time over the last second of it.
    pub fn telemetry_hz(&self) -> f64 {
        if self.times_len < 2 {
            return 0.0;
        }
        let newest = self.times[(self.times_next + RATE_SAMPLES - 1) % RATE_SAMPLES];
        let mut n = 0u64;
        let mut oldest = newest;
        for k in 0..self.times_len {
            let t = self.times[(self.times_next + RATE_SAMPLES - 1 - k) % RATE_SAMPLES];
            if newest - t > RATE_WINDOW_US {
                break;
            }
            oldest = t;
            n += 1;
        }
        if newest > oldest && n >= 2 {
            (n - 1) as f64 * 1e6 / (newest - oldest) as f64
        } else {
            0.0
        }
    }

    /// A round trip, µs.
    pub(crate) fn rtt(&mut self, us: u32) {
        self.rtt[self.rtt_next] = us;
        self.rtt_next = (self.rtt_next + 1) % RTT_SAMPLES;
        self.rtt_len = (self.rtt_len + 1).min(RTT_SAMPLES);
    }

    /// p50 and p99 of the kept round trips.
    pub fn rtt_percentiles(&self) -> RttPercentiles {
        let mut sorted = self.rtt;
        let kept = &mut sorted[..self.rtt_len];
        kept.sort_unstable();
        let at = |q: f64| {
            if kept.is_empty() {
                0.0
            } else {
                let i = ((kept.len() as f64 * q).ceil() as usize).clamp(1, kept.len()) - 1;
                f64::from(kept[i])
            }
        };
        RttPercentiles {
            p50: at(0.5),
            p99: at(0.99),
            samples: kept.len(),
        }
    }

    /// Forgets the round trips (before a measurement of its own).
    pub(crate) fn clear_rtt(&mut self) {
        self.rtt_len = 0;
        self.rtt_next = 0;
    }

    /// A frame (good or corrupt) at `now_us`, for the flood window; true while the window holds a
    /// flood.
    pub(crate) fn frame_for_flood(&mut self, now_us: u64, corrupt: bool) -> Option<(u64, u64)> {
        let bucket = now_us / FLOOD_BUCKET_US;
        let behind = bucket.saturating_sub(self.flood_bucket);
        for k in 0..behind.min(FLOOD_BUCKETS as u64) {
            let i = ((self.flood_bucket + 1 + k) % FLOOD_BUCKETS as u64) as usize;
            self.flood[i] = (0, 0);
        }
        self.flood_bucket = self.flood_bucket.max(bucket);
        let slot = &mut self.flood[(bucket % FLOOD_BUCKETS as u64) as usize];
        slot.0 += 1;
        slot.1 += u64::from(corrupt);
        let (frames, bad) = self
            .flood
            .iter()
            .fold((0, 0), |(f, b), (x, y)| (f + x, b + y));
        (frames >= FLOOD_MIN_FRAMES && bad as f64 > FLOOD_SHARE * frames as f64)
            .then_some((bad, frames))
    }

    /// The figures.
    pub fn metrics(&self) -> LinkMetrics {
        let d = self.decoder();
        LinkMetrics {
            frames_rx: d.frames,
            frames_tx: self.frames_tx,
            bytes_rx: d.bytes,
            bytes_tx: self.bytes_tx,
            crc_errors: d.crc_errors,
            dropped: d.dropped() - d.crc_errors + self.seq_lost,
            tx_dropped: self.tx_dropped,
            telemetry_hz: self.telemetry_hz(),
            telemetry_expected_hz: self.expected_hz,
            rtt_us: self.rtt_percentiles(),
            reconnects: self.reconnects,
            board_rx_errors: self.board_rx_errors,
        }
    }

    /// The figures in brief; `degraded` when the rate is below 90% of what was asked, or the link
    /// is down (`up` false).
    pub fn quality(&self, up: bool) -> LinkQuality {
        let m = self.metrics();
        let slow = m.telemetry_expected_hz > 0.0 && m.telemetry_hz < 0.9 * m.telemetry_expected_hz;
        LinkQuality {
            telemetry_hz: (m.telemetry_hz * 10.0).round() / 10.0,
            crc_errors: m.crc_errors,
            dropped: m.dropped,
            reconnects: m.reconnects,
            degraded: !up || slow,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_is_counted_on_the_boards_clock_across_its_wrap() {
        let mut s = LinkStats::default();
        let start = u32::MAX - 500_000;
        for k in 0..1500u32 {
            s.telemetry(start.wrapping_add(2000 * k), 0);
        }
        assert!(
            (s.telemetry_hz() - 500.0).abs() < 0.5,
            "{}",
            s.telemetry_hz()
        );
    }

    #[test]
    fn percentiles_of_the_round_trip() {
        let mut s = LinkStats::default();
        for us in 1..=100 {
            s.rtt(us);
        }
        let p = s.rtt_percentiles();
        assert_eq!((p.p50, p.p99, p.samples), (50.0, 99.0, 100));
    }

    #[test]
    fn a_flood_is_a_quarter_of_the_frames_in_200ms() {
        let mut s = LinkStats::default();
        // 5% corrupt at 500 Hz: never a flood.
        for k in 0..5000u64 {
            assert_eq!(s.frame_for_flood(k * 2000, k % 20 == 0), None, "frame {k}");
        }
        // Then half of them: a flood within the window.
        let t0 = 5000 * 2000;
        let flooded = (0..100u64).find(|k| s.frame_for_flood(t0 + k * 2000, k % 2 == 0).is_some());
        assert!(flooded.is_some_and(|k| k < 100), "{flooded:?}");
    }
}
