//! Every PC → board message, its answer, and every Nack reason with its detail.

use super::*;
use crate::link::{
    Hello, Ping, Pwm, SetEncoders, Setpoint, SetpointFlags, StatusBits, frame::decode,
};

#[test]
fn hello_is_answered_with_the_boards_identity_and_leaves_it_idle() {
    let mut b = Bench::boot();
    let (_, answers) = b.send(&Message::Hello(Hello { nonce: 0xFEED_F00D }));
    let [f] = answers.as_slice() else {
        panic!("{answers:?}")
    };
    assert_eq!(f.version, LINK_VERSION);
    let Message::HelloReply(r) = f.message else {
        panic!("{f:?}")
    };
    assert_eq!(r.nonce, 0xFEED_F00D);
    assert_eq!(r.board_id, ID.board_id);
    assert_eq!(r.firmware_version, 0x0100);
    assert_eq!(r.capabilities, ID.capabilities);
    assert_eq!(
        (r.loop_hz, r.joints, r.reset_cause),
        (1000, 3, ID.reset_cause)
    );
    assert_eq!(b.board.mode(), Mode::Idle);
    assert_eq!(
        b.board.faults(),
        FaultBits::RESET,
        "RESET latched from boot"
    );
}

#[test]
fn a_handshake_config_setpoints_and_telemetry_in_memory() {
    let mut b = Bench::boot();
    b.board.boot(&mut b.port);
    assert_eq!(b.port.take_output(), [0], "a delimiter at boot");
    assert!(b.run(20).is_empty(), "no telemetry before a Config");
    let c = Config {
        telemetry_divisor: 5,
        ..config(Mode::Idle)
    };
    b.acked(&Message::Config(c));
    b.inputs.counts = [3, -4, 5];
    b.inputs.adc = [500, 512, 530];
    let t = b.run(20);
    assert_eq!(t.len(), 4);
    let last = t.last().expect("telemetry");
    assert_eq!(last.counts, [3, -4, 5]);
    assert_eq!(last.adc, [500, 512, 530]);
    assert_eq!(last.mode, Mode::Idle);
    assert!(last.status.contains(StatusBits::CONFIGURED));
    assert!(!last.status.contains(StatusBits::ENABLED));
    assert_eq!(last.faults, FaultBits::RESET);
    assert_eq!(
        t[1].board_time_us - t[0].board_time_us,
        5000,
        "the board's µs clock"
    );
    assert_eq!(
        t[0].board_time_us, 25_000,
        "tick 25: 5 after the Config at tick 20"
    );
    assert_eq!(last.last_rx_seq, 0, "the Config was frame 0");

    // Start-up as the host drives it: faults cleared, homed, the joint loop, setpoints.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.acked(&Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }));
    assert_eq!(b.port.take_set_counts(), ([0; 3], 0b111));
    b.inputs.counts = [0; 3];
    b.acked(&Message::Config(Config {
        telemetry_divisor: 2,
        ..config(Mode::JointPid)
    }));
    let (seq, answers) = b.send(&Message::Setpoint(Setpoint {
        target: [100, 0, 0],
        ..Setpoint::default()
    }));
    assert!(answers.is_empty(), "setpoints are not acknowledged");
    let t = b.run(10);
    assert_eq!(t.len(), 5);
    let last = t.last().expect("telemetry");
    assert_eq!(last.last_rx_seq, seq);
    assert!(
        last.status
            .contains(StatusBits::ENABLED | StatusBits::ENCODERS_SET)
    );
    assert!(last.pwm[0] > 0 && last.pwm[1] == 0, "{:?}", last.pwm);
    assert_eq!(last.mode, Mode::JointPid);
}

#[test]
fn config_fields_out_of_range_are_refused_with_delta_cores_offsets_and_change_nothing() {
    let mut b = Bench::boot();
    let good = config(Mode::Idle);
    let bad = [
        Config {
            watchdog_ms: 9,
            ..good
        },
        Config {
            watchdog_ms: 1001,
            ..good
        },
        Config {
            telemetry_divisor: 0,
            ..good
        },
        Config {
            telemetry_divisor: 1001,
            ..good
        },
        Config { pwm_max: 0, ..good },
        Config {
            pwm_max: 256,
            ..good
        },
        Config {
            current_alpha_q16: 0,
            ..good
        },
        Config {
            overcurrent_q4: 0,
            ..good
        },
        Config {
            overcurrent_q4: 16369,
            ..good
        },
        Config {
            adc_zero_q4: [8192, 16369, 8192],
            ..good
        },
        Config {
            count_min: [0, 0, 10],
            count_max: [333, 333, 9],
            ..good
        },
    ];
    for c in bad {
        let Err(LinkError::OutOfRange { offset, .. }) = c.validate() else {
            panic!("{c:?} is valid")
        };
        assert_eq!(
            b.nacked(&Message::Config(c)),
            (NackReason::BadField, offset as u16),
            "{c:?}"
        );
    }
    // Fields delta-core's decoder refuses: an unknown mode, a reserved flag.
    let mut raw = payload(&Message::Config(good));
    raw[0] = 3;
    let seq = b.encoder.next_seq();
    let answers = b.raw(&raw_frame(1, 0x02, seq, &raw));
    assert_eq!(nack_of(seq, 0x02, &answers), (NackReason::BadField, 0));
    raw[0] = 0;
    raw[1] = 0x04;
    let answers = b.raw(&raw_frame(1, 0x02, seq, &raw));
    assert_eq!(nack_of(seq, 0x02, &answers), (NackReason::BadField, 1));
    assert!(
        b.run(5).is_empty(),
        "nothing was applied: still no telemetry"
    );
}

#[test]
fn a_driving_mode_is_refused_while_faults_are_latched_or_without_its_capability() {
    let mut b = Bench::boot();
    assert_eq!(
        b.nacked(&Message::Config(config(Mode::JointPid))),
        (NackReason::Faulted, FaultBits::RESET.0)
    );
    b.start();
    b.acked(&Message::Config(config(Mode::JointPid)));
    assert_eq!(b.board.mode(), Mode::JointPid);

    let mut b = Bench::boot_as(Board::new(Identity {
        capabilities: Capabilities::PWM,
        ..ID
    }));
    b.start();
    assert_eq!(
        b.nacked(&Message::Config(config(Mode::JointPid))),
        (NackReason::Unsupported, Capabilities::JOINT_PID.0)
    );
}

#[test]
fn each_command_is_refused_in_the_modes_that_do_not_take_it() {
    let mut b = Bench::boot();
    b.start();
    let sp = Message::Setpoint(Setpoint::default());
    let pwm = Message::Pwm(Pwm { pwm: [10, 0, 0] });
    assert_eq!(b.nacked(&sp), (NackReason::WrongMode, 0));
    assert_eq!(b.nacked(&pwm), (NackReason::WrongMode, 0));
    b.acked(&Message::Config(config(Mode::Pwm)));
    assert_eq!(b.nacked(&sp), (NackReason::WrongMode, 1));
    b.acked(&Message::Config(config(Mode::JointPid)));
    assert_eq!(b.nacked(&pwm), (NackReason::WrongMode, 2));
    let set = Message::SetEncoders(SetEncoders {
        counts: [1, 2, 3],
        mask: 0b111,
    });
    assert_eq!(b.nacked(&set), (NackReason::WrongMode, 2));
}

#[test]
fn setpoints_and_pwm_outside_the_config_are_refused_by_field_and_the_last_stays() {
    let mut b = Bench::boot();
    b.start();
    let c = config(Mode::JointPid);
    b.acked(&Message::Config(c));
    let good = Setpoint {
        target: [100, 150, 200],
        feedforward_pwm: [10, 20, 30],
        expected_current_q4: [0; 3],
        flags: SetpointFlags::LIMIT,
    };
    let (_, answers) = b.send(&Message::Setpoint(good));
    assert!(answers.is_empty(), "setpoints are not acknowledged");
    let bad = [
        Setpoint {
            target: [100, c.count_max[1] + 1, 200],
            ..good
        },
        Setpoint {
            target: [c.count_min[0] - 1, 150, 200],
            ..good
        },
        Setpoint {
            feedforward_pwm: [10, 20, 256],
            ..good
        },
        Setpoint {
            feedforward_pwm: [-256, 20, 30],
            ..good
        },
    ];
    for s in bad {
        let Err(LinkError::OutOfRange { offset, .. }) = s.validate(&c) else {
            panic!("{s:?} is valid")
        };
        assert_eq!(
            b.nacked(&Message::Setpoint(s)),
            (NackReason::BadField, offset as u16)
        );
    }
    let mut raw = payload(&Message::Setpoint(good));
    raw[24] = 0x03;
    let seq = b.encoder.next_seq();
    let answers = b.raw(&raw_frame(1, 0x03, seq, &raw));
    assert_eq!(nack_of(seq, 0x03, &answers), (NackReason::BadField, 24));

    // The good setpoint is in force: the PID drives towards its targets.
    let pwm = b.tick();
    assert!(pwm.iter().all(|&p| p > 0), "{pwm:?}");

    let c = Config {
        pwm_max: 100,
        ..config(Mode::Pwm)
    };
    b.acked(&Message::Config(c));
    b.send(&Message::Pwm(Pwm { pwm: [50, -100, 0] }));
    assert_eq!(b.tick(), [50, -100, 0]);
    let over = Pwm { pwm: [50, 0, 101] };
    let Err(LinkError::OutOfRange { offset, .. }) = over.validate(&c) else {
        panic!()
    };
    assert_eq!(
        b.nacked(&Message::Pwm(over)),
        (NackReason::BadField, offset as u16)
    );
    assert_eq!(b.tick(), [50, -100, 0], "the last Pwm stays");
    // A later Config that lowers pwm_max clamps the Pwm in force.
    b.acked(&Message::Config(Config { pwm_max: 60, ..c }));
    assert_eq!(b.tick(), [50, -60, 0]);
}

#[test]
fn set_encoders_sets_the_masked_counts_and_refuses_reserved_bits() {
    let mut b = Bench::boot();
    b.start();
    let mut raw = payload(&Message::SetEncoders(SetEncoders {
        counts: [7, 8, 9],
        mask: 0b101,
    }));
    raw[12] = 0x08;
    let seq = b.encoder.next_seq();
    let answers = b.raw(&raw_frame(1, 0x05, seq, &raw));
    assert_eq!(nack_of(seq, 0x05, &answers), (NackReason::BadField, 12));
    assert_eq!(b.port.take_set_counts().1, 0, "refused: nothing set");
    b.acked(&Message::SetEncoders(SetEncoders {
        counts: [7, 8, 9],
        mask: 0b101,
    }));
    let (counts, mask) = b.port.take_set_counts();
    assert_eq!(mask, 0b101);
    assert_eq!((counts[0], counts[2]), (7, 9));
    b.tick();
    assert!(b.board.status().contains(StatusBits::ENCODERS_SET), "homed");
}

#[test]
fn ping_is_answered_at_once_with_both_clocks() {
    let mut b = Bench::boot();
    b.port.now_us = 123_456;
    let (_, answers) = b.send(&Message::Ping(Ping {
        host_time_us: 0xABCD_0123,
    }));
    let [f] = answers.as_slice() else {
        panic!("{answers:?}")
    };
    let Message::Pong(p) = f.message else {
        panic!("{f:?}")
    };
    assert_eq!((p.host_time_us, p.board_time_us), (0xABCD_0123, 123_456));
}

#[test]
fn frames_of_another_version_type_or_length_get_the_nack_delta_core_computes() {
    let mut b = Bench::boot();
    b.start();
    let cases: Vec<(Vec<u8>, u16, u8)> = vec![
        (raw_frame(2, 0x08, 40, &[]), 40, 0x08),         // version 2
        (raw_frame(1, 0x42, 41, &[1, 2, 3]), 41, 0x42),  // unknown code
        (raw_frame(1, 0x82, 42, &[0; 36]), 42, 0x82),    // a board → PC type
        (raw_frame(1, 0x82, 45, &[0xFF; 36]), 45, 0x82), // ... with a field delta-core refuses
        (raw_frame(1, 0x09, 43, &[1, 2, 3, 4, 5]), 43, 0x09), // Ping, 5 bytes
        (raw_frame(1, 0x07, 44, &[9]), 44, 0x07),        // EStop with a payload
    ];
    for (wire, seq, code) in cases {
        let expected = match decode(&wire, LINK_VERSION) {
            Err(LinkError::InvalidField { .. }) | Ok(_) => link::Nack {
                // Intact frames of a type the board never takes.
                seq,
                msg_type: code,
                reason: NackReason::UnknownType,
                detail: code.into(),
            },
            Err(e) => e.nack(seq).expect("answerable"),
        };
        let answers = b.raw(&wire);
        let got = nack_of(seq, code, &answers);
        assert_eq!(got, (expected.reason, expected.detail), "type {code:#x}");
        assert_eq!(
            answers[0].version, LINK_VERSION,
            "answered in its own version"
        );
    }
    assert_eq!(b.board.faults(), FaultBits::EMPTY, "nothing changed");
    let t = b.run(1);
    assert_eq!(
        t[0].last_rx_seq, 44,
        "the version-2 frame did not count as heard"
    );
}

#[test]
fn a_board_of_version_2_stamps_it_and_refuses_version_1() {
    let mut b = Bench::boot_as(Board::with_version(ID, 2));
    let (_, answers) = b.send(&Message::Hello(Hello { nonce: 5 }));
    let [f] = answers.as_slice() else {
        panic!("{answers:?}")
    };
    assert_eq!(f.version, 2);
    assert!(matches!(f.message, Message::HelloReply(r) if r.nonce == 5));
    // A version-1 PC gets a Nack Version, in version 2, naming version 2.
    let mut pc = Encoder::new();
    let wire = pc.encode(&Message::Hello(Hello { nonce: 6 }));
    b.board.receive(&wire, &mut b.port);
    let out = b.port.take_output();
    let mut v1 = Decoder::new();
    let seen: Vec<_> = v1.feed(&out).collect();
    assert!(
        matches!(seen[..], [Err(LinkError::WrongVersion { got: 2, .. })]),
        "{seen:?}"
    );
    let reply: Vec<_> = b.decoder.feed(&out).collect();
    let Ok(Frame {
        message: Message::Nack(n),
        version: 2,
        ..
    }) = reply[0]
    else {
        panic!("{reply:?}")
    };
    assert_eq!(
        (n.seq, n.msg_type, n.reason, n.detail),
        (0, 0x01, NackReason::Version, 2)
    );
}

#[test]
fn corrupt_frames_are_dropped_unanswered_and_counted() {
    let mut b = Bench::boot();
    b.start();
    let mut flipped = b.encoder.encode(&Message::Heartbeat).to_vec();
    flipped[2] ^= 0x10;
    assert!(b.raw(&flipped).is_empty(), "a CRC error is not answered");
    assert!(b.raw(&[0x05, 0x01, 0x00]).is_empty(), "malformed COBS");
    assert!(b.raw(&[0x02, 0x01, 0x00]).is_empty(), "too short");
    assert!(
        b.raw(&[0x11; 100]).is_empty(),
        "oversize: discarded to the delimiter"
    );
    assert!(b.raw(&[0x00]).is_empty());
    let t = b.run(1);
    assert_eq!(t[0].rx_errors, 4);
    // And the link is in step again.
    let (_, answers) = b.send(&Message::Hello(Hello { nonce: 1 }));
    assert!(matches!(answers[0].message, Message::HelloReply(_)));
}

#[test]
fn random_bytes_never_upset_the_board_and_it_answers_after_them() {
    let mut b = Bench::boot();
    let mut rng = crate::rng::Rng::new(11);
    for _ in 0..2000 {
        let n = (rng.uniform() * 80.0) as usize;
        let bytes: Vec<u8> = (0..n)
            .map(|_| {
                // Plenty of zeros, so that many short "frames" end.
                if rng.uniform() < 0.1 {
                    0
                } else {
                    (rng.uniform() * 256.0) as u8
                }
            })
            .collect();
        b.board.receive(&bytes, &mut b.port);
        b.tick();
        b.board.service(&mut b.port);
        let out = b.port.take_output();
        for f in b.decoder.feed(&out) {
            f.expect("valid frames only");
        }
    }
    b.board.receive(&[0], &mut b.port);
    let (_, answers) = b.send(&Message::Hello(Hello { nonce: 9 }));
    assert!(
        answers
            .iter()
            .any(|f| matches!(f.message, Message::HelloReply(r) if r.nonce == 9))
    );
}

#[test]
fn frames_handed_over_whole_are_handled_as_byte_by_byte() {
    let frames = {
        let mut pc = Encoder::new();
        let mut frames = vec![
            pc.encode(&Message::Hello(Hello { nonce: 3 })).to_vec(),
            pc.encode(&Message::Config(config(Mode::Idle))).to_vec(),
            pc.encode(&Message::ClearFaults(ClearFaults {
                mask: FaultBits::ALL,
            }))
            .to_vec(),
            pc.encode(&Message::Setpoint(Setpoint::default())).to_vec(),
            raw_frame(2, 0x08, 9, &[]),
            raw_frame(1, 0x09, 10, &[1, 2]),
            pc.encode(&Message::Ping(Ping { host_time_us: 5 })).to_vec(),
        ];
        let mut bad = pc.encode(&Message::Heartbeat).to_vec();
        bad[1] ^= 4;
        frames.push(bad);
        frames.push(vec![0x05, 0x01, 0x00]);
        frames
    };
    let run = |whole: bool| {
        let mut b = Bench::boot();
        let mut out = Vec::new();
        for f in &frames {
            if whole {
                b.board.receive_frame(&f[..f.len() - 1], &mut b.port);
            } else {
                b.board.receive(f, &mut b.port);
            }
            b.board.service(&mut b.port);
            out.push(b.port.take_output());
        }
        out.push(b.run(1).iter().map(|t| t.rx_errors).collect());
        out
    };
    let (whole, bytes) = (run(true), run(false));
    assert_eq!(whole, bytes);
    assert_eq!(whole.last(), Some(&vec![2u8]), "2 corrupt");
}
