//! The board's receive path up to a whole encoded frame, as the firmware has it: the UART's
//! receive interrupt puts each byte in a 256-byte ring and counts the delimiters, the main loop
//! copies each complete frame out (at most `DL_MAX_ENCODED` = 75 bytes; a longer one is dropped and
//! counted) and hands it to `board_rx_frame` (`firmware/src/periph.c`, `main.c`).
//!
//! The main loop of this model takes every frame as soon as its delimiter arrives, so the ring
//! only ever holds the frame being received: 255 bytes of it without a delimiter fill the ring, and
//! the interrupt drops them and counts one frame lost, exactly as the firmware does when its main
//! loop keeps up. (Its other overflow, whole frames waiting while the ring fills, needs a main loop
//! slower than the link; here there is none, so `RX_OVERRUN` is never raised by the model itself:
//! a platform that loses bytes says so in [`super::Inputs::rx_overrun`].)

/// The longest encoded frame the board takes, delimiter excluded (`DL_MAX_ENCODED`): the largest
/// body of this version (74 bytes) plus COBS's one byte.
pub const MAX_ENCODED: usize = 75;

/// The UART ring's size in the firmware; it holds at most one byte less.
const RING: usize = 256;

/// What one received byte completed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Received {
    /// Nothing yet (or an empty frame: two delimiters in a row).
    Nothing,
    /// A frame's encoded bytes, without the delimiter: `frame()` holds them.
    Frame(usize),
    /// A frame longer than [`MAX_ENCODED`], dropped whole.
    Oversize,
}

/// The ring's partial frame.
#[derive(Debug, Clone)]
pub(crate) struct Receiver {
    buf: [u8; MAX_ENCODED],
    /// Bytes of the partial frame in the ring (only the first [`MAX_ENCODED`] are kept).
    pending: usize,
    /// Partial frames the full ring dropped, not yet counted by the board.
    junk: u8,
}

impl Receiver {
    pub(crate) fn new() -> Self {
        Self {
            buf: [0; MAX_ENCODED],
            pending: 0,
            junk: 0,
        }
    }

    /// One byte off the wire.
    pub(crate) fn push(&mut self, byte: u8) -> Received {
        if self.pending == RING - 1 {
            // The ring is full of one frame's bytes: the interrupt drops them (noise, no frame of
            // any version is this long) and counts it; this byte starts afresh.
            self.pending = 0;
            self.junk = self.junk.wrapping_add(1);
        }
        if byte != 0x00 {
            if let Some(slot) = self.buf.get_mut(self.pending) {
                *slot = byte;
            }
            self.pending += 1;
            return Received::Nothing;
        }
        let n = std::mem::take(&mut self.pending);
        match n {
            0 => Received::Nothing,
            n if n > MAX_ENCODED => Received::Oversize,
            n => Received::Frame(n),
        }
    }

    /// The encoded bytes of the frame [`Receiver::push`] just completed.
    pub(crate) fn frame(&self, len: usize) -> &[u8] {
        &self.buf[..len.min(MAX_ENCODED)]
    }

    /// Partial frames dropped by the full ring since the last call (`board_rx_dropped`).
    pub(crate) fn take_junk(&mut self) -> u8 {
        std::mem::take(&mut self.junk)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_end_at_delimiters_and_long_ones_are_dropped() {
        let mut r = Receiver::new();
        assert_eq!(r.push(0), Received::Nothing, "an empty frame");
        for b in [1u8, 2, 3] {
            assert_eq!(r.push(b), Received::Nothing);
        }
        assert_eq!(r.push(0), Received::Frame(3));
        assert_eq!(r.frame(3), &[1, 2, 3]);
        for _ in 0..MAX_ENCODED {
            r.push(7);
        }
        assert_eq!(r.push(0), Received::Frame(MAX_ENCODED), "75 bytes fit");
        for _ in 0..=MAX_ENCODED {
            r.push(7);
        }
        assert_eq!(r.push(0), Received::Oversize, "76 do not");
        assert_eq!(r.take_junk(), 0);
    }

    #[test]
    fn the_full_ring_drops_every_255_bytes_without_a_delimiter() {
        let mut r = Receiver::new();
        for _ in 0..600 {
            r.push(0x55);
        }
        // Bytes 256 and 511 found the ring full: two drops, 90 bytes left of the third run.
        assert_eq!(r.take_junk(), 2);
        assert_eq!(r.push(0), Received::Oversize);
        for _ in 0..255 {
            r.push(0x55);
        }
        assert_eq!(
            r.push(0),
            Received::Nothing,
            "the delimiter itself found it full"
        );
        assert_eq!(r.take_junk(), 1);
    }
}
