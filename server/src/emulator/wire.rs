//! The serial line between the emulated board and the PC, in simulated time: each direction
//! carries baud/10 bytes a second (8N1), the board's frames wait in its UART's 128-byte transmit
//! ring as the firmware's do (`firmware/src/periph.c`: a `Telemetry` that finds no room is dropped,
//! an answer waits), the PC's bytes reach the board no faster than the line carries them, and a
//! share of the board's frames can have a bit flipped (`corrupt P`).

use std::collections::VecDeque;

use delta_core::board::Uart;
use delta_core::link::rates::bytes_per_second;
use delta_core::link::tamper::Corrupter;
use delta_core::link::{Decoder, Message, Telemetry};

/// The firmware's transmit ring: 128 bytes, of which 127 hold bytes.
pub const TX_RING: usize = 127;
/// Bytes from the PC held on the line before the board takes them: what the pty's own buffer is
/// not read for. Small, so the line's pace reaches the PC as a full port.
pub const RX_LINE: usize = 256;

/// A line's pace: whole bytes per interval of simulated time, the fraction carried over.
#[derive(Debug, Clone)]
pub struct Pace {
    bytes_per_second: f64,
    credit: f64,
}

impl Pace {
    /// At `baud`.
    pub fn new(baud: u32) -> Self {
        Self {
            bytes_per_second: bytes_per_second(baud),
            credit: 0.0,
        }
    }

    /// How many bytes the line carries in the next `dt` s.
    pub fn bytes(&mut self, dt: f64) -> usize {
        self.credit += self.bytes_per_second * dt;
        let whole = self.credit.floor();
        self.credit -= whole;
        whole as usize
    }

    /// Forgets the fraction (the line was idle).
    pub fn idle(&mut self) {
        self.credit = 0.0;
    }
}

/// The board's side of the line: its UART's transmit ring, what it sent (for `state`), and the
/// corruption of outgoing frames.
#[derive(Debug)]
pub struct BoardTx {
    ring: VecDeque<u8>,
    pace: Pace,
    /// The board's own frames as they enter the ring, before any corruption.
    watch: Decoder,
    last_telemetry: Option<Telemetry>,
    corrupter: Corrupter,
    /// Frames the board's UART had no room for.
    pub dropped: u64,
}

impl BoardTx {
    /// At `baud`; frames of protocol `version`; corruption chosen by `seed`.
    pub fn new(baud: u32, version: u8, seed: u64) -> Self {
        Self {
            ring: VecDeque::with_capacity(2 * TX_RING),
            pace: Pace::new(baud),
            watch: Decoder::with_version(version),
            last_telemetry: None,
            corrupter: Corrupter::new(seed),
            dropped: 0,
        }
    }

    /// The last telemetry the board sent.
    pub fn last_telemetry(&self) -> Option<&Telemetry> {
        self.last_telemetry.as_ref()
    }

    /// The share of frames to corrupt from now on.
    pub fn corrupt(&mut self, share: f64) {
        self.corrupter.set_share(share);
    }

    /// Frames corrupted so far.
    pub fn corrupted(&self) -> u64 {
        self.corrupter.corrupted()
    }

    /// The bytes the line carries out of the ring in the next `dt` s, appended to `out`.
    pub fn drain(&mut self, dt: f64, out: &mut Vec<u8>) {
        if self.ring.is_empty() {
            self.pace.idle();
            return;
        }
        let n = self.pace.bytes(dt).min(self.ring.len());
        out.extend(self.ring.drain(..n));
    }
}

impl Uart for BoardTx {
    fn write(&mut self, frame: &[u8], must: bool) -> bool {
        // An answer waits for room (the firmware's main loop spins until the ring drains); here it
        // goes in at once and the bytes after it wait instead: the same bytes in the same order.
        if !must && self.ring.len() + frame.len() > TX_RING {
            self.dropped += 1;
            return false;
        }
        for f in self.watch.feed(frame) {
            if let Ok(f) = f
                && let Message::Telemetry(t) = f.message
            {
                self.last_telemetry = Some(t);
            }
        }
        let mut bytes = frame.to_vec();
        self.corrupter.apply(&mut bytes);
        self.ring.extend(bytes);
        true
    }
}

/// The PC's side: its bytes on the line, reaching the board at the line's pace.
#[derive(Debug)]
pub struct PcTx {
    line: VecDeque<u8>,
    pace: Pace,
}

impl PcTx {
    /// At `baud`.
    pub fn new(baud: u32) -> Self {
        Self {
            line: VecDeque::with_capacity(RX_LINE),
            pace: Pace::new(baud),
        }
    }

    /// Room on the line for bytes read from the pty.
    pub fn room(&self) -> usize {
        RX_LINE.saturating_sub(self.line.len())
    }

    /// Bytes the PC wrote.
    pub fn push(&mut self, bytes: &[u8]) {
        self.line.extend(bytes);
    }

    /// Loses what is on the line (the cable was pulled, or the line went dead).
    pub fn clear(&mut self) {
        self.line.clear();
        self.pace.idle();
    }

    /// The bytes that reach the board in the next `dt` s.
    pub fn deliver(&mut self, dt: f64, out: &mut Vec<u8>) {
        if self.line.is_empty() {
            self.pace.idle();
            return;
        }
        let n = self.pace.bytes(dt).min(self.line.len());
        out.extend(self.line.drain(..n));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_carries_a_tenth_of_the_baud_rate_in_bytes() {
        let mut p = Pace::new(115_200);
        let n: usize = (0..10_000).map(|_| p.bytes(1e-4)).sum();
        assert_eq!(n, 11_520, "one second at 115 200 baud");
        let mut p = Pace::new(1_000_000);
        assert_eq!(p.bytes(1e-4), 10);
    }

    #[test]
    fn a_full_ring_drops_telemetry_but_not_answers() {
        let mut tx = BoardTx::new(115_200, 1, 1);
        let frame = [1u8; 44];
        assert!(tx.write(&frame, false));
        assert!(tx.write(&frame, false));
        assert!(!tx.write(&frame, false), "88 + 44 > 127");
        assert!(tx.write(&frame, true), "an answer waits instead");
        assert_eq!(tx.dropped, 1);
        let mut out = Vec::new();
        tx.drain(1e-3, &mut out);
        assert_eq!(out.len(), 11, "11.52 bytes a millisecond");
    }
}
