//! The firmware's protocol handling (`firmware/src/board.c`, compiled for the host) against
//! delta-core's reference implementation of the link: every PC → board message, every Nack reason
//! with the detail delta-core computes for the same error, faults, the watchdog and telemetry.

use delta_core::link::{
    self, Capabilities, ClearFaults, Config, FaultBits, Frame, Hello, LINK_VERSION, LinkError,
    Message, MessageType, Mode, NackReason, Ping, Pwm, SetEncoders, Setpoint, SetpointFlags,
    StatusBits, Telemetry,
};
use delta_core::robot::RobotDescription;
use delta_hil::firmware_host::{BoardIdentity, BoardInputs, HostBoard, layouts_match};
use delta_hil::pc;

/// A host board and a PC to talk to it.
struct Bench {
    board: HostBoard,
    pc: pc::Client,
    inputs: BoardInputs,
    /// Telemetry that came with answers (kept apart from them).
    telemetry: Vec<Telemetry>,
}

const ID: BoardIdentity = BoardIdentity {
    board_id: 0xB0A4D,
    capabilities: Capabilities::PWM.0 | Capabilities::JOINT_PID.0 | Capabilities::CURRENT_LIMIT.0,
    reset_cause: 0b10,
};

impl Bench {
    fn boot() -> Self {
        Self {
            board: HostBoard::boot(ID),
            pc: pc::Client::new(),
            inputs: BoardInputs {
                adc: [512; 3],
                adc_valid: 1,
                ..BoardInputs::default()
            },
            telemetry: Vec::new(),
        }
    }

    /// Sends raw bytes, runs the main loop once, returns every frame the board answered.
    fn raw(&mut self, bytes: &[u8]) -> Vec<Frame> {
        self.board.receive(bytes);
        self.board.service();
        self.frames()
    }

    /// What the board sent, telemetry set aside.
    fn frames(&mut self) -> Vec<Frame> {
        let out = self.board.take_output();
        let mut frames = Vec::new();
        for f in self.pc.decode(&out) {
            let f = f.expect("the board sends valid frames");
            match f.message {
                Message::Telemetry(t) => self.telemetry.push(t),
                _ => frames.push(f),
            }
        }
        frames
    }

    /// Sends `message`; returns its seq and the answers.
    fn send(&mut self, message: &Message) -> (u16, Vec<Frame>) {
        let seq = self.pc.next_seq();
        let bytes = self.pc.frame(message);
        (seq, self.raw(&bytes))
    }

    /// Sends `message` and expects exactly an Ack of it.
    fn acked(&mut self, message: &Message) {
        let (seq, answers) = self.send(message);
        match answers.as_slice() {
            [f] => match &f.message {
                Message::Ack(a) => {
                    assert_eq!((a.seq, a.msg_type), (seq, message.message_type()));
                }
                other => panic!("{message:?} answered {other:?}"),
            },
            other => panic!("{message:?} answered {other:?}"),
        }
    }

    /// Sends `message` and expects exactly one Nack; returns (reason, detail).
    fn nacked(&mut self, message: &Message) -> (NackReason, u16) {
        let (seq, answers) = self.send(message);
        self.nack_of(seq, message.message_type().code(), &answers)
    }

    fn nack_of(&self, seq: u16, code: u8, answers: &[Frame]) -> (NackReason, u16) {
        match answers {
            [f] => match &f.message {
                Message::Nack(n) => {
                    assert_eq!((n.seq, n.msg_type), (seq, code), "{n:?}");
                    (n.reason, n.detail)
                }
                other => panic!("expected a Nack, got {other:?}"),
            },
            other => panic!("expected one Nack, got {other:?}"),
        }
    }

    fn tick(&mut self) -> [i16; 3] {
        self.board.tick(&self.inputs)
    }

    /// `n` ticks, then a heartbeat for the watchdog; returns what the board sent meanwhile.
    fn fed_ticks(&mut self, n: u32) -> Vec<Frame> {
        for _ in 0..n {
            self.tick();
        }
        self.send(&Message::Heartbeat).1
    }

    /// Idle config, faults cleared: the start-up of SERIAL.md section 11, step 1.
    fn start(&mut self) {
        self.acked(&Message::Config(config(Mode::Idle)));
        self.acked(&Message::ClearFaults(ClearFaults {
            mask: FaultBits::ALL,
        }));
    }

    /// Runs ticks (with the main loop after each) and returns the telemetry they sent.
    fn run(&mut self, ticks: u32) -> Vec<Telemetry> {
        self.telemetry.clear();
        for _ in 0..ticks {
            self.tick();
            self.board.service();
            self.frames();
        }
        std::mem::take(&mut self.telemetry)
    }
}

fn robot() -> RobotDescription {
    RobotDescription::vca_delta()
}

fn config(mode: Mode) -> Config {
    pc::config(&robot(), mode, 1).expect("the shipped robot's config")
}

/// A frame of any type code and payload, as a peer of `version` would send it.
fn raw_frame(version: u8, code: u8, seq: u16, payload: &[u8]) -> Vec<u8> {
    let mut body = vec![version, code];
    body.extend_from_slice(&seq.to_le_bytes());
    body.extend_from_slice(payload);
    let crc = link::crc::crc16(&body);
    body.extend_from_slice(&crc.to_le_bytes());
    let mut wire = vec![0u8; body.len() + 2];
    let n = link::cobs::encode(&body, &mut wire).expect("fits");
    wire.truncate(n);
    wire.push(0);
    wire
}

/// The payload bytes delta-core writes for `message`.
fn payload(message: &Message) -> Vec<u8> {
    let (body, n) = link::frame::body(LINK_VERSION, 0, message);
    body[4..n - 2].to_vec()
}

#[test]
fn the_rust_mirrors_of_the_c_structs_have_their_sizes() {
    assert!(layouts_match());
}

#[test]
fn hello_is_answered_in_version_1_with_the_boards_identity_and_leaves_it_idle() {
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
    assert_eq!(r.capabilities.0, ID.capabilities);
    assert_eq!(
        (r.loop_hz, r.joints, r.reset_cause),
        (1000, 3, ID.reset_cause)
    );
    assert_eq!(b.board.mode(), 0);
    assert_eq!(
        b.board.faults(),
        FaultBits::RESET.0,
        "RESET latched from boot"
    );
}

#[test]
fn telemetry_starts_with_the_first_config_and_comes_every_divisor_ticks() {
    let mut b = Bench::boot();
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
    assert_eq!(t[1].board_time_us - t[0].board_time_us, 5000);
    assert_eq!(last.last_rx_seq, 0, "the Config was frame 0");
}

#[test]
fn config_fields_out_of_range_are_refused_with_delta_cores_offsets_and_change_nothing() {
    let mut b = Bench::boot();
    let good = config(Mode::Idle);
    let bad: Vec<(&str, Config)> = vec![
        (
            "watchdog low",
            Config {
                watchdog_ms: 9,
                ..good
            },
        ),
        (
            "watchdog high",
            Config {
                watchdog_ms: 1001,
                ..good
            },
        ),
        (
            "divisor 0",
            Config {
                telemetry_divisor: 0,
                ..good
            },
        ),
        (
            "divisor high",
            Config {
                telemetry_divisor: 1001,
                ..good
            },
        ),
        ("pwm_max 0", Config { pwm_max: 0, ..good }),
        (
            "pwm_max high",
            Config {
                pwm_max: 256,
                ..good
            },
        ),
        (
            "current alpha 0",
            Config {
                current_alpha_q16: 0,
                ..good
            },
        ),
        (
            "overcurrent 0",
            Config {
                overcurrent_q4: 0,
                ..good
            },
        ),
        (
            "overcurrent high",
            Config {
                overcurrent_q4: 16369,
                ..good
            },
        ),
        (
            "zero 1",
            Config {
                adc_zero_q4: [8192, 16369, 8192],
                ..good
            },
        ),
        (
            "limits 2",
            Config {
                count_min: [0, 0, 10],
                count_max: [333, 333, 9],
                ..good
            },
        ),
    ];
    for (what, c) in bad {
        let LinkError::OutOfRange { offset, .. } = c.validate().expect_err(what) else {
            panic!("{what}")
        };
        assert_eq!(
            b.nacked(&Message::Config(c)),
            (NackReason::BadField, offset as u16),
            "{what}"
        );
    }
    // Fields delta-core's decoder refuses: an unknown mode, a reserved flag.
    let mut raw = payload(&Message::Config(good));
    raw[0] = 3;
    let seq = b.pc.next_seq();
    let answers = b.raw(&raw_frame(1, 0x02, seq, &raw));
    assert_eq!(b.nack_of(seq, 0x02, &answers), (NackReason::BadField, 0));
    raw[0] = 0;
    raw[1] = 0x04;
    let answers = b.raw(&raw_frame(1, 0x02, seq, &raw));
    assert_eq!(b.nack_of(seq, 0x02, &answers), (NackReason::BadField, 1));
    assert!(
        b.run(5).is_empty(),
        "nothing was applied: still no telemetry"
    );
}

#[test]
fn a_driving_mode_is_refused_while_faults_are_latched() {
    let mut b = Bench::boot();
    assert_eq!(
        b.nacked(&Message::Config(config(Mode::JointPid))),
        (NackReason::Faulted, FaultBits::RESET.0)
    );
    b.start();
    b.acked(&Message::Config(config(Mode::JointPid)));
    assert_eq!(b.board.mode(), Mode::JointPid as u8);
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
        let LinkError::OutOfRange { offset, .. } = s.validate(&c).expect_err("bad setpoint") else {
            panic!()
        };
        assert_eq!(
            b.nacked(&Message::Setpoint(s)),
            (NackReason::BadField, offset as u16)
        );
    }
    let mut raw = payload(&Message::Setpoint(good));
    raw[24] = 0x03;
    let seq = b.pc.next_seq();
    let answers = b.raw(&raw_frame(1, 0x03, seq, &raw));
    assert_eq!(b.nack_of(seq, 0x03, &answers), (NackReason::BadField, 24));

    // The good setpoint is in force: the PID drives towards its targets.
    let pwm = b.tick();
    assert!(pwm.iter().all(|&p| p > 0), "{pwm:?}");

    b.acked(&Message::Config(Config {
        pwm_max: 100,
        ..config(Mode::Pwm)
    }));
    b.send(&Message::Pwm(Pwm { pwm: [50, -100, 0] }));
    assert_eq!(b.tick(), [50, -100, 0]);
    let over = Pwm { pwm: [50, 0, 101] };
    let c = Config {
        pwm_max: 100,
        ..config(Mode::Pwm)
    };
    let LinkError::OutOfRange { offset, .. } = over.validate(&c).expect_err("over") else {
        panic!()
    };
    assert_eq!(
        b.nacked(&Message::Pwm(over)),
        (NackReason::BadField, offset as u16)
    );
    assert_eq!(b.tick(), [50, -100, 0], "the last Pwm stays");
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
    let seq = b.pc.next_seq();
    let answers = b.raw(&raw_frame(1, 0x05, seq, &raw));
    assert_eq!(b.nack_of(seq, 0x05, &answers), (NackReason::BadField, 12));
    assert_eq!(b.board.take_set_counts().1, 0, "refused: nothing set");
    b.acked(&Message::SetEncoders(SetEncoders {
        counts: [7, 8, 9],
        mask: 0b101,
    }));
    let (counts, mask) = b.board.take_set_counts();
    assert_eq!(mask, 0b101);
    assert_eq!((counts[0], counts[2]), (7, 9));
    b.tick();
    assert!(
        StatusBits(b.board.status()).contains(StatusBits::ENCODERS_SET),
        "homed"
    );
}

#[test]
fn estop_zeroes_the_coils_at_once_latches_and_reports_the_fault() {
    let mut b = Bench::boot();
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    b.send(&Message::Pwm(Pwm { pwm: [80, 80, 80] }));
    assert_eq!(b.tick(), [80; 3]);
    let before = b.board.pwm_off_calls();
    let (seq, answers) = b.send(&Message::EStop);
    assert_eq!(
        b.board.pwm_off_calls(),
        before + 1,
        "outputs off before the next tick"
    );
    let acks: Vec<_> = answers
        .iter()
        .filter_map(|f| match f.message {
            Message::Ack(a) => Some(a),
            _ => None,
        })
        .collect();
    assert_eq!(acks.len(), 1);
    assert_eq!(acks[0].seq, seq);
    let fault = answers
        .iter()
        .find_map(|f| match f.message {
            Message::Fault(r) => Some(r),
            _ => None,
        })
        .expect("a Fault frame");
    assert_eq!(fault.raised, FaultBits::ESTOP);
    assert_eq!(fault.joint, 0xFF);
    assert_eq!(b.tick(), [0; 3]);
    assert_eq!(b.board.mode(), 0);
    assert_eq!(
        b.nacked(&Message::Config(config(Mode::Pwm))),
        (NackReason::Faulted, FaultBits::ESTOP.0)
    );
    // Once cleared, driving is possible again, and the loop starts from zero.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ESTOP,
    }));
    b.acked(&Message::Config(config(Mode::JointPid)));
    assert_eq!(b.tick(), [0; 3], "holding where it is, from zero PWM");
}

#[test]
fn ping_is_answered_at_once_with_both_clocks() {
    let mut b = Bench::boot();
    b.board.set_time_us(123_456);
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
fn the_watchdog_zeroes_the_pwm_after_watchdog_ms_of_silence_and_heartbeats_feed_it() {
    let mut b = Bench::boot();
    b.start();
    b.acked(&Message::Config(config(Mode::Pwm)));
    b.send(&Message::Pwm(Pwm { pwm: [40, 40, 40] }));
    // Heartbeats every 30 ms keep it alive for 200 ms.
    for _ in 0..200 / 30 {
        for _ in 0..30 {
            assert_eq!(b.tick(), [40; 3]);
        }
        let (_, answers) = b.send(&Message::Heartbeat);
        assert!(answers.is_empty());
    }
    // Then silence: PWM until 50 ms have passed, zero on the tick after.
    let mut ticks = 0;
    while b.tick() == [40; 3] {
        ticks += 1;
        assert!(ticks <= 60, "still driving after {ticks} ms");
    }
    assert_eq!(ticks, 50, "tripped on the 51st tick without a frame");
    assert_eq!(
        b.board.faults() & FaultBits::WATCHDOG.0,
        FaultBits::WATCHDOG.0
    );
    assert_eq!(b.board.mode(), 0);
    b.board.service();
    let fault = b
        .frames()
        .into_iter()
        .find_map(|f| match f.message {
            Message::Fault(r) => Some(r),
            _ => None,
        })
        .expect("a Fault frame");
    assert_eq!(fault.raised, FaultBits::WATCHDOG);
    // In Idle the watchdog does not trip.
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.run(200);
    assert_eq!(b.board.faults(), 0);
}

#[test]
fn frames_of_another_version_type_or_length_get_the_nack_delta_core_computes() {
    let mut b = Bench::boot();
    b.start();
    let cases: Vec<(Vec<u8>, u16, u8)> = vec![
        (raw_frame(2, 0x08, 40, &[]), 40, 0x08),        // version 2
        (raw_frame(1, 0x42, 41, &[1, 2, 3]), 41, 0x42), // unknown code
        (raw_frame(1, 0x82, 42, &[0; 36]), 42, 0x82),   // a board → PC type
        (raw_frame(1, 0x09, 43, &[1, 2, 3, 4, 5]), 43, 0x09), // Ping, 5 bytes
        (raw_frame(1, 0x07, 44, &[9]), 44, 0x07),       // EStop with a payload
    ];
    for (wire, seq, code) in cases {
        let expected = match link::frame::decode(&wire, LINK_VERSION) {
            Err(e) => e.nack(seq).expect("answerable"),
            Ok(f) => {
                // Intact frames of a type the board never takes.
                assert!(f.message.message_type().from_board(), "{f:?}");
                link::Nack {
                    seq,
                    msg_type: code,
                    reason: NackReason::UnknownType,
                    detail: code.into(),
                }
            }
        };
        let answers = b.raw(&wire);
        let got = b.nack_of(seq, code, &answers);
        assert_eq!(got, (expected.reason, expected.detail), "type {code:#x}");
        assert_eq!(
            answers[0].version, LINK_VERSION,
            "answered in its own version"
        );
    }
    assert_eq!(b.board.faults(), 0, "nothing changed");
}

#[test]
fn corrupt_frames_are_dropped_unanswered_and_counted() {
    let mut b = Bench::boot();
    b.start();
    let good = b.pc.frame(&Message::Heartbeat);
    let mut flipped = good.clone();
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
fn the_limit_and_saturation_show_in_status_and_overcurrent_latches_per_joint() {
    let mut b = Bench::boot();
    b.start();
    let c = Config {
        overcurrent_q4: 16 * 100,
        ..config(Mode::JointPid)
    };
    b.acked(&Message::Config(c));
    // Far target: saturates after the integrator winds up.
    b.send(&Message::Setpoint(Setpoint {
        target: [c.count_max[0], 0, 0],
        feedforward_pwm: [0; 3],
        expected_current_q4: [0; 3],
        flags: SetpointFlags::EMPTY,
    }));
    let mut saturated = false;
    for _ in 0..100 {
        b.fed_ticks(10);
        saturated |= StatusBits(b.board.status()).contains(StatusBits::saturated(0));
    }
    assert!(saturated, "joint 0 saturates towards a far target");
    // The current far above the expected current, the PID pushing: the limit acts.
    b.send(&Message::Setpoint(Setpoint {
        target: [c.count_max[0], 0, 0],
        feedforward_pwm: [0; 3],
        expected_current_q4: [0; 3],
        flags: SetpointFlags::LIMIT,
    }));
    b.inputs.adc = [560, 512, 512];
    b.tick();
    b.tick();
    assert!(StatusBits(b.board.status()).contains(StatusBits::limit(0)));
    // And beyond the overcurrent threshold: fault, joint named, coils off.
    b.inputs.adc = [512, 512, 700];
    let sent = b.fed_ticks(20);
    assert_eq!(b.board.mode(), 0);
    let fault = sent
        .into_iter()
        .find_map(|f| match f.message {
            Message::Fault(r) => Some(r),
            _ => None,
        })
        .expect("Fault");
    assert_eq!((fault.raised, fault.joint), (FaultBits::OVERCURRENT, 2));
}

#[test]
fn sensor_and_encoder_faults_name_their_joint() {
    let mut b = Bench::boot();
    b.start();
    b.inputs.adc = [512, 0, 512];
    b.tick();
    b.board.service();
    let f = b.frames();
    let Message::Fault(r) = f[0].message else {
        panic!("{f:?}")
    };
    assert_eq!((r.raised, r.joint), (FaultBits::ADC, 1));
    b.inputs.adc = [512; 3];
    b.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    b.inputs.encoder_errors = 0b100;
    b.tick();
    b.inputs.encoder_errors = 0;
    b.board.service();
    let f = b.frames();
    let Message::Fault(r) = f[0].message else {
        panic!("{f:?}")
    };
    assert_eq!((r.raised, r.joint), (FaultBits::ENCODER, 2));
    assert_eq!(
        b.board.faults(),
        FaultBits::ENCODER.0,
        "ADC cleared, its cause gone"
    );
}

#[test]
fn random_bytes_never_upset_the_board_and_it_answers_after_them() {
    let mut b = Bench::boot();
    let mut rng = delta_core::rng::Rng::new(11);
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
        b.board.receive(&bytes);
        b.tick();
        b.board.service();
        // Whatever it sent must be valid frames.
        let out = b.board.take_output();
        for f in b.pc.decode(&out) {
            f.expect("valid frames only");
        }
    }
    b.board.receive(&[0]);
    let (_, answers) = b.send(&Message::Hello(Hello { nonce: 9 }));
    assert!(
        answers
            .iter()
            .any(|f| matches!(f.message, Message::HelloReply(r) if r.nonce == 9))
    );
    assert_eq!(MessageType::from_code(0x81), Some(MessageType::HelloReply));
}

#[test]
fn frames_handed_over_whole_are_handled_as_byte_by_byte() {
    // The firmware's UART interrupt collects frames itself and hands them to board_rx_frame; the
    // host tests above feed board_rx byte by byte. Both must answer alike.
    let frames = {
        let mut pc = pc::Client::new();
        let mut frames = vec![
            pc.frame(&Message::Hello(Hello { nonce: 3 })),
            pc.frame(&Message::Config(config(Mode::Idle))),
            pc.frame(&Message::ClearFaults(ClearFaults {
                mask: FaultBits::ALL,
            })),
            pc.frame(&Message::Setpoint(Setpoint::default())),
            raw_frame(2, 0x08, 9, &[]),
            raw_frame(1, 0x09, 10, &[1, 2]),
            pc.frame(&Message::Ping(Ping { host_time_us: 5 })),
        ];
        let mut bad = pc.frame(&Message::Heartbeat);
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
                b.board.receive_frame(&f[..f.len() - 1]);
            } else {
                b.board.receive(f);
            }
            b.board.service();
            out.push(b.board.take_output());
        }
        b.board.dropped(2);
        out.push(b.run(1).iter().map(|t| t.rx_errors).collect());
        out
    };
    let (whole, bytes) = (run(true), run(false));
    assert_eq!(whole, bytes);
    assert_eq!(whole.last(), Some(&vec![4u8]), "2 corrupt + 2 oversize");
}

#[test]
fn config_flag_as_printed_switches_the_boards_loop_to_eq_11_as_printed() {
    use delta_core::control::fixed_point::{FF_FULL, JointSetpoint, JointState};
    use delta_core::link::ConfigFlags;
    use delta_core::robot::PidForm;
    let mut pwms = Vec::new();
    for form in [PidForm::Restored, PidForm::AsPrinted] {
        let mut robot = robot();
        robot.control.pid_form = form;
        let c = pc::config(&robot, Mode::JointPid, 1).expect("config");
        assert_eq!(
            c.flags.contains(ConfigFlags::AS_PRINTED),
            form == PidForm::AsPrinted
        );
        let mut b = Bench::boot();
        b.start();
        b.inputs.counts = [100; 3];
        b.acked(&Message::Config(c));
        b.send(&Message::Setpoint(Setpoint {
            target: [110, 100, 100],
            feedforward_pwm: [0; 3],
            expected_current_q4: [0; 3],
            flags: SetpointFlags::EMPTY,
        }));
        // A held error of 10 counts: delta-core's loop, fed the board's own Config, computes
        // what the board does, tick for tick.
        let params = c.loop_params();
        let mut model = JointState::default();
        let sp = JointSetpoint {
            target: 110,
            ..JointSetpoint::default()
        };
        let out: Vec<i16> = (0..50)
            .map(|_| {
                let pwm = b.tick()[0];
                model.current(&params, 0, b.inputs.adc[0]);
                assert_eq!(pwm, model.pid(&params, 0, 100, &sp, FF_FULL), "{form:?}");
                pwm
            })
            .collect();
        pwms.push(out);
    }
    // Restored: kp·de steps once, the integral adds ki·T·e a tick. As printed: kp·e every tick.
    let (restored, printed) = (&pwms[0], &pwms[1]);
    assert!(restored[49] < 20, "{restored:?}");
    assert!(
        printed[49] >= 255,
        "the P term integrates to saturation: {printed:?}"
    );
}
