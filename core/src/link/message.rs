//! The messages, their type codes and their fixed-size payloads.
//!
//! Type codes with bit 7 clear travel from the PC to the board, with it set from the board to the
//! PC. Hello (0x01) and HelloReply (0x81) keep their codes in every version, so that a peer of
//! another version is still recognised (and the version byte before them says which it speaks).
//!
//! Every payload has one fixed size per type; a frame whose payload is longer or shorter is refused,
//! which also catches any truncation. Each payload's layout is listed once, in its `FIELDS` table:
//! `docs/SERIAL.md` and `firmware/include/delta_link.h` quote those tables, and tests check that
//! the code writes exactly what they say.

use super::bytes::{Reader, Writer};
use super::command::{ClearFaults, Hello, Ping, Pwm, SetEncoders, Setpoint};
use super::config::Config;
use super::layout::{Field, payload_size};
use super::report::{Ack, FaultReport, HelloReply, Nack, Pong, Telemetry};

/// The one-byte type code that follows the version in every frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum MessageType {
    /// PC → board: opens the handshake.
    Hello = 0x01,
    /// PC → board: gains, limits, calibration and mode.
    Config = 0x02,
    /// PC → board: joint targets for mode `JointPid`.
    Setpoint = 0x03,
    /// PC → board: PWM for mode `Pwm`.
    Pwm = 0x04,
    /// PC → board: sets encoder counts (homing).
    SetEncoders = 0x05,
    /// PC → board: clears latched faults.
    ClearFaults = 0x06,
    /// PC → board: emergency stop.
    EStop = 0x07,
    /// PC → board: feeds the watchdog when nothing else is due.
    Heartbeat = 0x08,
    /// PC → board: asks for a `Pong` (round-trip time).
    Ping = 0x09,
    /// Board → PC: answers `Hello`.
    HelloReply = 0x81,
    /// Board → PC: the periodic measurement.
    Telemetry = 0x82,
    /// Board → PC: answers `Ping`.
    Pong = 0x83,
    /// Board → PC: a command was applied.
    Ack = 0x84,
    /// Board → PC: a frame was refused, and why.
    Nack = 0x85,
    /// Board → PC: a fault was raised.
    Fault = 0x86,
}

impl MessageType {
    /// Every type, PC → board first, in code order.
    pub const ALL: [MessageType; 15] = [
        Self::Hello,
        Self::Config,
        Self::Setpoint,
        Self::Pwm,
        Self::SetEncoders,
        Self::ClearFaults,
        Self::EStop,
        Self::Heartbeat,
        Self::Ping,
        Self::HelloReply,
        Self::Telemetry,
        Self::Pong,
        Self::Ack,
        Self::Nack,
        Self::Fault,
    ];

    /// The type with this code, if this version defines one.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|t| *t as u8 == code)
    }

    /// The wire code.
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// Whether the board sends it (bit 7 of the code).
    pub const fn from_board(self) -> bool {
        self.code() & 0x80 != 0
    }

    /// Its payload's layout.
    pub const fn fields(self) -> &'static [Field] {
        match self {
            Self::Hello => Hello::FIELDS,
            Self::Config => Config::FIELDS,
            Self::Setpoint => Setpoint::FIELDS,
            Self::Pwm => Pwm::FIELDS,
            Self::SetEncoders => SetEncoders::FIELDS,
            Self::ClearFaults => ClearFaults::FIELDS,
            Self::EStop | Self::Heartbeat => &[],
            Self::Ping => Ping::FIELDS,
            Self::HelloReply => HelloReply::FIELDS,
            Self::Telemetry => Telemetry::FIELDS,
            Self::Pong => Pong::FIELDS,
            Self::Ack => Ack::FIELDS,
            Self::Nack => Nack::FIELDS,
            Self::Fault => FaultReport::FIELDS,
        }
    }

    /// Its payload's size, bytes.
    pub const fn payload_size(self) -> usize {
        payload_size(self.fields())
    }

    /// Header + payload + CRC, bytes: what the CRC and COBS see.
    pub const fn body_size(self) -> usize {
        super::frame::HEADER_SIZE + self.payload_size() + super::frame::CRC_SIZE
    }

    /// Bytes on the wire: the COBS-encoded body and its 0x00 delimiter. For every type of this
    /// version the body is under 254 bytes, so COBS adds exactly one byte: this is also the worst
    /// case.
    pub const fn wire_size(self) -> usize {
        super::cobs::max_encoded_len(self.body_size()) + 1
    }

    /// The name `docs/SERIAL.md` and the C header use.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Hello => "Hello",
            Self::Config => "Config",
            Self::Setpoint => "Setpoint",
            Self::Pwm => "Pwm",
            Self::SetEncoders => "SetEncoders",
            Self::ClearFaults => "ClearFaults",
            Self::EStop => "EStop",
            Self::Heartbeat => "Heartbeat",
            Self::Ping => "Ping",
            Self::HelloReply => "HelloReply",
            Self::Telemetry => "Telemetry",
            Self::Pong => "Pong",
            Self::Ack => "Ack",
            Self::Nack => "Nack",
            Self::Fault => "Fault",
        }
    }
}

/// The largest payload of this version (`Config`), bytes.
pub const MAX_PAYLOAD: usize = {
    let mut max = 0;
    let mut i = 0;
    while i < MessageType::ALL.len() {
        let n = MessageType::ALL[i].payload_size();
        if n > max {
            max = n;
        }
        i += 1;
    }
    max
};

/// One message of either direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// PC → board: opens the handshake.
    Hello(Hello),
    /// PC → board: gains, limits, calibration and mode.
    Config(Config),
    /// PC → board: joint targets.
    Setpoint(Setpoint),
    /// PC → board: PWM as applied.
    Pwm(Pwm),
    /// PC → board: sets encoder counts.
    SetEncoders(SetEncoders),
    /// PC → board: clears latched faults.
    ClearFaults(ClearFaults),
    /// PC → board: emergency stop (no payload).
    EStop,
    /// PC → board: keeps the watchdog fed (no payload).
    Heartbeat,
    /// PC → board: asks for a `Pong`.
    Ping(Ping),
    /// Board → PC: answers `Hello`.
    HelloReply(HelloReply),
    /// Board → PC: the periodic measurement.
    Telemetry(Telemetry),
    /// Board → PC: answers `Ping`.
    Pong(Pong),
    /// Board → PC: a command was applied.
    Ack(Ack),
    /// Board → PC: a frame was refused.
    Nack(Nack),
    /// Board → PC: a fault was raised.
    Fault(FaultReport),
}

/// A field whose raw value its type does not define, found while reading a payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FieldError {
    pub(crate) field: &'static str,
    pub(crate) offset: usize,
    pub(crate) value: u32,
}

impl Message {
    /// Its type code.
    pub const fn message_type(&self) -> MessageType {
        match self {
            Self::Hello(_) => MessageType::Hello,
            Self::Config(_) => MessageType::Config,
            Self::Setpoint(_) => MessageType::Setpoint,
            Self::Pwm(_) => MessageType::Pwm,
            Self::SetEncoders(_) => MessageType::SetEncoders,
            Self::ClearFaults(_) => MessageType::ClearFaults,
            Self::EStop => MessageType::EStop,
            Self::Heartbeat => MessageType::Heartbeat,
            Self::Ping(_) => MessageType::Ping,
            Self::HelloReply(_) => MessageType::HelloReply,
            Self::Telemetry(_) => MessageType::Telemetry,
            Self::Pong(_) => MessageType::Pong,
            Self::Ack(_) => MessageType::Ack,
            Self::Nack(_) => MessageType::Nack,
            Self::Fault(_) => MessageType::Fault,
        }
    }

    pub(crate) fn write_payload(&self, w: &mut Writer) {
        match self {
            Self::Hello(m) => m.write(w),
            Self::Config(m) => m.write(w),
            Self::Setpoint(m) => m.write(w),
            Self::Pwm(m) => m.write(w),
            Self::SetEncoders(m) => m.write(w),
            Self::ClearFaults(m) => m.write(w),
            Self::EStop | Self::Heartbeat => {}
            Self::Ping(m) => m.write(w),
            Self::HelloReply(m) => m.write(w),
            Self::Telemetry(m) => m.write(w),
            Self::Pong(m) => m.write(w),
            Self::Ack(m) => m.write(w),
            Self::Nack(m) => m.write(w),
            Self::Fault(m) => m.write(w),
        }
    }

    /// Reads a payload of type `t` whose length the caller has checked.
    pub(crate) fn read_payload(t: MessageType, payload: &[u8]) -> Result<Self, FieldError> {
        let r = &mut Reader::new(payload);
        Ok(match t {
            MessageType::Hello => Self::Hello(Hello::read(r)),
            MessageType::Config => Self::Config(Config::read(r)?),
            MessageType::Setpoint => Self::Setpoint(Setpoint::read(r)?),
            MessageType::Pwm => Self::Pwm(Pwm::read(r)),
            MessageType::SetEncoders => Self::SetEncoders(SetEncoders::read(r)?),
            MessageType::ClearFaults => Self::ClearFaults(ClearFaults::read(r)),
            MessageType::EStop => Self::EStop,
            MessageType::Heartbeat => Self::Heartbeat,
            MessageType::Ping => Self::Ping(Ping::read(r)),
            MessageType::HelloReply => Self::HelloReply(HelloReply::read(r)),
            MessageType::Telemetry => Self::Telemetry(Telemetry::read(r)?),
            MessageType::Pong => Self::Pong(Pong::read(r)),
            MessageType::Ack => Self::Ack(Ack::read(r)?),
            MessageType::Nack => Self::Nack(Nack::read(r)?),
            MessageType::Fault => Self::Fault(FaultReport::read(r)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_name_their_direction() {
        for t in MessageType::ALL {
            assert_eq!(MessageType::from_code(t.code()), Some(t));
            assert_eq!(
                t.from_board(),
                t.name().ends_with("Reply") || t.code() >= 0x80
            );
        }
        assert_eq!(MessageType::from_code(0x00), None);
        assert_eq!(MessageType::from_code(0x80), None);
    }

    #[test]
    fn handshake_codes_are_frozen() {
        // These two never change, so a peer of any version can be recognised.
        assert_eq!(MessageType::Hello.code(), 0x01);
        assert_eq!(MessageType::HelloReply.code(), 0x81);
    }

    #[test]
    fn every_frame_fits_one_cobs_block() {
        for t in MessageType::ALL {
            assert!(t.body_size() < 254, "{t:?}");
            assert_eq!(t.wire_size(), t.body_size() + 2, "{t:?}");
        }
        assert_eq!(MAX_PAYLOAD, MessageType::Config.payload_size());
    }
}
