//! Golden frames: exact bytes of a few messages, worked out independently of this code (by a
//! separate implementation of the layout tables, CRC and COBS). `docs/SERIAL.md` prints them as
//! worked examples and the firmware's host test checks its C encoder against them, so the Rust
//! code, the docs and the C code cannot drift apart unnoticed.

use super::LINK_VERSION;
use super::bits::{Capabilities, ConfigFlags, FaultBits, SetpointFlags, StatusBits};
use super::command::{Hello, Pwm, Setpoint};
use super::config::{Config, Mode};
use super::frame::{decode, encode};
use super::message::Message;
use super::report::{HelloReply, Nack, NackReason, Telemetry};

/// A golden frame: its name in the docs and the C test, the message, its sequence number, and
/// the bytes on the wire.
pub(crate) struct Golden {
    pub name: &'static str,
    pub seq: u16,
    pub message: Message,
    pub wire: &'static [u8],
}

/// The shipped robot's configuration at 1 kHz (assets/robots/vca-delta.toml): gains 0.7, 15,
/// 0.005 with a 20 ms derivative filter; the 3 ms current filter; limiter 0.5 × 26.4 mA/count ×
/// 4 Ω / (12 V/255) = 1.1217 PWM/count; margin 0.3 A = 11.37 counts; overcurrent 6 A; sensor 0 calibrated
/// 12 mV high (+2.46 counts), 1 and 2 as found; the 15° stroke, 333 counts, with 0 at the stop.
pub(crate) fn shipped_config() -> Config {
    Config {
        mode: Mode::JointPid,
        flags: ConfigFlags::COMPLIANCE,
        watchdog_ms: 50,
        telemetry_divisor: 1,
        pwm_max: 255,
        dead_band: 1,
        kp_q8: [179; 3],
        ki_q16: [983; 3],
        kd_q8: [1280; 3],
        derivative_alpha_q16: 3121,
        current_alpha_q16: 16384,
        limiter_gain_q12: 4595,
        margin_q4: 182,
        overcurrent_q4: 3637,
        adc_zero_q4: [8231, 8192, 8180],
        count_min: [0; 3],
        count_max: [333; 3],
    }
}

pub(crate) fn golden() -> Vec<Golden> {
    vec![
        Golden {
            name: "hello",
            seq: 0,
            message: Message::Hello(Hello { nonce: 0x1234_5678 }),
            wire: &[
                0x03, 0x01, 0x01, 0x01, 0x07, 0x78, 0x56, 0x34, 0x12, 0x76, 0x1e, 0x00,
            ],
        },
        Golden {
            name: "hello_reply",
            seq: 0,
            message: Message::HelloReply(HelloReply {
                nonce: 0x1234_5678,
                board_id: 0x2560,
                firmware_version: 0x0100,
                capabilities: Capabilities::PWM
                    | Capabilities::JOINT_PID
                    | Capabilities::CURRENT_LIMIT,
                loop_hz: 1000,
                joints: 3,
                reset_cause: 0x01,
            }),
            wire: &[
                0x03, 0x01, 0x81, 0x01, 0x07, 0x78, 0x56, 0x34, 0x12, 0x60, 0x25, 0x01, 0x01, 0x03,
                0x01, 0x07, 0x07, 0xe8, 0x03, 0x03, 0x01, 0xd6, 0x02, 0x00,
            ],
        },
        Golden {
            name: "config",
            seq: 1,
            message: Message::Config(shipped_config()),
            wire: &[
                0x04, 0x01, 0x02, 0x01, 0x04, 0x02, 0x01, 0x32, 0x02, 0x01, 0x02, 0xff, 0x02, 0x01,
                0x02, 0xb3, 0x02, 0xb3, 0x02, 0xb3, 0x07, 0xd7, 0x03, 0xd7, 0x03, 0xd7, 0x03, 0x02,
                0x05, 0x02, 0x05, 0x04, 0x05, 0x31, 0x0c, 0x05, 0x40, 0xf3, 0x11, 0xb6, 0x05, 0x35,
                0x0e, 0x27, 0x20, 0x04, 0x20, 0xf4, 0x1f, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01, 0x01,
                0x01, 0x01, 0x01, 0x01, 0x03, 0x4d, 0x01, 0x01, 0x03, 0x4d, 0x01, 0x01, 0x03, 0x4d,
                0x01, 0x01, 0x03, 0x5b, 0x3b, 0x00,
            ],
        },
        Golden {
            name: "setpoint",
            seq: 42,
            message: Message::Setpoint(Setpoint {
                target: [167; 3],
                feedforward_pwm: [40; 3],
                expected_current_q4: [182, -16, 0],
                flags: SetpointFlags::LIMIT,
            }),
            wire: &[
                0x04, 0x01, 0x03, 0x2a, 0x02, 0xa7, 0x01, 0x01, 0x02, 0xa7, 0x01, 0x01, 0x02, 0xa7,
                0x01, 0x01, 0x02, 0x28, 0x02, 0x28, 0x02, 0x28, 0x02, 0xb6, 0x03, 0xf0, 0xff, 0x01,
                0x04, 0x01, 0xf4, 0x41, 0x00,
            ],
        },
        Golden {
            name: "pwm",
            seq: 9,
            message: Message::Pwm(Pwm { pwm: [-40; 3] }),
            wire: &[
                0x04, 0x01, 0x04, 0x09, 0x09, 0xd8, 0xff, 0xd8, 0xff, 0xd8, 0xff, 0x1e, 0xd8, 0x00,
            ],
        },
        Golden {
            name: "estop",
            seq: 3,
            message: Message::EStop,
            wire: &[0x04, 0x01, 0x07, 0x03, 0x03, 0xb7, 0x22, 0x00],
        },
        Golden {
            name: "telemetry",
            seq: 0x0102,
            message: Message::Telemetry(Telemetry {
                board_time_us: 1_000_000,
                last_rx_seq: 41,
                counts: [0, 167, -5],
                adc: [512, 530, 498],
                pwm: [0, 60, -12],
                status: StatusBits::ENABLED
                    | StatusBits::CONFIGURED
                    | StatusBits::ENCODERS_SET
                    | StatusBits::LIMIT_1,
                faults: FaultBits::EMPTY,
                mode: Mode::JointPid,
                rx_errors: 0,
            }),
            wire: &[
                0x08, 0x01, 0x82, 0x02, 0x01, 0x40, 0x42, 0x0f, 0x02, 0x29, 0x01, 0x01, 0x01, 0x01,
                0x02, 0xa7, 0x01, 0x01, 0x05, 0xfb, 0xff, 0xff, 0xff, 0x06, 0x02, 0x12, 0x02, 0xf2,
                0x01, 0x01, 0x02, 0x3c, 0x04, 0xf4, 0xff, 0x17, 0x01, 0x01, 0x02, 0x02, 0x03, 0x4f,
                0x9f, 0x00,
            ],
        },
        Golden {
            name: "nack",
            seq: 7,
            message: Message::Nack(Nack {
                seq: 42,
                msg_type: 0x03,
                reason: NackReason::BadField,
                detail: 4,
            }),
            wire: &[
                0x04, 0x01, 0x85, 0x07, 0x02, 0x2a, 0x04, 0x03, 0x04, 0x04, 0x03, 0xc8, 0xb9, 0x00,
            ],
        },
    ]
}

#[test]
fn golden_frames_encode_to_their_bytes() {
    for g in golden() {
        let wire = encode(LINK_VERSION, g.seq, &g.message);
        assert_eq!(wire.as_bytes(), g.wire, "{}", g.name);
    }
}

#[test]
fn golden_frames_decode_to_their_messages() {
    for g in golden() {
        let f = decode(g.wire, LINK_VERSION).expect(g.name);
        assert_eq!((f.seq, f.message), (g.seq, g.message), "{}", g.name);
    }
}

#[test]
fn the_golden_config_is_the_shipped_robot_converted() {
    use super::fixed::{ContinuousGains, FixedGains, filter_alpha_q16, unsigned_q};
    let c = shipped_config();
    c.validate().unwrap();
    let gains = ContinuousGains {
        kp: [0.7; 3],
        ki: [15.0; 3],
        kd: [0.005; 3],
        derivative_filter: 0.02,
    };
    assert_eq!(
        FixedGains::from_continuous(&gains, 1000.0).unwrap(),
        FixedGains::of(&c)
    );
    assert_eq!(
        filter_alpha_q16("current", 0.003, 1000.0).unwrap(),
        c.current_alpha_q16
    );
    let amps_per_count = 5.0 / 1024.0 / 0.185;
    let limiter = 0.5 * amps_per_count * 4.0 / (12.0 / 255.0);
    assert_eq!(
        unsigned_q("limiter", limiter, 12).unwrap(),
        c.limiter_gain_q12
    );
    assert_eq!(
        unsigned_q("margin", 0.3 / amps_per_count, 4).unwrap(),
        c.margin_q4
    );
}
