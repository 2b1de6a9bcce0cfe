//! The handshake (SERIAL.md section 10): `Hello` until the board answers this session's nonce,
//! the board's capabilities checked against what the session needs, the round trip measured for
//! `--inner-loop pc`, the idle `Config`; and the link timeout and pings that send a running
//! session back here.

use super::{Arm, Handshake, HostSession, Phase};
use crate::driver::{DriverError, InnerLoop, Startup};
use crate::link::Hello;
use crate::link::{Capabilities, HelloReply, Message, Ping, rates};

/// A `Ping` of the round-trip measurement unanswered this long is lost, µs.
const PROBE_LOST_US: u64 = 200_000;

impl HostSession {
    /// Back to the handshake: a fresh nonce, `Hello` now.
    pub(super) fn restart_hello(&mut self, now_us: u64) {
        self.hellos = self.hellos.wrapping_add(1);
        let started_us = match &self.phase {
            Phase::Hello { started_us, .. } if self.initial => *started_us,
            _ => now_us,
        };
        self.phase = Phase::Hello {
            nonce: 0x0DE1_7A00 ^ (now_us as u32).rotate_left(8) ^ self.hellos,
            last_sent_us: None,
            started_us,
        };
        self.acked.clear();
        self.arm = Arm::Off;
    }

    pub(super) fn poll_handshake(&mut self, now_us: u64) {
        match &mut self.phase {
            Phase::Hello {
                nonce,
                last_sent_us,
                started_us,
            } => {
                if self.initial
                    && self.handshake == Handshake::Pending
                    && now_us.saturating_sub(*started_us) >= self.options.handshake_timeout_us
                {
                    self.handshake = Handshake::Failed(DriverError::Startup {
                        step: Startup::Handshake,
                        joint: None,
                        message: format!(
                            "no board answered on {} within {} ms at {} baud: {}. Is it plugged \
                             in, powered, and running the delta firmware?",
                            self.options.port,
                            self.options.handshake_timeout_us / 1000,
                            self.options.baud,
                            self.heard.describe()
                        ),
                    });
                    return;
                }
                let due =
                    last_sent_us.is_none_or(|t| now_us.saturating_sub(t) >= super::HELLO_EVERY_US);
                if due && self.port_open {
                    *last_sent_us = Some(now_us);
                    let hello = Message::Hello(Hello { nonce: *nonce });
                    self.send(&hello, false);
                }
            }
            Phase::Probe { sent, outstanding } => {
                if let Some(t) = *outstanding
                    && now_us.saturating_sub(t) >= PROBE_LOST_US
                {
                    *outstanding = None;
                }
                if outstanding.is_none() {
                    if *sent >= self.options.rtt_pings {
                        self.finish_probe(now_us);
                    } else {
                        *sent += 1;
                        *outstanding = Some(now_us);
                        let ping = Message::Ping(Ping {
                            host_time_us: now_us as u32,
                        });
                        self.send(&ping, false);
                    }
                }
            }
            _ => {}
        }
    }

    pub(super) fn on_hello_reply(&mut self, reply: HelloReply, rx_us: u64) {
        let Phase::Hello { nonce, .. } = &self.phase else {
            return;
        };
        if reply.nonce != *nonce {
            // An answer to an earlier Hello: the next one is on its way.
            return;
        }
        if let Err(e) = self.check_board(&reply) {
            if self.initial {
                self.handshake = Handshake::Failed(e);
            } else {
                self.raise(e);
            }
            return;
        }
        let budget = rates::budget(
            self.options.inner_loop,
            self.options.baud,
            reply.loop_hz.into(),
        );
        self.divisor = budget.telemetry_divisor;
        self.stats.expected_hz = budget.telemetry_hz;
        self.hello = Some(reply);
        if !self.initial {
            self.stats.reconnects += 1;
        }
        if self.initial && self.options.inner_loop == InnerLoop::Pc {
            self.stats.clear_rtt();
            self.phase = Phase::Probe {
                sent: 0,
                outstanding: None,
            };
        } else {
            self.configure_idle(rx_us);
        }
    }

    /// What the board must be able to do for this session.
    fn check_board(&self, reply: &HelloReply) -> Result<(), DriverError> {
        let port = &self.options.port;
        let fail = |message: String| DriverError::Startup {
            step: Startup::Handshake,
            joint: None,
            message,
        };
        let caps = reply.capabilities;
        let names = || caps.names().collect::<Vec<_>>().join(", ");
        if reply.joints != 3 {
            return Err(fail(format!(
                "the board on {port} drives {} joints; this robot has 3",
                reply.joints
            )));
        }
        if reply.loop_hz == 0 {
            return Err(fail(format!(
                "the board on {port} reports a loop rate of 0 Hz"
            )));
        }
        if !caps.contains(Capabilities::PWM) {
            return Err(fail(format!(
                "the board on {port} cannot apply PWM (capabilities: {}), which homing and \
                 --inner-loop pc need",
                names()
            )));
        }
        if self.options.inner_loop == InnerLoop::Board {
            if !caps.contains(Capabilities::JOINT_PID) {
                return Err(fail(format!(
                    "the board on {port} cannot run the joint loop (capabilities: {}): use \
                     --inner-loop pc",
                    names()
                )));
            }
            if self.settings.compliance.enabled && !caps.contains(Capabilities::CURRENT_LIMIT) {
                return Err(fail(format!(
                    "the board on {port} has no current limit (capabilities: {}), and this \
                     robot's description turns it on",
                    names()
                )));
            }
        }
        Ok(())
    }

    /// The round trip is measured: refuse `--inner-loop pc` if its p99 exceeds the loop period.
    fn finish_probe(&mut self, now_us: u64) {
        let rtt = self.stats.rtt_percentiles();
        let period = self.options.loop_period_us;
        if rtt.samples == 0 || rtt.p99 > period as f64 {
            let figure = if rtt.samples == 0 {
                format!("no Pong came back to {} Pings", self.options.rtt_pings)
            } else {
                format!(
                    "over {} Pings the round trip was p50 {:.0} µs, p99 {:.0} µs",
                    rtt.samples, rtt.p50, rtt.p99
                )
            };
            self.handshake = Handshake::Failed(DriverError::Startup {
                step: Startup::Handshake,
                joint: None,
                message: format!(
                    "--inner-loop pc needs the link's round trip within the loop period: on {} \
                     {figure}, longer than the {period} µs period of a {:.0} Hz loop. Use \
                     --inner-loop board (the default), a faster link, or a slower --rate",
                    self.options.port,
                    1e6 / period.max(1) as f64
                ),
            });
            return;
        }
        self.configure_idle(now_us);
    }

    /// `Config` idle (the divisor, the zeros known so far), then `ClearFaults` once the first
    /// telemetry has shown what the board kept.
    fn configure_idle(&mut self, now_us: u64) {
        self.acked.clear();
        self.arm = Arm::Off;
        self.telemetry = None;
        self.last_telemetry_us = None;
        self.fresh = false;
        match self.idle_config(self.units.current_clamp) {
            Ok(config) => self.push(Message::Config(config)),
            Err(e) => {
                self.handshake_failed(e);
                return;
            }
        }
        self.phase = Phase::Configure { since_us: now_us };
    }

    pub(super) fn handshake_failed(&mut self, e: DriverError) {
        if self.initial && self.handshake == Handshake::Pending {
            self.handshake = Handshake::Failed(e);
        } else {
            self.raise(e);
        }
    }

    /// No telemetry within the link timeout: the link is down; back to the handshake.
    pub(super) fn poll_link(&mut self, now_us: u64) {
        if matches!(self.phase, Phase::Hello { .. } | Phase::Probe { .. }) {
            return;
        }
        if let Some(last) = self.last_telemetry_us
            && now_us.saturating_sub(last) > self.options.link_timeout_us
        {
            let after_ms = now_us.saturating_sub(last) / 1000;
            self.link_down(DriverError::LinkTimeout {
                port: self.options.port.clone(),
                after_ms,
            });
            self.restart_hello(now_us);
        }
    }

    pub(super) fn poll_ping(&mut self, now_us: u64) {
        if self.phase == Phase::Ready
            && self
                .last_ping_us
                .is_none_or(|t| now_us.saturating_sub(t) >= super::PING_EVERY_US)
        {
            self.last_ping_us = Some(now_us);
            let ping = Message::Ping(Ping {
                host_time_us: now_us as u32,
            });
            self.send(&ping, false);
        }
    }
}
