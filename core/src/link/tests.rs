//! Property tests of the whole link: every message round-trips, every single-bit flip and every
//! truncation of a frame is caught, and the streaming decoder, fed anything in chunks of any size,
//! never panics, never yields a frame that was not sent, and is back in step after garbage
//! (`fuzz.rs` adds a long mixed stream).

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::RngSeed;

use super::bits::{Capabilities, ConfigFlags, FaultBits, SetpointFlags, StatusBits};
use super::command::{ClearFaults, Hello, Ping, Pwm, SetEncoders, Setpoint};
use super::config::{Config, Mode};
use super::decoder::Decoder;
use super::frame::{self, DELIMITER, Frame, encode};
use super::layout::Ty;
use super::message::{Message, MessageType};
use super::report::{Ack, FaultReport, HelloReply, NO_JOINT, Nack, NackReason, Pong, Telemetry};
use super::{LINK_VERSION, LinkError};

fn arb_mode() -> impl Strategy<Value = Mode> {
    prop::sample::select(Mode::ALL.to_vec())
}

prop_compose! {
    fn arb_config()(
        mode in arb_mode(),
        compliance in any::<bool>(),
        head in any::<[u16; 4]>(),
        gains in any::<[[u16; 3]; 3]>(),
        tail in any::<[u16; 5]>(),
        adc_zero_q4 in any::<[u16; 3]>(),
        count_min in any::<[i32; 3]>(),
        count_max in any::<[i32; 3]>(),
    ) -> Config {
        Config {
            mode,
            flags: if compliance { ConfigFlags::COMPLIANCE } else { ConfigFlags::EMPTY },
            watchdog_ms: head[0],
            telemetry_divisor: head[1],
            pwm_max: head[2],
            dead_band: head[3],
            kp_q8: gains[0],
            ki_q16: gains[1],
            kd_q8: gains[2],
            derivative_alpha_q16: tail[0],
            current_alpha_q16: tail[1],
            limiter_gain_q12: tail[2],
            margin_q4: tail[3],
            overcurrent_q4: tail[4],
            adc_zero_q4,
            count_min,
            count_max,
        }
    }
}

fn pc_message() -> impl Strategy<Value = Message> {
    prop_oneof![
        any::<u32>().prop_map(|nonce| Message::Hello(Hello { nonce })),
        arb_config().prop_map(Message::Config),
        (
            any::<[i32; 3]>(),
            any::<[i16; 3]>(),
            any::<[i16; 3]>(),
            any::<bool>()
        )
            .prop_map(|(target, feedforward_pwm, expected_current_q4, limit)| {
                Message::Setpoint(Setpoint {
                    target,
                    feedforward_pwm,
                    expected_current_q4,
                    flags: if limit {
                        SetpointFlags::LIMIT
                    } else {
                        SetpointFlags::EMPTY
                    },
                })
            }),
        any::<[i16; 3]>().prop_map(|pwm| Message::Pwm(Pwm { pwm })),
        (any::<[i32; 3]>(), 0u8..8)
            .prop_map(|(counts, mask)| Message::SetEncoders(SetEncoders { counts, mask })),
        any::<u16>().prop_map(|m| Message::ClearFaults(ClearFaults { mask: FaultBits(m) })),
        Just(Message::EStop),
        Just(Message::Heartbeat),
        any::<u32>().prop_map(|host_time_us| Message::Ping(Ping { host_time_us })),
    ]
}

fn board_message() -> impl Strategy<Value = Message> {
    prop_oneof![
        (any::<[u32; 2]>(), any::<[u16; 3]>(), any::<[u8; 2]>()).prop_map(|(a, b, c)| {
            Message::HelloReply(HelloReply {
                nonce: a[0],
                board_id: a[1],
                firmware_version: b[0],
                capabilities: Capabilities(b[1]),
                loop_hz: b[2],
                joints: c[0],
                reset_cause: c[1],
            })
        }),
        (
            (any::<u32>(), any::<u16>(), any::<[i32; 3]>()),
            (any::<[u16; 3]>(), any::<[i16; 3]>(), any::<[u16; 2]>()),
            (arb_mode(), any::<u8>()),
        )
            .prop_map(|((t, seq, counts), (adc, pwm, bits), (mode, rx_errors))| {
                Message::Telemetry(Telemetry {
                    board_time_us: t,
                    last_rx_seq: seq,
                    counts,
                    adc,
                    pwm,
                    status: StatusBits(bits[0]),
                    faults: FaultBits(bits[1]),
                    mode,
                    rx_errors,
                })
            }),
        any::<[u32; 2]>().prop_map(|t| Message::Pong(Pong {
            host_time_us: t[0],
            board_time_us: t[1],
        })),
        (
            any::<u16>(),
            prop::sample::select(MessageType::ALL.to_vec())
        )
            .prop_map(|(seq, msg_type)| Message::Ack(Ack { seq, msg_type })),
        (
            any::<u16>(),
            any::<u8>(),
            prop::sample::select(NackReason::ALL.to_vec()),
            any::<u16>()
        )
            .prop_map(|(seq, msg_type, reason, detail)| Message::Nack(Nack {
                seq,
                msg_type,
                reason,
                detail,
            })),
        (
            any::<u32>(),
            any::<[u16; 2]>(),
            prop_oneof![0u8..3, Just(NO_JOINT)]
        )
            .prop_map(|(t, bits, joint)| Message::Fault(FaultReport {
                board_time_us: t,
                latched: FaultBits(bits[0]),
                raised: FaultBits(bits[1]),
                joint,
            })),
    ]
}

pub(super) fn any_message() -> impl Strategy<Value = Message> {
    prop_oneof![pc_message(), board_message()]
}

/// Everything a decoder makes of `bytes`, fed as one chunk.
fn decode_all(bytes: &[u8]) -> Vec<Result<Frame, LinkError>> {
    Decoder::new().feed(bytes).collect()
}

/// A fixed seed for the properties whose guarantee is probabilistic (a CRC-16 passes a random
/// corruption once in 65 536): the same cases every run, so CI cannot flake.
pub(super) fn fixed(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x00DE_17A1),
        ..ProptestConfig::default()
    }
}

proptest! {
    #[test]
    fn every_message_round_trips(m in any_message(), seq in any::<u16>()) {
        let wire = encode(LINK_VERSION, seq, &m);
        prop_assert_eq!(wire.len(), m.message_type().wire_size());
        prop_assert_eq!(wire.iter().filter(|&&b| b == DELIMITER).count(), 1);
        prop_assert_eq!(wire.last(), Some(&DELIMITER));
        let frames = decode_all(&wire);
        prop_assert_eq!(frames, vec![Ok(Frame { version: LINK_VERSION, seq, message: m })]);
    }

    #[test]
    fn frames_split_anywhere_arrive_whole_and_in_order(
        ms in prop::collection::vec(any_message(), 1..12),
        cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..20),
    ) {
        let stream: Vec<u8> = ms.iter().enumerate()
            .flat_map(|(i, m)| encode(LINK_VERSION, i as u16, m).as_bytes().to_vec())
            .collect();
        let mut points: Vec<usize> = cuts.iter().map(|c| c.index(stream.len() + 1)).collect();
        points.extend([0, stream.len()]);
        points.sort_unstable();
        let mut d = Decoder::new();
        let mut got = Vec::new();
        for w in points.windows(2) {
            got.extend(d.feed(&stream[w[0]..w[1]]).map(|r| r.map(|f| f.message)));
        }
        prop_assert_eq!(got, ms.into_iter().map(Ok).collect::<Vec<_>>());
        prop_assert_eq!(d.pending(), 0);
    }

    #[test]
    fn random_chunks_never_panic(chunks in prop::collection::vec(prop::collection::vec(any::<u8>(), 0..300), 0..20)) {
        let mut d = Decoder::new();
        let mut results = 0u64;
        for c in &chunks {
            results += d.feed(c).count() as u64;
        }
        let s = *d.stats();
        prop_assert_eq!(s.bytes, chunks.iter().map(Vec::len).sum::<usize>() as u64);
        // Every result is counted once, as a frame or as the kind of error it was.
        prop_assert_eq!(s.frames + s.dropped(), results);
        prop_assert!(d.pending() <= s.bytes as usize);
    }
}

proptest! {
    #![proptest_config(fixed(256))]

    #[test]
    fn every_single_bit_flip_is_detected(m in any_message(), seq in any::<u16>()) {
        let wire = encode(LINK_VERSION, seq, &m);
        for bit in 0..wire.len() * 8 {
            let mut bad = wire.as_bytes().to_vec();
            bad[bit / 8] ^= 1 << (bit % 8);
            // A flip of the delimiter leaves the frame open: end it as the next frame would.
            bad.push(DELIMITER);
            let accepted: Vec<_> = decode_all(&bad).into_iter().filter_map(Result::ok).collect();
            prop_assert!(accepted.is_empty(), "bit {} of {:02x?} accepted as {:?}", bit, wire, accepted);
        }
    }

    #[test]
    fn every_truncation_is_detected(m in any_message(), seq in any::<u16>()) {
        let wire = encode(LINK_VERSION, seq, &m);
        for keep in 0..wire.len() - 1 {
            let mut cut = wire[..keep].to_vec();
            cut.push(DELIMITER);
            let accepted: Vec<_> = decode_all(&cut).into_iter().filter_map(Result::ok).collect();
            prop_assert!(accepted.is_empty(), "{} of {} bytes accepted", keep, wire.len());
        }
    }

    #[test]
    fn random_bytes_never_make_a_frame(soup in prop::collection::vec(any::<u8>(), 0..2000)) {
        prop_assert!(decode_all(&soup).iter().all(Result::is_err));
    }

    #[test]
    fn a_frame_after_garbage_and_a_delimiter_is_received(
        garbage in prop::collection::vec(any::<u8>(), 0..400),
        m in any_message(),
    ) {
        let mut stream = garbage;
        stream.push(DELIMITER);
        stream.extend_from_slice(&encode(LINK_VERSION, 1, &m));
        let last = decode_all(&stream).pop();
        prop_assert_eq!(last.map(|r| r.map(|f| f.message)), Some(Ok(m)));
    }
}

/// Each payload's bytes, read back through its `FIELDS` table, give the message's own values in
/// table order: the table (which the docs and the C header print) is what the encoder writes.
#[test]
fn layout_tables_describe_the_encoded_bytes() {
    let mut runner = proptest::test_runner::TestRunner::new(fixed(1));
    let strategy = any_message();
    for _ in 0..500 {
        let m = strategy.new_tree(&mut runner).expect("strategy").current();
        let t = m.message_type();
        let (body, n) = frame::body(LINK_VERSION, 0, &m);
        let payload = &body[4..n - 2];
        assert_eq!(payload.len(), t.payload_size(), "{t:?}");
        let mut from_table = Vec::new();
        let mut at = 0;
        for f in t.fields() {
            for _ in 0..f.count {
                let b = &payload[at..at + f.ty.size()];
                from_table.push(match f.ty {
                    Ty::U8 => i64::from(b[0]),
                    Ty::U16 => i64::from(u16::from_le_bytes([b[0], b[1]])),
                    Ty::I16 => i64::from(i16::from_le_bytes([b[0], b[1]])),
                    Ty::U32 => i64::from(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                    Ty::I32 => i64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])),
                });
                at += f.ty.size();
            }
        }
        assert_eq!(from_table, values(&m), "{t:?}");
    }
}

/// A message's field values in declaration order, as the `FIELDS` tables list them.
fn values(m: &Message) -> Vec<i64> {
    let mut v: Vec<i64> = Vec::new();
    let mut one = |x: i64| v.push(x);
    macro_rules! put { ($($e:expr),*) => {{ $( one(i64::from($e)); )* }}; }
    macro_rules! put3 { ($($e:expr),*) => {{ $( for x in $e { one(i64::from(x)); } )* }}; }
    match m {
        Message::Hello(h) => put!(h.nonce),
        Message::Config(c) => {
            put!(
                c.mode as u8,
                c.flags.bits(),
                c.watchdog_ms,
                c.telemetry_divisor,
                c.pwm_max,
                c.dead_band
            );
            put3!(c.kp_q8, c.ki_q16, c.kd_q8);
            put!(
                c.derivative_alpha_q16,
                c.current_alpha_q16,
                c.limiter_gain_q12,
                c.margin_q4,
                c.overcurrent_q4
            );
            put3!(c.adc_zero_q4, c.count_min, c.count_max);
        }
        Message::Setpoint(s) => {
            put3!(s.target, s.feedforward_pwm, s.expected_current_q4);
            put!(s.flags.bits());
        }
        Message::Pwm(p) => put3!(p.pwm),
        Message::SetEncoders(s) => {
            put3!(s.counts);
            put!(s.mask);
        }
        Message::ClearFaults(c) => put!(c.mask.bits()),
        Message::EStop | Message::Heartbeat => {}
        Message::Ping(p) => put!(p.host_time_us),
        Message::HelloReply(h) => put!(
            h.nonce,
            h.board_id,
            h.firmware_version,
            h.capabilities.bits(),
            h.loop_hz,
            h.joints,
            h.reset_cause
        ),
        Message::Telemetry(t) => {
            put!(t.board_time_us, t.last_rx_seq);
            put3!(t.counts, t.adc, t.pwm);
            put!(t.status.bits(), t.faults.bits(), t.mode as u8, t.rx_errors);
        }
        Message::Pong(p) => put!(p.host_time_us, p.board_time_us),
        Message::Ack(a) => put!(a.seq, a.msg_type.code()),
        Message::Nack(n) => put!(n.seq, n.msg_type, n.reason as u8, n.detail),
        Message::Fault(f) => put!(f.board_time_us, f.latched.bits(), f.raised.bits(), f.joint),
    }
    v
}

#[test]
fn undefined_field_values_are_refused_with_their_offset() {
    // Telemetry.mode = 7, at payload offset 34.
    let m = Message::Telemetry(Telemetry::default());
    let (mut body, n) = frame::body(LINK_VERSION, 4, &m);
    body[4 + 34] = 7;
    let crc = super::crc::crc16(&body[..n - 2]);
    body[n - 2..n].copy_from_slice(&crc.to_le_bytes());
    let err = frame::decode_body(&body[..n], LINK_VERSION).unwrap_err();
    assert_eq!(
        err,
        LinkError::InvalidField {
            msg_type: MessageType::Telemetry,
            seq: 4,
            field: "mode",
            offset: 34,
            value: 7
        }
    );
    let nack = err.nack(0).expect("a bad field is answered");
    assert_eq!(
        (nack.seq, nack.reason, nack.detail),
        (4, NackReason::BadField, 34)
    );
}

#[test]
fn a_board_of_another_version_is_recognised_from_its_hello_reply() {
    // The emulator with --protocol-version 2 answers in its own version.
    let reply = Message::HelloReply(HelloReply::default());
    let wire = encode(2, 0, &reply);
    let mut pc = Decoder::new();
    let got: Vec<_> = pc.feed(&wire).collect();
    assert!(
        matches!(
            got[..],
            [Err(LinkError::WrongVersion {
                got: 2,
                expected: 1,
                msg_type: 0x81,
                ..
            })]
        ),
        "{got:?}"
    );
    assert_eq!(pc.stats().wrong_version, 1);
    // And a board of version 2 answers a version-1 frame with a Nack naming its version.
    let mut board = Decoder::with_version(2);
    let hello = encode(LINK_VERSION, 9, &Message::Hello(Hello { nonce: 1 }));
    let err = board.feed(&hello).next().expect("a frame").unwrap_err();
    let nack = err.nack(0).expect("answered");
    assert_eq!(
        (nack.seq, nack.msg_type, nack.reason, nack.detail),
        (9, 0x01, NackReason::Version, 2)
    );
}

#[test]
fn corrupt_frames_get_no_nack() {
    for e in [
        LinkError::Crc {
            computed: 1,
            received: 2,
        },
        LinkError::Cobs { len: 3 },
        LinkError::TooShort { len: 2 },
        LinkError::Oversize { len: 300, max: 255 },
    ] {
        assert_eq!(e.nack(0), None, "{e:?}");
    }
}
