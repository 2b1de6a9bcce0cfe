//! A frame: header, payload and CRC, COBS-encoded and ended by 0x00.
//!
//! ```text
//! body:  version u8 | type u8 | seq u16 LE | payload (fixed size per type) | crc u16 LE
//! wire:  COBS(body) | 0x00
//! ```
//!
//! The CRC (CRC-16/CCITT-FALSE) covers the version, type, seq and payload. Three things hold in every
//! version of this protocol, so that a peer speaking another version is recognised instead of
//! mistaken for noise: the COBS framing with its 0x00 delimiter, the CRC in the body's last two
//! bytes, and the version in its first byte.

use super::cobs;
use super::crc::crc16;
use super::error::LinkError;
use super::message::{MAX_PAYLOAD, Message, MessageType};
use super::{LINK_VERSION, bytes::Writer};

/// Version, type and sequence number, bytes.
pub const HEADER_SIZE: usize = 4;
/// The CRC, bytes.
pub const CRC_SIZE: usize = 2;
/// Header, largest payload and CRC, bytes.
pub const MAX_BODY: usize = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE;
/// The largest frame of this version on the wire, delimiter included, bytes.
pub const MAX_WIRE: usize = cobs::max_encoded_len(MAX_BODY) + 1;
/// The frame delimiter.
pub const DELIMITER: u8 = 0x00;

/// A decoded frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// The version it was sent in.
    pub version: u8,
    /// The sender's sequence number: one more per frame it sends, wrapping.
    pub seq: u16,
    /// What it says.
    pub message: Message,
}

/// One encoded frame, delimiter included, held without allocation.
#[derive(Clone, Copy)]
pub struct EncodedFrame {
    bytes: [u8; MAX_WIRE],
    len: usize,
}

impl EncodedFrame {
    /// The bytes to write to the port.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

impl std::ops::Deref for EncodedFrame {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_bytes()
    }
}

impl std::fmt::Debug for EncodedFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "EncodedFrame({:02x?})", self.as_bytes())
    }
}

/// The body (header, payload, CRC) of `message`, before COBS; returns the buffer and its length.
pub fn body(version: u8, seq: u16, message: &Message) -> ([u8; MAX_BODY], usize) {
    let mut w = Writer::new();
    message.write_payload(&mut w);
    let payload = w.as_bytes();
    let mut body = [0u8; MAX_BODY];
    let [s0, s1] = seq.to_le_bytes();
    body[..HEADER_SIZE].copy_from_slice(&[version, message.message_type().code(), s0, s1]);
    let end = HEADER_SIZE + payload.len();
    body[HEADER_SIZE..end].copy_from_slice(payload);
    let crc = crc16(&body[..end]);
    body[end..end + CRC_SIZE].copy_from_slice(&crc.to_le_bytes());
    (body, end + CRC_SIZE)
}

/// Encodes `message` as frame `seq` of protocol `version` (normally [`LINK_VERSION`]; the emulator's
/// `--protocol-version` passes another).
pub fn encode(version: u8, seq: u16, message: &Message) -> EncodedFrame {
    let (body, n) = body(version, seq, message);
    let mut bytes = [0u8; MAX_WIRE];
    // Cannot fail: `bytes` holds the worst-case encoding of the largest body and a delimiter
    // (a test encodes every type to its documented size).
    let len = cobs::encode(&body[..n], &mut bytes[..MAX_WIRE - 1]).unwrap_or(0);
    bytes[len] = DELIMITER;
    EncodedFrame {
        bytes,
        len: len + 1,
    }
}

/// Decodes a frame body (after COBS): checks size, CRC, version, type, payload size and fields, in
/// that order.
pub fn decode_body(body: &[u8], version: u8) -> Result<Frame, LinkError> {
    let len = body.len();
    if len < HEADER_SIZE + CRC_SIZE {
        return Err(LinkError::TooShort { len });
    }
    let (covered, crc) = body.split_at(len - CRC_SIZE);
    let computed = crc16(covered);
    let received = u16::from_le_bytes([crc[0], crc[1]]);
    if computed != received {
        return Err(LinkError::Crc { computed, received });
    }
    let (got, code, seq) = (
        covered[0],
        covered[1],
        u16::from_le_bytes([covered[2], covered[3]]),
    );
    if got != version {
        return Err(LinkError::WrongVersion {
            got,
            expected: version,
            msg_type: code,
            seq,
        });
    }
    let msg_type = MessageType::from_code(code).ok_or(LinkError::UnknownType {
        msg_type: code,
        seq,
    })?;
    let payload = &covered[HEADER_SIZE..];
    if payload.len() != msg_type.payload_size() {
        return Err(LinkError::BadLength {
            msg_type,
            seq,
            len: payload.len(),
            expected: msg_type.payload_size(),
        });
    }
    let message =
        Message::read_payload(msg_type, payload).map_err(|e| LinkError::InvalidField {
            msg_type,
            seq,
            field: e.field,
            offset: e.offset,
            value: e.value,
        })?;
    Ok(Frame {
        version: got,
        seq,
        message,
    })
}

/// Decodes one whole frame as it came off the wire (its trailing delimiter optional).
pub fn decode(wire: &[u8], version: u8) -> Result<Frame, LinkError> {
    let encoded = wire.strip_suffix(&[DELIMITER]).unwrap_or(wire);
    let mut body = [0u8; MAX_BODY];
    let n = cobs::decode(encoded, &mut body).map_err(|e| match e {
        cobs::CobsError::OutputFull => LinkError::Oversize {
            len: encoded.len(),
            max: MAX_WIRE - 1,
        },
        cobs::CobsError::Malformed => LinkError::Cobs { len: encoded.len() },
    })?;
    decode_body(&body[..n], version)
}

/// Numbers and encodes one side's frames: the sequence number goes up by one per frame.
#[derive(Debug, Clone)]
pub struct Encoder {
    version: u8,
    next_seq: u16,
}

impl Default for Encoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Encoder {
    /// An encoder of [`LINK_VERSION`] frames, starting at sequence number 0.
    pub fn new() -> Self {
        Self::with_version(LINK_VERSION)
    }

    /// An encoder that stamps another version (the emulator's `--protocol-version`).
    pub fn with_version(version: u8) -> Self {
        Self {
            version,
            next_seq: 0,
        }
    }

    /// The version it stamps.
    pub fn version(&self) -> u8 {
        self.version
    }

    /// The sequence number the next frame will carry.
    pub fn next_seq(&self) -> u16 {
        self.next_seq
    }

    /// Encodes `message` as the next frame.
    pub fn encode(&mut self, message: &Message) -> EncodedFrame {
        let frame = encode(self.version, self.next_seq, message);
        self.next_seq = self.next_seq.wrapping_add(1);
        frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::command::Ping;

    #[test]
    fn sizes() {
        assert_eq!(MAX_BODY, 74);
        assert_eq!(MAX_WIRE, 76);
    }

    #[test]
    fn encoder_numbers_frames_and_wraps() {
        let mut e = Encoder {
            version: LINK_VERSION,
            next_seq: u16::MAX,
        };
        let a = decode(&e.encode(&Message::Heartbeat), LINK_VERSION).unwrap();
        let b = decode(&e.encode(&Message::Heartbeat), LINK_VERSION).unwrap();
        assert_eq!((a.seq, b.seq), (u16::MAX, 0));
    }

    #[test]
    fn version_is_checked_after_the_crc() {
        let m = Message::Ping(Ping { host_time_us: 7 });
        let wire = encode(2, 5, &m);
        assert_eq!(
            decode(&wire, 1),
            Err(LinkError::WrongVersion {
                got: 2,
                expected: 1,
                msg_type: 0x09,
                seq: 5
            })
        );
        assert_eq!(decode(&wire, 2).unwrap().message, m);
    }

    #[test]
    fn every_check_has_its_error() {
        let (mut body, n) = body(LINK_VERSION, 3, &Message::Heartbeat);
        assert!(matches!(
            decode_body(&body[..5], 1),
            Err(LinkError::TooShort { len: 5 })
        ));
        body[1] = 0x7F; // unknown type, CRC recomputed
        let crc = crc16(&body[..4]);
        body[4..6].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(
            decode_body(&body[..n], 1),
            Err(LinkError::UnknownType {
                msg_type: 0x7F,
                seq: 3
            })
        );
        body[1] = MessageType::Ping.code(); // Ping needs 4 payload bytes, has 0
        let crc = crc16(&body[..4]);
        body[4..6].copy_from_slice(&crc.to_le_bytes());
        assert!(matches!(
            decode_body(&body[..n], 1),
            Err(LinkError::BadLength {
                len: 0,
                expected: 4,
                ..
            })
        ));
        body[0] ^= 1; // corrupt without fixing the CRC
        assert!(matches!(
            decode_body(&body[..n], 1),
            Err(LinkError::Crc { .. })
        ));
    }
}
