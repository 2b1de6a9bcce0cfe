//! What the board model asks of the platform around it, and what its tick samples: the Rust form
//! of the platform functions and `board_inputs` of `firmware/include/board.h`. The firmware's
//! `main.c` implements them on the ATmega2560, `hil/csrc/host_port.c` in host tests, the server's
//! board emulator on a pseudo-terminal against the physics, and [`MemoryPort`] in memory.

/// The platform under the board model (`board_port_*` of `board.h`).
pub trait Port {
    /// Queues one encoded frame (delimiter included) for the UART. Returns whether it was taken
    /// whole; with `must` the platform waits for room (answers that must not be lost: `Ack`,
    /// `Nack`, `HelloReply`, `Pong`, `Fault`), without it a frame that finds no room is dropped
    /// (`Telemetry`: the next one is due soon).
    fn write(&mut self, frame: &[u8], must: bool) -> bool;

    /// Zeroes every PWM output now (`EStop` does not wait for the next tick).
    fn pwm_off(&mut self);

    /// Sets the encoder counts of the joints in `mask` (bit j: joint j), atomically with respect
    /// to the encoder interrupts (`SetEncoders`, for homing).
    fn set_counts(&mut self, counts: [i32; 3], mask: u8);

    /// The board clock now, µs since boot (wraps): `Pong.board_time_us`.
    fn time_us(&self) -> u32;
}

/// What the 1 kHz tick samples at its start (`board_inputs` of `board.h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inputs {
    /// Encoder counts.
    pub counts: [i32; 3],
    /// The latest 10-bit ADC reading of each current sensor.
    pub adc: [u16; 3],
    /// Whether every ADC channel has been converted at least once since boot.
    pub adc_valid: bool,
    /// Bit j: joint j's encoder made an impossible quadrature step since the last tick.
    pub encoder_errors: u8,
    /// The UART lost a received byte since the last tick.
    pub rx_overrun: bool,
    /// The previous tick ran into this one.
    pub loop_overrun: bool,
}

impl Inputs {
    /// A board at rest: counts `counts`, every current sensor at its nominal zero (512, Vcc/2).
    pub fn at_rest(counts: [i32; 3]) -> Self {
        Self {
            counts,
            adc: [512; 3],
            adc_valid: true,
            ..Self::default()
        }
    }
}

/// A [`Port`] in memory: frames collect in a buffer, `SetEncoders` and the immediate PWM-off of
/// `EStop` are recorded, the clock is whatever the owner sets. For tests of either side of the
/// link without a pty (`hil/csrc/host_port.c` is the firmware's equivalent). Every write fits.
#[derive(Debug, Clone, Default)]
pub struct MemoryPort {
    /// Everything the board has written, in order.
    pub output: Vec<u8>,
    /// The board clock [`Port::time_us`] reads, µs.
    pub now_us: u32,
    /// The counts set by `SetEncoders` since the last [`MemoryPort::take_set_counts`].
    pub set_counts: [i32; 3],
    /// Which joints those are (bits).
    pub set_mask: u8,
    /// How often the board has zeroed the outputs at once.
    pub pwm_off_calls: u32,
}

impl MemoryPort {
    /// Takes what the board has written since the last call.
    pub fn take_output(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.output)
    }

    /// Takes the counts and mask of the `SetEncoders` applied since the last call.
    pub fn take_set_counts(&mut self) -> ([i32; 3], u8) {
        let mask = std::mem::take(&mut self.set_mask);
        (self.set_counts, mask)
    }
}

impl Port for MemoryPort {
    fn write(&mut self, frame: &[u8], _must: bool) -> bool {
        self.output.extend_from_slice(frame);
        true
    }

    fn pwm_off(&mut self) {
        self.pwm_off_calls += 1;
    }

    fn set_counts(&mut self, counts: [i32; 3], mask: u8) {
        for j in 0..3 {
            if mask & (1 << j) != 0 {
                self.set_counts[j] = counts[j];
            }
        }
        self.set_mask |= mask;
    }

    fn time_us(&self) -> u32 {
        self.now_us
    }
}
