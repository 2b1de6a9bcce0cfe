//! The drivers the server adds to `delta-core`'s simulator: the board on a serial port.

pub mod serial;
