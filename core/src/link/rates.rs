//! What the link carries at a given baud rate, computed from the frame sizes: how fast each
//! stream can go, and the rates the board and the PC use.
//!
//! A UART is full duplex, so each direction has the whole baud rate: at 8N1 a byte takes 10 bit
//! times, baud/10 bytes per second each way. The board sends `Telemetry` every N-th tick of its
//! loop, N the smallest divisor that keeps
//!
//! - both directions' periodic streams (telemetry towards the PC, setpoints or PWM towards the
//!   board, one per telemetry) within [`MAX_LOAD`] of the direction's capacity, leaving the rest for
//!   what comes at any time (Ack, Nack, Pong, Fault; Config, Ping, Heartbeat);
//! - the board's framing work (encoding telemetry, decoding the stream: COBS and CRC, as
//!   `firmware/src/delta_link.c` does it, measured in simavr) within [`BOARD_FRAMING_SHARE`] of its
//!   cycles: the 1 kHz tick may take a quarter, and the UART interrupts and the main loop need the
//!   rest.

use super::message::MessageType;

/// The baud rates the documentation tabulates: the 16U2's safe rate, the firmware's rate, the
/// ATmega2560's fastest at 16 MHz (both 0% baud error).
pub const BAUDS: [u32; 3] = [115_200, 1_000_000, 2_000_000];
/// The firmware's rate (UBRR0 = 1 with U2X0 = 1: 0.0% error at 16 MHz): what the serial driver
/// and the board emulator use unless told otherwise.
pub const FIRMWARE_BAUD: u32 = 1_000_000;
/// The ATmega2560's fastest UART rate at 16 MHz (U2X0 = 1, UBRR0 = 0).
pub const MAX_BAUD: u32 = 2_000_000;
/// Bit times per byte at 8N1: start, 8 data, stop.
pub const BITS_PER_BYTE: u32 = 10;
/// The most of a direction's capacity the periodic streams may take.
pub const MAX_LOAD: f64 = 0.8;
/// The ATmega2560's clock, Hz.
pub const BOARD_CLOCK_HZ: f64 = 16e6;
/// Board cycles to encode one byte of a frame it sends (`dl_frame_encode`, avr-gcc 5.4 -Os:
/// 3162 cycles for the 44 bytes of a Telemetry frame, in simavr).
pub const BOARD_TX_CYCLES_PER_BYTE: f64 = 72.0;
/// Board cycles to receive one byte of a frame (`dl_rx_push` byte by byte, COBS and CRC at the
/// delimiter: 4437 cycles for the 33 bytes of a Setpoint frame, 5901 for a 44-byte one).
pub const BOARD_RX_CYCLES_PER_BYTE: f64 = 135.0;
/// The most of the board's cycles the periodic streams' framing may take.
pub const BOARD_FRAMING_SHARE: f64 = 0.375;

/// Where the joint loop closes (the server's `--inner-loop`; the state's `driver.inner_loop`).
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    serde::Serialize,
    serde::Deserialize,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum InnerLoop {
    /// The board runs the PID; the PC streams `Setpoint`s.
    Board,
    /// The PC runs the PID and streams `Pwm`; one PWM per telemetry.
    Pc,
}

impl InnerLoop {
    /// The message the PC streams in this mode.
    pub const fn stream(self) -> MessageType {
        match self {
            InnerLoop::Board => MessageType::Setpoint,
            InnerLoop::Pc => MessageType::Pwm,
        }
    }

    /// Its name on the command line.
    pub const fn name(self) -> &'static str {
        match self {
            InnerLoop::Board => "board",
            InnerLoop::Pc => "pc",
        }
    }
}

/// Bytes per second each way at `baud`, 8N1.
pub fn bytes_per_second(baud: u32) -> f64 {
    f64::from(baud) / f64::from(BITS_PER_BYTE)
}

/// The most frames of type `t` per second one direction carries at `baud`, nothing else sent.
pub fn max_hz(t: MessageType, baud: u32) -> f64 {
    bytes_per_second(baud) / t.wire_size() as f64
}

/// The rates one mode uses at one baud rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkBudget {
    /// Where the loop closes.
    pub inner_loop: InnerLoop,
    /// Baud rate.
    pub baud: u32,
    /// The board's loop rate, Hz.
    pub loop_hz: u32,
    /// `Config.telemetry_divisor`.
    pub telemetry_divisor: u16,
    /// Telemetry frames per second.
    pub telemetry_hz: f64,
    /// The PC's stream (`Setpoint` or `Pwm`), frames per second: one per telemetry.
    pub stream_hz: f64,
    /// Fraction of the board → PC direction the telemetry takes.
    pub to_pc_load: f64,
    /// Fraction of the PC → board direction the stream takes.
    pub to_board_load: f64,
    /// Fraction of the board's cycles that framing both streams takes.
    pub board_cpu: f64,
}

/// The rates for `inner_loop` at `baud` with the board's loop at `loop_hz`.
pub fn budget(inner_loop: InnerLoop, baud: u32, loop_hz: u32) -> LinkBudget {
    let capacity = bytes_per_second(baud);
    let tele = MessageType::Telemetry.wire_size() as f64;
    let stream = inner_loop.stream().wire_size() as f64;
    let cycles = tele * BOARD_TX_CYCLES_PER_BYTE + stream * BOARD_RX_CYCLES_PER_BYTE;
    let mut divisor: u16 = 1;
    loop {
        let hz = f64::from(loop_hz) / f64::from(divisor);
        let cpu = hz * cycles / BOARD_CLOCK_HZ;
        let fits = hz * tele <= MAX_LOAD * capacity
            && hz * stream <= MAX_LOAD * capacity
            && cpu <= BOARD_FRAMING_SHARE;
        if fits || divisor == u16::MAX {
            return LinkBudget {
                inner_loop,
                baud,
                loop_hz,
                telemetry_divisor: divisor,
                telemetry_hz: hz,
                stream_hz: hz,
                to_pc_load: hz * tele / capacity,
                to_board_load: hz * stream / capacity,
                board_cpu: cpu,
            };
        }
        divisor += 1;
    }
}

/// The table `docs/SERIAL.md` prints (a test checks that it does, verbatim).
pub fn rate_table_markdown(loop_hz: u32) -> String {
    let mut out = String::from(
        "| inner loop | baud | bytes/s each way | Telemetry max, Hz | divisor | Telemetry sent, Hz | board → PC load | PC stream | stream max, Hz | PC → board load | board CPU, framing |\n\
         |---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|\n",
    );
    for inner in [InnerLoop::Board, InnerLoop::Pc] {
        for baud in BAUDS {
            let b = budget(inner, baud, loop_hz);
            let stream = inner.stream();
            out.push_str(&format!(
                "| {} | {} | {:.0} | {:.1} | {} | {:.0} | {:.1}% | {} at {:.0} Hz | {:.1} | {:.1}% | {:.1}% |\n",
                inner.name(),
                baud,
                bytes_per_second(baud),
                max_hz(MessageType::Telemetry, baud),
                b.telemetry_divisor,
                b.telemetry_hz,
                100.0 * b.to_pc_load,
                stream.name(),
                b.stream_hz,
                max_hz(stream, baud),
                100.0 * b.to_board_load,
                100.0 * b.board_cpu,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_the_firmware_rate_the_pc_loop_gets_every_tick() {
        let b = budget(InnerLoop::Pc, 1_000_000, 1000);
        assert_eq!(b.telemetry_divisor, 1);
        assert!((b.to_pc_load - 0.44).abs() < 1e-9, "{b:?}");
    }

    #[test]
    fn at_the_firmware_rate_board_mode_is_bound_by_the_boards_cycles() {
        let b = budget(InnerLoop::Board, 1_000_000, 1000);
        // Every tick would fit the link (44% and 33%) but not the board's cycles (47%).
        assert_eq!(b.telemetry_divisor, 2, "{b:?}");
        assert!(b.board_cpu <= BOARD_FRAMING_SHARE && b.to_pc_load < MAX_LOAD);
    }

    #[test]
    fn the_slow_rate_divides_to_stay_under_the_load_limit() {
        for inner in [InnerLoop::Board, InnerLoop::Pc] {
            let b = budget(inner, 115_200, 1000);
            assert!(
                b.to_pc_load <= MAX_LOAD && b.to_board_load <= MAX_LOAD,
                "{b:?}"
            );
            let faster = f64::from(b.loop_hz) / f64::from(b.telemetry_divisor - 1);
            assert!(faster * MessageType::Telemetry.wire_size() as f64 > MAX_LOAD * 11_520.0);
        }
    }

    #[test]
    fn max_rates_follow_the_sizes() {
        assert!((max_hz(MessageType::Telemetry, 115_200) - 11_520.0 / 44.0).abs() < 1e-9);
    }
}
