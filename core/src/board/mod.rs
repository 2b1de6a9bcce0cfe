//! A pure model of the board: what `firmware/src/board.c` and `control.c` do on the ATmega2560,
//! frame in → state → frame out, one 1 kHz tick at a time, with no I/O and no clock.
//!
//! It is the board of `delta-server emulate-board` (which puts it on a pseudo-terminal against the
//! physics simulator), and a board in memory for tests of the PC's side of the link
//! ([`MemoryPort`]). It mirrors the firmware field for field and check for check, so a PC cannot
//! tell them apart on the wire:
//!
//! - every PC → board message of `docs/SERIAL.md`, answered with the firmware's `Ack`, `Nack`
//!   reason and detail (checks in the order CRC, version, type, length, fields, the board's rules;
//!   framing and decoding are [`crate::link`]'s, the board's 75-byte receive limit and its
//!   256-byte UART ring are modelled in [`receiver`]);
//! - the modes `Idle`, `Pwm`, `JointPid`, the latched faults, the link watchdog (`watchdog_ms`
//!   ticks without a valid frame in a driving mode: PWM 0, `Idle`, fault `WATCHDOG`), telemetry
//!   every `telemetry_divisor` ticks from the first `Config`, with the board's µs clock;
//! - per tick, the joint loop of section 9 on the integers the link carries (counts, ADC Q4,
//!   feedforward PWM), in [`joint`] — a private transcription until delta-core's fixed-point joint
//!   loop lands (see there).
//!
//! A board speaking another protocol version ([`Board::with_version`]) stamps it in every frame and
//! refuses the PC's frames of any other with `Nack` `Version`, as the firmware refuses those that
//! are not version 1.
//!
//! [`Rig`] wires it to the physics simulator (the `Plant` and the sensor models `SimDriver` reads),
//! in simulated time and still without I/O: the board emulator's core, and a whole bench in memory
//! for tests.
//!
//! What it does not model: the firmware's own timing (a tick that overruns, a main loop slower than
//! the link: the platform reports those through [`Inputs`]), the hardware watchdog, the LED pin.

pub mod bench;
mod handle;
mod joint;
mod model;
mod port;
mod receiver;
pub mod rig;

pub use joint::RAMP_TICKS;
pub use model::{Board, FIRMWARE_VERSION, Identity, JOINTS, LOOP_HZ, RESET_POWER_ON};
pub use port::{Inputs, MemoryPort, Port};
pub use receiver::MAX_ENCODED;
pub use rig::{Rig, Uart};

#[cfg(test)]
mod tests;
