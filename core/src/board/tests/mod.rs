//! The board model against delta-core's side of the link, in memory: the PC encodes with
//! [`crate::link::Encoder`] and decodes with [`crate::link::Decoder`], the board answers through a
//! [`MemoryPort`]. The cases are those `hil/tests/board_host.rs` runs against the firmware's own
//! `board.c` compiled for the host, so both answer the same inputs alike; the golden frames of
//! `docs/SERIAL.md` section 14 pin the bytes.

mod closed_loop;
mod faults;
mod golden;
mod messages;

use crate::link::{
    self, Capabilities, ClearFaults, Config, Decoder, Encoder, FaultBits, Frame, LINK_VERSION,
    LinkError, Message, Mode, NackReason, Telemetry,
};

use super::{Board, Identity, Inputs, MemoryPort};

/// The identity `board_host.rs` boots the firmware with.
const ID: Identity = Identity {
    board_id: 0xB0A4D,
    capabilities: Capabilities(
        Capabilities::PWM.0 | Capabilities::JOINT_PID.0 | Capabilities::CURRENT_LIMIT.0,
    ),
    reset_cause: 0b10,
};

/// A board in memory and a PC to talk to it.
struct Bench {
    board: Board,
    port: MemoryPort,
    encoder: Encoder,
    decoder: Decoder,
    inputs: Inputs,
    /// Telemetry that came with answers (kept apart from them).
    telemetry: Vec<Telemetry>,
}

impl Bench {
    fn boot() -> Self {
        Self::boot_as(Board::new(ID))
    }

    fn boot_as(board: Board) -> Self {
        let version = board.version();
        Self {
            board,
            port: MemoryPort::default(),
            encoder: Encoder::with_version(version),
            decoder: Decoder::with_version(version),
            inputs: Inputs::at_rest([0; 3]),
            telemetry: Vec::new(),
        }
    }

    /// Sends raw bytes, returns every frame the board answered.
    fn raw(&mut self, bytes: &[u8]) -> Vec<Frame> {
        self.board.receive(bytes, &mut self.port);
        self.board.service(&mut self.port);
        self.frames()
    }

    /// What the board sent, telemetry set aside.
    fn frames(&mut self) -> Vec<Frame> {
        let out = self.port.take_output();
        let mut frames = Vec::new();
        for f in self.decoder.feed(&out).collect::<Vec<_>>() {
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
        let seq = self.encoder.next_seq();
        let bytes = self.encoder.encode(message);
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
        nack_of(seq, message.message_type().code(), &answers)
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
            self.board.service(&mut self.port);
            self.frames();
        }
        std::mem::take(&mut self.telemetry)
    }
}

/// The one Nack among `answers`, of frame `seq` of type `code`: (reason, detail).
fn nack_of(seq: u16, code: u8, answers: &[Frame]) -> (NackReason, u16) {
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

/// The shipped robot's configuration (the golden one of section 14) in `mode`.
fn config(mode: Mode) -> Config {
    Config {
        mode,
        ..link::golden::shipped_config()
    }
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
