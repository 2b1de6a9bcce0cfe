//! What the board sends, as it arrives: bytes decoded into frames, frames counted (sequence gaps,
//! corrupt floods, a wrong version), and each message handed to the step that waits on it.

use super::stats::{FLOOD_SHARE, FLOOD_WINDOW_US};
use super::{Handshake, HostSession, Phase};
use crate::driver::DriverError;
use crate::link::{LinkError, Message, MessageType, NackReason};

impl HostSession {
    /// Bytes from the port, received at `rx_us`.
    pub fn receive(&mut self, bytes: &[u8], rx_us: u64) {
        self.heard.bytes(bytes);
        let mut k = 0;
        while k < bytes.len() {
            let result = self.decoder.push(bytes[k]);
            k += 1;
            if let Some(result) = result {
                self.stats.set_decoded(self.decoder.stats());
                match result {
                    Ok(frame) => {
                        self.flood(rx_us, false);
                        self.seq_observe(frame.seq);
                        self.on_message(frame.message, rx_us);
                    }
                    Err(e) => {
                        self.flood(rx_us, true);
                        self.on_link_error(&e);
                    }
                }
            }
        }
        self.stats.set_decoded(self.decoder.stats());
        self.stats.seq_lost = self.seq.lost;
    }

    fn seq_observe(&mut self, seq: u16) {
        self.seq.observe(seq);
    }

    fn on_link_error(&mut self, e: &LinkError) {
        self.heard.error(e);
        if let LinkError::WrongVersion { got, .. } = e {
            self.version_mismatch(*got);
        }
    }

    fn version_mismatch(&mut self, board: u8) {
        let e = DriverError::VersionMismatch {
            port: self.options.port.clone(),
            board,
            host: crate::link::LINK_VERSION,
        };
        if self.initial && self.handshake == Handshake::Pending {
            self.handshake = Handshake::Failed(e);
        } else if self.down.is_none() || matches!(self.phase, Phase::Hello { .. }) {
            self.raise(e);
        }
    }

    fn flood(&mut self, rx_us: u64, corrupt: bool) {
        match self.stats.frame_for_flood(rx_us, corrupt) {
            Some((bad, frames)) if !self.flooding && self.telemetry.is_some() => {
                self.flooding = true;
                self.raise(DriverError::CorruptFlood {
                    corrupt: bad,
                    frames,
                    window_ms: FLOOD_WINDOW_US / 1000,
                    threshold_percent: (FLOOD_SHARE * 100.0).round() as u64,
                });
                self.disarm();
            }
            Some(_) => {}
            None => self.flooding = false,
        }
    }

    fn on_message(&mut self, message: Message, rx_us: u64) {
        if matches!(self.phase, Phase::Hello { .. }) && !matches!(message, Message::HelloReply(_)) {
            self.heard.frame();
        }
        match message {
            Message::HelloReply(reply) => self.on_hello_reply(reply, rx_us),
            Message::Telemetry(t) => self.on_telemetry(t, rx_us),
            Message::Pong(p) => self.on_pong(p.host_time_us, rx_us),
            Message::Ack(ack) => {
                if ack.msg_type == MessageType::EStop {
                    self.estop_retry = None;
                } else if self.acked.on_ack(&ack) {
                    self.after_ack(ack.msg_type, rx_us);
                }
            }
            Message::Nack(nack) => {
                if nack.reason == NackReason::Version {
                    self.version_mismatch(u8::try_from(nack.detail).unwrap_or(u8::MAX));
                } else if let Err(e) = self.acked.on_nack(&nack) {
                    self.command_failed(e);
                }
            }
            Message::Fault(report) => self.on_fault_report(&report),
            // PC → board types: nothing a board sends.
            _ => {}
        }
    }

    fn on_pong(&mut self, host_time_us: u32, rx_us: u64) {
        let rtt = (rx_us as u32).wrapping_sub(host_time_us);
        if rtt < 10_000_000 {
            self.stats.rtt(rtt);
        }
        if let Phase::Probe { outstanding, .. } = &mut self.phase {
            *outstanding = None;
        }
    }
}
