//! A board for the host side's tests (this session's, and the serial driver's over a pty in
//! `delta-server`), written from SERIAL.md with `delta_core::link`: it answers
//! every command as section 6 says (Ack, Nack with reason), keeps its faults latched, trips its
//! watchdog, sends telemetry every `telemetry_divisor` ticks from the first `Config`. Its joints do
//! not move unless a test moves them, and in `JointPid` it applies `feedforward + (target − count)`
//! as a stand-in for the PID: what is tested is the session, not a loop.

use crate::link::report::NO_JOINT;
use crate::link::{
    Ack, Capabilities, Config, Decoder, Encoder, FaultBits, FaultReport, HelloReply, LinkError,
    Message, Mode, Nack, NackReason, Pong, Setpoint, StatusBits, Telemetry,
};

/// The board.
#[derive(Debug)]
pub struct TestBoard {
    encoder: Encoder,
    decoder: Decoder,
    pub capabilities: Capabilities,
    pub mode: Mode,
    pub faults: FaultBits,
    pub config: Option<Config>,
    pub encoders_set: bool,
    pub counts: [i32; 3],
    pub adc: [u16; 3],
    pub pwm: [i16; 3],
    pwm_cmd: [i16; 3],
    setpoint: Option<Setpoint>,
    time_us: u32,
    ticks_since_rx: u32,
    telemetry_count: u16,
    last_rx_seq: u16,
    /// Every valid frame received, in order.
    pub received: Vec<Message>,
    /// Drops everything it would send (a stalled or unplugged board).
    pub silent: bool,
    /// Flips one bit in every n-th frame it sends.
    pub corrupt_every: Option<u32>,
    sent_frames: u32,
    out: Vec<u8>,
}

impl TestBoard {
    /// Speaking `version`, at rest, just reset (fault `RESET` latched, no telemetry yet).
    pub fn new(version: u8) -> Self {
        Self {
            encoder: Encoder::with_version(version),
            decoder: Decoder::with_version(version),
            capabilities: Capabilities::PWM
                | Capabilities::JOINT_PID
                | Capabilities::CURRENT_LIMIT
                | Capabilities::EMULATED,
            mode: Mode::Idle,
            faults: FaultBits::RESET,
            config: None,
            encoders_set: false,
            counts: [17, -4, 250],
            adc: [514, 510, 512],
            pwm: [0; 3],
            pwm_cmd: [0; 3],
            setpoint: None,
            time_us: 0,
            ticks_since_rx: 0,
            telemetry_count: 0,
            last_rx_seq: 0,
            received: Vec::new(),
            silent: false,
            corrupt_every: None,
            sent_frames: 0,
            out: Vec::new(),
        }
    }

    /// Resets as a brown-out would: everything but the encoders' position lost.
    pub fn reset(&mut self) {
        let counts = self.counts;
        let version = self.encoder.version();
        *self = Self::new(version);
        self.counts = counts;
    }

    /// What it sent since the last call.
    pub fn take_output(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.out)
    }

    fn send(&mut self, message: &Message) {
        let frame = self.encoder.encode(message);
        if self.silent {
            return;
        }
        self.sent_frames += 1;
        let mut bytes = frame.to_vec();
        if let Some(n) = self.corrupt_every
            && self.sent_frames.is_multiple_of(n)
        {
            // A bit in the CRC: never a new delimiter.
            let at = bytes.len() - 2;
            bytes[at] ^= 0x10;
            if bytes[at] == 0 {
                bytes[at] = 0x01;
            }
        }
        self.out.extend_from_slice(&bytes);
    }

    fn ack(&mut self, seq: u16, message: &Message) {
        self.send(&Message::Ack(Ack {
            seq,
            msg_type: message.message_type(),
        }));
    }

    fn nack(&mut self, seq: u16, message: &Message, reason: NackReason, detail: u16) {
        self.send(&Message::Nack(Nack {
            seq,
            msg_type: message.message_type().code(),
            reason,
            detail,
        }));
    }

    /// Latches `bits` and idles, with a `Fault` frame.
    pub fn raise(&mut self, bits: FaultBits, joint: Option<u8>) {
        let fresh = bits.bits() & !self.faults.bits();
        self.mode = Mode::Idle;
        self.pwm = [0; 3];
        if fresh == 0 {
            return;
        }
        self.faults = FaultBits(self.faults.bits() | fresh);
        let report = FaultReport {
            board_time_us: self.time_us,
            latched: self.faults,
            raised: FaultBits(fresh),
            joint: joint.unwrap_or(NO_JOINT),
        };
        self.send(&Message::Fault(report));
    }

    /// Bytes from the PC.
    pub fn receive(&mut self, bytes: &[u8]) {
        let frames: Vec<_> = self.decoder.feed(bytes).collect();
        for result in frames {
            match result {
                Ok(frame) => {
                    self.ticks_since_rx = 0;
                    self.last_rx_seq = frame.seq;
                    self.received.push(frame.message);
                    self.handle(frame.seq, frame.message);
                }
                Err(LinkError::WrongVersion { seq, msg_type, .. }) => {
                    let version = self.encoder.version();
                    self.send(&Message::Nack(Nack {
                        seq,
                        msg_type,
                        reason: NackReason::Version,
                        detail: version.into(),
                    }));
                }
                Err(_) => {}
            }
        }
    }

    fn handle(&mut self, seq: u16, m: Message) {
        match m {
            Message::Hello(h) => {
                self.mode = Mode::Idle;
                self.send(&Message::HelloReply(HelloReply {
                    nonce: h.nonce,
                    board_id: 0x2560,
                    firmware_version: 0x0100,
                    capabilities: self.capabilities,
                    loop_hz: 1000,
                    joints: 3,
                    reset_cause: 1,
                }));
            }
            Message::Config(c) => {
                if c.validate().is_err() {
                    self.nack(seq, &m, NackReason::BadField, 0);
                } else if c.mode != Mode::Idle && !self.faults.is_empty() {
                    self.nack(seq, &m, NackReason::Faulted, self.faults.bits());
                } else {
                    if c.mode == Mode::JointPid && self.mode != Mode::JointPid {
                        self.setpoint = None;
                    }
                    if c.mode == Mode::Pwm && self.mode != Mode::Pwm {
                        self.pwm_cmd = [0; 3];
                    }
                    self.mode = c.mode;
                    self.config = Some(c);
                    self.ack(seq, &m);
                }
            }
            Message::Setpoint(s) => match self.config {
                Some(c) if self.mode == Mode::JointPid && s.validate(&c).is_ok() => {
                    self.setpoint = Some(s)
                }
                Some(_) if self.mode == Mode::JointPid => {
                    self.nack(seq, &m, NackReason::BadField, 0)
                }
                _ => self.nack(seq, &m, NackReason::WrongMode, self.mode as u16),
            },
            Message::Pwm(p) => {
                if self.mode == Mode::Pwm {
                    self.pwm_cmd = p.pwm;
                } else {
                    self.nack(seq, &m, NackReason::WrongMode, self.mode as u16);
                }
            }
            Message::SetEncoders(s) => {
                if self.mode == Mode::JointPid {
                    self.nack(seq, &m, NackReason::WrongMode, self.mode as u16);
                } else {
                    for j in 0..3 {
                        if s.mask & (1 << j) != 0 {
                            self.counts[j] = s.counts[j];
                        }
                    }
                    self.encoders_set = true;
                    self.ack(seq, &m);
                }
            }
            Message::ClearFaults(c) => {
                self.faults = FaultBits(self.faults.bits() & !c.mask.bits());
                self.ack(seq, &m);
            }
            Message::EStop => {
                self.raise(FaultBits::ESTOP, None);
                self.ack(seq, &m);
            }
            Message::Ping(p) => self.send(&Message::Pong(Pong {
                host_time_us: p.host_time_us,
                board_time_us: self.time_us,
            })),
            Message::Heartbeat => {}
            _ => self.nack(
                seq,
                &m,
                NackReason::UnknownType,
                m.message_type().code().into(),
            ),
        }
    }

    /// One 1 ms tick.
    pub fn tick(&mut self) {
        self.time_us = self.time_us.wrapping_add(1000);
        self.ticks_since_rx = self.ticks_since_rx.saturating_add(1);
        let watchdog = self.config.map_or(50, |c| c.watchdog_ms);
        if self.mode != Mode::Idle && self.ticks_since_rx > u32::from(watchdog) {
            self.raise(FaultBits::WATCHDOG, None);
        }
        self.pwm = match self.mode {
            Mode::Idle => [0; 3],
            Mode::Pwm => self.pwm_cmd,
            Mode::JointPid => match self.setpoint {
                Some(s) => [0, 1, 2].map(|j| {
                    let e = s.target[j] - self.counts[j];
                    (i32::from(s.feedforward_pwm[j]) + e).clamp(-255, 255) as i16
                }),
                None => [0; 3],
            },
        };
        let Some(config) = self.config else {
            return;
        };
        self.telemetry_count += 1;
        if self.telemetry_count >= config.telemetry_divisor {
            self.telemetry_count = 0;
            let mut status = StatusBits::CONFIGURED;
            if self.mode != Mode::Idle {
                status |= StatusBits::ENABLED;
            }
            if self.encoders_set {
                status |= StatusBits::ENCODERS_SET;
            }
            let t = Telemetry {
                board_time_us: self.time_us,
                last_rx_seq: self.last_rx_seq,
                counts: self.counts,
                adc: self.adc,
                pwm: self.pwm,
                status,
                faults: self.faults,
                mode: self.mode,
                rx_errors: 0,
            };
            self.send(&Message::Telemetry(t));
        }
    }
}
