//! Why a frame was not accepted, or a value has no wire form.
//!
//! Every variant carries what a log line or a NACK needs: the frame's sequence number and type where
//! the frame got far enough to have them, the field's byte offset within the payload for a bad field
//! (the offset the board puts in a NACK's `detail`).

use super::message::MessageType;
use super::report::{Nack, NackReason};

/// A frame the link could not accept, or a value it cannot carry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The bytes between two delimiters are not valid COBS (a code byte points past the end).
    #[error("malformed COBS frame ({len} encoded bytes)")]
    Cobs {
        /// Encoded length of the frame, bytes.
        len: usize,
    },
    /// More bytes arrived without a delimiter than a frame can hold; they were discarded.
    #[error("frame of {len} bytes exceeds the {max}-byte limit")]
    Oversize {
        /// Bytes received before the delimiter.
        len: usize,
        /// The decoder's limit, encoded bytes.
        max: usize,
    },
    /// The decoded frame is shorter than a header and a CRC.
    #[error("frame of {len} bytes is shorter than header and CRC")]
    TooShort {
        /// Decoded length, bytes.
        len: usize,
    },
    /// The CRC over the frame does not match the one it carries.
    #[error("CRC mismatch: computed {computed:#06x}, frame carries {received:#06x}")]
    Crc {
        /// CRC of the received header and payload.
        computed: u16,
        /// CRC in the frame's last two bytes.
        received: u16,
    },
    /// The frame is intact but speaks another protocol version (byte 0 of every frame, in every
    /// version).
    #[error("peer speaks link protocol version {got}, this side speaks {expected}")]
    WrongVersion {
        /// The frame's version byte.
        got: u8,
        /// The version this side speaks.
        expected: u8,
        /// The frame's type byte (its meaning is the other version's).
        msg_type: u8,
        /// The frame's sequence number (as this version reads it).
        seq: u16,
    },
    /// The frame's type byte names no message of this version.
    #[error("unknown message type {msg_type:#04x} (seq {seq})")]
    UnknownType {
        /// The type byte.
        msg_type: u8,
        /// The frame's sequence number.
        seq: u16,
    },
    /// The payload is not the fixed size of its message type.
    #[error("{msg_type:?} payload of {len} bytes, expected {expected} (seq {seq})")]
    BadLength {
        /// The message type.
        msg_type: MessageType,
        /// The frame's sequence number.
        seq: u16,
        /// Payload length received, bytes.
        len: usize,
        /// The type's payload size, bytes.
        expected: usize,
    },
    /// A field holds a value its type does not define (an unknown mode, a reserved bit set).
    #[error("{msg_type:?}.{field} at offset {offset} holds invalid value {value:#x} (seq {seq})")]
    InvalidField {
        /// The message type.
        msg_type: MessageType,
        /// The frame's sequence number.
        seq: u16,
        /// The field's name, as `docs/SERIAL.md` spells it.
        field: &'static str,
        /// The field's byte offset in the payload.
        offset: usize,
        /// The raw value found.
        value: u32,
    },
    /// A well-formed message whose field is outside the range the board accepts (checked by the
    /// receiver's `validate`, which a NACK with reason `BadField` answers).
    #[error("{msg_type:?}.{field} at offset {offset} = {value} is outside {min}..={max}")]
    OutOfRange {
        /// The message type.
        msg_type: MessageType,
        /// The field's name.
        field: &'static str,
        /// The field's byte offset in the payload.
        offset: usize,
        /// The value found.
        value: i64,
        /// Smallest accepted value.
        min: i64,
        /// Largest accepted value.
        max: i64,
    },
    /// A continuous quantity (a gain, a current) has no representation in its fixed-point field.
    #[error("{field} = {value} cannot be carried: its fixed-point field holds {min}..={max}")]
    NotRepresentable {
        /// What was being converted.
        field: &'static str,
        /// The value (NaN and infinities included).
        value: f64,
        /// Smallest value the field holds.
        min: f64,
        /// Largest value the field holds.
        max: f64,
    },
}

impl LinkError {
    /// The `Nack` a receiver answers this error with, if any. Corrupt frames (COBS, CRC, too short,
    /// oversize) get none: nothing in them can be trusted, their sequence number included. Errors
    /// found while decoding carry the frame's sequence number; for [`LinkError::OutOfRange`], from
    /// a `validate` after decoding, `seq` is the frame's.
    pub fn nack(&self, seq: u16) -> Option<Nack> {
        let (seq, msg_type, reason, detail) = match *self {
            LinkError::WrongVersion {
                expected,
                msg_type,
                seq,
                ..
            } => (seq, msg_type, NackReason::Version, expected.into()),
            LinkError::UnknownType { msg_type, seq } => {
                (seq, msg_type, NackReason::UnknownType, msg_type.into())
            }
            LinkError::BadLength {
                msg_type, seq, len, ..
            } => (seq, msg_type.code(), NackReason::BadLength, len as u16),
            LinkError::InvalidField {
                msg_type,
                seq,
                offset,
                ..
            } => (seq, msg_type.code(), NackReason::BadField, offset as u16),
            LinkError::OutOfRange {
                msg_type, offset, ..
            } => (seq, msg_type.code(), NackReason::BadField, offset as u16),
            _ => return None,
        };
        Some(Nack {
            seq,
            msg_type,
            reason,
            detail,
        })
    }
}
