//! The board's handling of what the PC sends: every PC → board message of `docs/SERIAL.md`, with
//! the `Ack`s, `Nack` reasons and details of `firmware/src/board.c` (`on_frame`, `handle` and the
//! `on_*` functions), in the same order of checks: CRC, version, type, length, fields, then the
//! board's own rules. Framing and field decoding are delta-core's ([`crate::link::frame`]).

use crate::link::{
    Ack, Capabilities, ClearFaults, Config, FaultBits, Frame, Hello, HelloReply, LinkError,
    Message, MessageType, Mode, Nack, NackReason, Ping, Pong, Pwm, SetEncoders, Setpoint, cobs,
    frame::{MAX_BODY, decode_body},
    report::NO_JOINT,
};

use super::model::{Board, FIRMWARE_VERSION, JOINTS, LOOP_HZ};
use super::port::Port;
use super::receiver::{MAX_ENCODED, Received};

impl Board {
    /// Bytes as the UART received them. Each completed frame is handled at once, its answer
    /// written, and then what the tick left to send (the main loop takes one frame, handles it,
    /// and services, in that order).
    pub fn receive(&mut self, bytes: &[u8], port: &mut impl Port) {
        for &byte in bytes {
            match self.rx.push(byte) {
                Received::Nothing => {}
                Received::Oversize => self.rx_errors = self.rx_errors.wrapping_add(1),
                Received::Frame(len) => {
                    let mut encoded = [0u8; MAX_ENCODED];
                    encoded[..len].copy_from_slice(self.rx.frame(len));
                    self.receive_frame(&encoded[..len], port);
                    if self.pending() {
                        self.service(port);
                    }
                }
            }
            let junk = self.rx.take_junk();
            self.rx_errors = self.rx_errors.wrapping_add(junk);
        }
    }

    /// One whole received frame, COBS-encoded, without its delimiter (`board_rx_frame`).
    pub fn receive_frame(&mut self, encoded: &[u8], port: &mut impl Port) {
        let mut body = [0u8; MAX_BODY];
        match cobs::decode(encoded, &mut body) {
            Ok(n) => {
                let result = decode_body(&body[..n], self.version);
                self.on_frame(result, port);
            }
            Err(_) => self.rx_errors = self.rx_errors.wrapping_add(1),
        }
    }

    /// A decoded frame, or why it failed (`on_frame`).
    fn on_frame(&mut self, result: Result<Frame, LinkError>, port: &mut impl Port) {
        let (seq, refused) = match &result {
            Ok(f) => (f.seq, None),
            // Intact but of another version: answered in ours, and it does not feed the watchdog.
            Err(e @ LinkError::WrongVersion { .. }) => {
                // Its detail is the version this board speaks (the decoder's).
                if let Some(nack) = e.nack(0) {
                    self.send(port, &Message::Nack(nack), true);
                }
                return;
            }
            Err(
                e @ (LinkError::UnknownType { seq, .. }
                | LinkError::BadLength { seq, .. }
                | LinkError::InvalidField { seq, .. }),
            ) => (*seq, e.nack(*seq)),
            // Corrupt (COBS, too short, CRC): dropped and counted, never answered.
            Err(_) => {
                self.rx_errors = self.rx_errors.wrapping_add(1);
                return;
            }
        };
        // CRC and version good: the PC is there.
        self.wd_age = 0;
        self.last_rx_seq = seq;
        match (result, refused) {
            (Ok(f), _) => self.handle(&f, port),
            (Err(LinkError::InvalidField { msg_type, .. }), _) if msg_type.from_board() => {
                // A board → PC type is not a command, whatever its fields hold.
                self.nack(
                    port,
                    seq,
                    msg_type.code(),
                    NackReason::UnknownType,
                    msg_type.code().into(),
                );
            }
            (Err(_), Some(nack)) => {
                self.send(port, &Message::Nack(nack), true);
            }
            (Err(_), None) => {}
        }
    }

    fn handle(&mut self, f: &Frame, port: &mut impl Port) {
        let code = f.message.message_type().code();
        match &f.message {
            Message::Hello(h) => self.on_hello(h, port),
            Message::Config(c) => self.on_config(f.seq, c, port),
            Message::Setpoint(s) => self.on_setpoint(f.seq, s, port),
            Message::Pwm(p) => self.on_pwm(f.seq, p, port),
            Message::SetEncoders(s) => self.on_set_encoders(f.seq, s, port),
            Message::ClearFaults(c) => self.on_clear_faults(f.seq, c, port),
            Message::EStop => self.on_estop(f.seq, port),
            Message::Heartbeat => {}
            Message::Ping(p) => self.on_ping(p, port),
            // A board → PC type: not a command this board takes.
            _ => self.nack(port, f.seq, code, NackReason::UnknownType, code.into()),
        }
    }

    fn ack(&mut self, port: &mut impl Port, seq: u16, msg_type: MessageType) {
        self.send(port, &Message::Ack(Ack { seq, msg_type }), true);
    }

    fn nack(&mut self, port: &mut impl Port, seq: u16, code: u8, reason: NackReason, detail: u16) {
        let nack = Nack {
            seq,
            msg_type: code,
            reason,
            detail,
        };
        self.send(port, &Message::Nack(nack), true);
    }

    /// A range check's `Nack` (`BadField`, the field's offset).
    fn refuse(&mut self, port: &mut impl Port, seq: u16, e: &LinkError) {
        if let Some(nack) = e.nack(seq) {
            self.send(port, &Message::Nack(nack), true);
        }
    }

    fn on_hello(&mut self, h: &Hello, port: &mut impl Port) {
        self.mode = Mode::Idle;
        let reply = HelloReply {
            nonce: h.nonce,
            board_id: self.id.board_id,
            firmware_version: FIRMWARE_VERSION,
            capabilities: self.id.capabilities,
            loop_hz: LOOP_HZ,
            joints: JOINTS,
            reset_cause: self.id.reset_cause,
        };
        self.send(port, &Message::HelloReply(reply), true);
    }

    fn on_config(&mut self, seq: u16, c: &Config, port: &mut impl Port) {
        let t = MessageType::Config;
        if let Err(e) = c.validate() {
            return self.refuse(port, seq, &e);
        }
        if c.mode != Mode::Idle && !self.faults.is_empty() {
            let faults = self.faults.bits();
            return self.nack(port, seq, t.code(), NackReason::Faulted, faults);
        }
        // Never raised by the firmware, whose boards all have both: a board model without one.
        let needs = match c.mode {
            Mode::Idle => None,
            Mode::Pwm => Some(Capabilities::PWM),
            Mode::JointPid => Some(Capabilities::JOINT_PID),
        };
        if let Some(cap) = needs.filter(|cap| !self.id.capabilities.contains(*cap)) {
            return self.nack(port, seq, t.code(), NackReason::Unsupported, cap.bits());
        }
        // Applied as a whole, between two ticks.
        if c.mode == Mode::JointPid && self.mode != Mode::JointPid {
            // Entering the loop: it starts from the PWM applied now and holds the joints where
            // they are until the first Setpoint. In JointPid already, new gains keep its state.
            self.loops.enter(self.pwm_applied);
            self.setpoint = self.hold_here();
        }
        if c.mode == Mode::Pwm && self.mode != Mode::Pwm {
            self.pwm_cmd = [0; 3];
        }
        self.config = *c;
        self.mode = c.mode;
        self.wd_age = 0;
        self.configured = true;
        self.ack(port, seq, t);
    }

    fn on_setpoint(&mut self, seq: u16, s: &Setpoint, port: &mut impl Port) {
        if let Err(e) = s.validate(&self.config) {
            return self.refuse(port, seq, &e);
        }
        if self.mode != Mode::JointPid {
            let (code, mode) = (MessageType::Setpoint.code(), self.mode as u16);
            return self.nack(port, seq, code, NackReason::WrongMode, mode);
        }
        self.setpoint = *s;
    }

    fn on_pwm(&mut self, seq: u16, p: &Pwm, port: &mut impl Port) {
        if let Err(e) = p.validate(&self.config) {
            return self.refuse(port, seq, &e);
        }
        if self.mode != Mode::Pwm {
            let (code, mode) = (MessageType::Pwm.code(), self.mode as u16);
            return self.nack(port, seq, code, NackReason::WrongMode, mode);
        }
        self.pwm_cmd = p.pwm;
    }

    fn on_set_encoders(&mut self, seq: u16, s: &SetEncoders, port: &mut impl Port) {
        let t = MessageType::SetEncoders;
        if self.mode == Mode::JointPid {
            return self.nack(port, seq, t.code(), NackReason::WrongMode, self.mode as u16);
        }
        port.set_counts(s.counts, s.mask);
        for j in 0..3 {
            if s.mask & (1 << j) != 0 {
                // The jump must not look like motion to the rate filter when the loop starts.
                self.inputs.counts[j] = s.counts[j];
                self.loops.adopt_joint(j, self.pwm_applied[j]);
            }
        }
        self.encoders_set = true;
        self.ack(port, seq, t);
    }

    fn on_clear_faults(&mut self, seq: u16, c: &ClearFaults, port: &mut impl Port) {
        self.faults = FaultBits(self.faults.bits() & !c.mask.bits());
        self.ack(port, seq, MessageType::ClearFaults);
    }

    fn on_estop(&mut self, seq: u16, port: &mut impl Port) {
        self.raise_fault(FaultBits::ESTOP, NO_JOINT);
        // Off now, not at the next tick (which finds the board Idle and keeps it off).
        port.pwm_off();
        self.pwm_applied = [0; 3];
        self.ack(port, seq, MessageType::EStop);
    }

    fn on_ping(&mut self, p: &Ping, port: &mut impl Port) {
        let pong = Pong {
            host_time_us: p.host_time_us,
            board_time_us: port.time_us(),
        };
        self.send(port, &Message::Pong(pong), true);
    }
}
