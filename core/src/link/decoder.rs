//! The streaming decoder: bytes in as a serial port delivers them, in chunks of any size, frames out.
//!
//! It holds at most one partial frame in a fixed buffer. A 0x00 ends a frame; an empty frame (two
//! delimiters in a row, as a sender may send to flush a peer's partial frame) is skipped. A frame that
//! outgrows the buffer is discarded up to the next delimiter and reported once there. Every frame
//! that fails a check is reported and counted by kind, and the decoder is back in step at the next
//! delimiter, whatever came before.

use super::LINK_VERSION;
use super::cobs;
use super::error::LinkError;
use super::frame::{DELIMITER, Frame, decode_body};

/// The longest encoded frame accepted, bytes (delimiter excluded): one whole COBS block, so that
/// frames of a future version with larger payloads still reach the version check, and are reported
/// as [`LinkError::WrongVersion`] rather than as noise.
pub const DECODER_CAPACITY: usize = 255;

/// What the decoder has seen, counted since it was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DecoderStats {
    /// Bytes fed in, delimiters included.
    pub bytes: u64,
    /// Frames decoded and accepted.
    pub frames: u64,
    /// Frames with a CRC mismatch.
    pub crc_errors: u64,
    /// Frames that were not valid COBS, or too short for a header and CRC.
    pub framing_errors: u64,
    /// Frames longer than [`DECODER_CAPACITY`].
    pub oversize: u64,
    /// Intact frames of another protocol version.
    pub wrong_version: u64,
    /// Intact frames of an unknown type.
    pub unknown_type: u64,
    /// Intact frames whose payload is not their type's size.
    pub bad_length: u64,
    /// Intact frames with an undefined field value.
    pub invalid_field: u64,
}

impl DecoderStats {
    /// Every frame that was not accepted.
    pub fn dropped(&self) -> u64 {
        self.crc_errors
            + self.framing_errors
            + self.oversize
            + self.wrong_version
            + self.unknown_type
            + self.bad_length
            + self.invalid_field
    }

    fn record(&mut self, result: &Result<Frame, LinkError>) {
        let counter = match result {
            Ok(_) => &mut self.frames,
            Err(LinkError::Crc { .. }) => &mut self.crc_errors,
            Err(LinkError::Oversize { .. }) => &mut self.oversize,
            Err(LinkError::WrongVersion { .. }) => &mut self.wrong_version,
            Err(LinkError::UnknownType { .. }) => &mut self.unknown_type,
            Err(LinkError::BadLength { .. }) => &mut self.bad_length,
            Err(LinkError::InvalidField { .. }) => &mut self.invalid_field,
            Err(_) => &mut self.framing_errors,
        };
        *counter += 1;
    }
}

/// Turns a byte stream into frames.
#[derive(Debug, Clone)]
pub struct Decoder {
    version: u8,
    buf: [u8; DECODER_CAPACITY],
    len: usize,
    /// Bytes of the frame being discarded for its length (0: none).
    overflow: usize,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder that accepts frames of [`LINK_VERSION`].
    pub fn new() -> Self {
        Self::with_version(LINK_VERSION)
    }

    /// A decoder that accepts frames of another version (the emulator's `--protocol-version`).
    pub fn with_version(version: u8) -> Self {
        Self {
            version,
            buf: [0; DECODER_CAPACITY],
            len: 0,
            overflow: 0,
            stats: DecoderStats::default(),
        }
    }

    /// The counters.
    pub fn stats(&self) -> &DecoderStats {
        &self.stats
    }

    /// Bytes of the partial frame it holds.
    pub fn pending(&self) -> usize {
        self.len.max(self.overflow)
    }

    /// Forgets the partial frame (after a reconnect); the counters stay.
    pub fn clear(&mut self) {
        self.len = 0;
        self.overflow = 0;
    }

    /// Feeds one byte; at a delimiter, returns the frame it ended (or why it was refused).
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, LinkError>> {
        self.stats.bytes += 1;
        if byte != DELIMITER {
            if self.overflow > 0 {
                self.overflow = self.overflow.saturating_add(1);
            } else if let Some(slot) = self.buf.get_mut(self.len) {
                *slot = byte;
                self.len += 1;
            } else {
                self.overflow = self.len + 1;
                self.len = 0;
            }
            return None;
        }
        let (len, overflow) = (self.len, self.overflow);
        self.clear();
        let result = if overflow > 0 {
            Err(LinkError::Oversize {
                len: overflow,
                max: DECODER_CAPACITY,
            })
        } else if len == 0 {
            return None;
        } else {
            let mut body = [0u8; DECODER_CAPACITY];
            match cobs::decode(&self.buf[..len], &mut body) {
                Ok(n) => decode_body(&body[..n], self.version),
                Err(_) => Err(LinkError::Cobs { len }),
            }
        };
        self.stats.record(&result);
        Some(result)
    }

    /// Feeds a chunk; the iterator yields each frame the chunk completes. Bytes are consumed only as
    /// the iterator advances: drain it.
    #[must_use = "bytes are decoded only as the iterator is advanced"]
    pub fn feed<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> Frames<'d, 'b> {
        Frames {
            decoder: self,
            bytes,
        }
    }
}

/// The frames a chunk completes ([`Decoder::feed`]).
#[derive(Debug)]
pub struct Frames<'d, 'b> {
    decoder: &'d mut Decoder,
    bytes: &'b [u8],
}

impl Iterator for Frames<'_, '_> {
    type Item = Result<Frame, LinkError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some((&byte, rest)) = self.bytes.split_first() {
            self.bytes = rest;
            if let Some(result) = self.decoder.push(byte) {
                return Some(result);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::command::Ping;
    use crate::link::frame::encode;
    use crate::link::message::Message;

    fn ping(t: u32) -> Message {
        Message::Ping(Ping { host_time_us: t })
    }

    #[test]
    fn one_byte_at_a_time() {
        let wire = encode(LINK_VERSION, 9, &ping(42));
        let mut d = Decoder::new();
        let mut out = Vec::new();
        for &b in wire.iter() {
            out.extend(d.push(b));
        }
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].as_ref().unwrap().message, ping(42));
        assert_eq!(d.stats().frames, 1);
        assert_eq!(d.stats().bytes, wire.len() as u64);
    }

    #[test]
    fn empty_frames_are_skipped() {
        let mut d = Decoder::new();
        assert_eq!(d.feed(&[0, 0, 0]).count(), 0);
        assert_eq!(d.stats().dropped(), 0);
    }

    #[test]
    fn oversize_is_reported_once_at_the_delimiter_and_then_resyncs() {
        let mut d = Decoder::new();
        let mut stream = vec![0x55u8; 1000];
        stream.push(0);
        stream.extend_from_slice(&encode(LINK_VERSION, 1, &ping(1)));
        let out: Vec<_> = d.feed(&stream).collect();
        assert_eq!(out.len(), 2);
        assert_eq!(
            out[0],
            Err(LinkError::Oversize {
                len: 1000,
                max: DECODER_CAPACITY
            })
        );
        assert_eq!(out[1].as_ref().unwrap().message, ping(1));
        assert_eq!(d.stats().oversize, 1);
    }

    #[test]
    fn a_frame_of_exactly_the_capacity_is_decoded_not_oversize() {
        let mut d = Decoder::new();
        assert_eq!(d.feed(&[0x01; DECODER_CAPACITY]).count(), 0);
        let r = d.push(0).unwrap();
        // 255 code bytes of 0x01 decode to 254 zeros: intact COBS, failing the CRC.
        assert!(matches!(r, Err(LinkError::Crc { .. })), "{r:?}");
    }
}
