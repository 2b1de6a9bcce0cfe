//! The board link: the wire contract between the PC (the server's serial driver), the ATmega2560
//! board's firmware and the board emulator. `docs/SERIAL.md` is its description for a firmware
//! author; `firmware/include/delta_link.h` defines the same format in C.
//!
//! No I/O here: bytes in, frames out, and back. Nothing in the encode or decode path allocates;
//! every buffer is a fixed-size array.
//!
//! - Frames ([`frame`]): `version u8 | type u8 | seq u16 | payload | crc u16`, little-endian,
//!   CRC-16/CCITT-FALSE ([`crc`]) over everything before it, COBS-encoded ([`cobs`]) and ended by
//!   0x00. The version byte comes first in every version, so a mismatch shows in the first frame.
//! - Messages ([`message`]; [`config`] and [`command`] PC → board, [`report`] board → PC): fixed
//!   size per type,
//!   laid out by the tables in [`layout`]; bit fields in [`bits`].
//! - The streaming [`decoder`] takes bytes in chunks of any size, resynchronises on 0x00, bounds its
//!   buffer, and yields `Result<Frame, LinkError>` per frame, counting each kind of error.
//! - [`fixed`]: the board's fixed-point formats and the PC's conversions into them.
//! - [`rates`]: what each baud rate carries, from the frame sizes; [`seq`]: lost-frame counting.
//! - [`tamper`]: the benches' deliberate damage to the line (`corrupt P`).
//!
//! What runs where: in `--inner-loop board` (the default on serial) the board closes the joint PID
//! and the current limit at 1 kHz, the PC streams `Setpoint`s and supervises; in `--inner-loop pc`
//! the PC closes the loop and streams `Pwm`, on links fast enough for it.

pub mod bits;
mod bytes;
pub mod cobs;
pub mod command;
pub mod config;
pub mod crc;
pub mod decoder;
pub mod error;
pub mod fixed;
pub mod frame;
pub mod layout;
pub mod message;
pub mod rates;
pub mod report;
pub mod seq;
pub mod tamper;

#[cfg(test)]
mod c_host;
#[cfg(test)]
mod docs_sync;
#[cfg(test)]
mod fuzz;
#[cfg(test)]
pub(crate) mod golden;
#[cfg(test)]
mod tests;

pub use bits::{Capabilities, ConfigFlags, FaultBits, SetpointFlags, StatusBits};
pub use command::{ClearFaults, Hello, Ping, Pwm, SetEncoders, Setpoint};
pub use config::{Config, Mode};
pub use decoder::{Decoder, DecoderStats};
pub use error::LinkError;
pub use fixed::{ContinuousGains, FixedGains};
pub use frame::{EncodedFrame, Encoder, Frame};
pub use message::{Message, MessageType};
pub use report::{Ack, FaultReport, HelloReply, Nack, NackReason, Pong, Telemetry};
pub use seq::SeqTracker;

/// The protocol version this build speaks: byte 0 of every frame. Bumped on any change to a
/// layout, a type code or a meaning.
pub const LINK_VERSION: u8 = 1;
