//! The start-up steps (SERIAL.md sections 10 and 11): handshake, the round trip for the loop in
//! the server, configuring, calibrating the current sensors at rest, homing onto the stops; and the
//! link timeout that sends a running session back to the handshake.

use super::{Arm, Handshake, HostSession, Phase, acked::AckError, units};
use crate::driver::{DriverError, InnerLoop, Startup};
use crate::link::config::ADC_FULL_SCALE_Q4;
use crate::link::{
    Capabilities, ClearFaults, Config, FaultBits, Hello, HelloReply, Message, MessageType, Mode,
    Ping, Pwm, SetEncoders, StatusBits, Telemetry, rates,
};

/// The sensors are averaged over this much board time, µs.
pub const CALIBRATION_US: u64 = 500_000;
/// Fewest samples a calibration accepts.
const CALIBRATION_MIN_SAMPLES: u32 = 20;
/// A joint whose count has not changed for this long is on its stop, µs of board time.
pub const STILL_US: u64 = 100_000;
/// Homing drives at least this long before a joint may count as still, µs.
const HOMING_MIN_US: u64 = 200_000;
/// Homing gives up after this long, µs.
pub const HOMING_TIMEOUT_US: u64 = 5_000_000;
/// The homing current, A: low, so a link already on its stop barely presses on it.
pub const HOMING_CURRENT: f64 = 0.3;
/// The overcurrent fault while homing, A.
pub const HOMING_OVERCURRENT: f64 = 1.0;
/// A `Ping` of the round-trip measurement unanswered this long is lost, µs.
const PROBE_LOST_US: u64 = 200_000;
/// Telemetry must start within this long of the idle `Config`'s `Ack`, µs.
const FIRST_TELEMETRY_US: u64 = 500_000;

/// Homing's progress.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Homing {
    /// `ClearFaults` and `Config` mode `Pwm` on their way.
    Configuring,
    /// Driving towards the stops since `start_us` (board time).
    Driving {
        start_us: Option<u64>,
        last: [i32; 3],
        still_since: [u64; 3],
    },
    /// `Pwm` 0, `SetEncoders` and `Config` idle on their way.
    Finishing,
}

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

    fn handshake_failed(&mut self, e: DriverError) {
        if self.initial && self.handshake == Handshake::Pending {
            self.handshake = Handshake::Failed(e);
        } else {
            self.raise(e);
        }
    }

    /// `Config` with mode `Idle`.
    fn idle_config(&self, overcurrent: f64) -> Result<Config, DriverError> {
        self.config(Mode::Idle, overcurrent)
    }

    /// `Config` in `mode` with the settings in force.
    pub(super) fn config(&self, mode: Mode, overcurrent: f64) -> Result<Config, DriverError> {
        self.units
            .config(
                &self.settings,
                self.loop_hz(),
                mode,
                self.divisor,
                self.zero(),
                overcurrent,
            )
            .map_err(|e| DriverError::Protocol {
                message: format!("no Config for the board: {e}"),
            })
    }

    /// The `Config` that drives the coils for the supervisor.
    pub(super) fn drive_config(&self) -> Result<Config, DriverError> {
        let mode = match self.options.inner_loop {
            InnerLoop::Board => Mode::JointPid,
            InnerLoop::Pc => Mode::Pwm,
        };
        self.config(mode, self.units.current_clamp)
    }

    pub(super) fn on_telemetry(&mut self, t: Telemetry, rx_us: u64) {
        self.stats.telemetry(t.board_time_us, t.rx_errors);
        let first = self.telemetry.is_none();
        self.telemetry = Some(t);
        self.last_telemetry_us = Some(rx_us);
        self.fresh = true;
        if matches!(self.phase, Phase::Hello { .. } | Phase::Probe { .. }) {
            // Telemetry of an earlier configuration, before the handshake's reply.
            return;
        }
        if first {
            // What the board had latched before this connection is its past, not a new fault.
            self.known_faults = t.faults;
        } else {
            self.check_faults(&t);
        }
        let board_us = self.stats.board_clock_us().unwrap_or(0);
        match &mut self.phase {
            Phase::Configure { .. } if self.acked.idle() => self.configured(&t),
            Phase::Calibrate {
                start_board_us,
                sums,
                n,
            } if t.mode == Mode::Idle && t.pwm == [0; 3] => {
                let start = *start_board_us.get_or_insert(board_us);
                for j in 0..3 {
                    sums[j] += u64::from(t.adc[j]);
                }
                *n += 1;
                if board_us - start >= CALIBRATION_US && *n >= CALIBRATION_MIN_SAMPLES {
                    let (sums, n) = (*sums, *n);
                    self.calibrated(sums, n);
                }
            }
            Phase::Homing(Homing::Driving {
                start_us,
                last,
                still_since,
            }) => {
                let start = *start_us.get_or_insert(board_us);
                for j in 0..3 {
                    if t.counts[j] != last[j] {
                        last[j] = t.counts[j];
                        still_since[j] = board_us;
                    }
                }
                let moving = (0..3).find(|&j| board_us - still_since[j].max(start) < STILL_US);
                let long_enough = board_us - start >= HOMING_MIN_US;
                match moving {
                    None if long_enough => self.homed_on_stops(),
                    Some(j) if board_us - start >= HOMING_TIMEOUT_US => self.step_failed(
                        Startup::Homing,
                        Some(j),
                        format!(
                            "homing: joint {j}'s encoder was still moving after {} s of driving \
                             towards its stop at {HOMING_CURRENT} A (count {}); check the link \
                             and its end stop",
                            HOMING_TIMEOUT_US / 1_000_000,
                            t.counts[j]
                        ),
                    ),
                    _ => {}
                }
            }
            _ => {}
        }
    }

    /// The idle `Config` is acknowledged and telemetry flows: clear the faults, then calibrate and
    /// home, or (a reconnection to a board that kept its state) be ready, unpowered.
    fn configured(&mut self, t: &Telemetry) {
        self.down = None;
        self.push(Message::ClearFaults(ClearFaults {
            mask: FaultBits::ALL,
        }));
        let kept = !t.faults.contains(FaultBits::RESET)
            && t.status.contains(StatusBits::ENCODERS_SET)
            && self.homed
            && self.adc_zero.is_some();
        if self.initial {
            self.handshake = Handshake::Done;
            self.initial = false;
        }
        if kept {
            self.phase = Phase::Ready;
        } else {
            self.homed = false;
            self.phase = Phase::Calibrate {
                start_board_us: None,
                sums: [0; 3],
                n: 0,
            };
        }
    }

    /// The sensors' means are in: within the ACS712's offset of Vcc/2 they are the zeros.
    fn calibrated(&mut self, sums: [u64; 3], n: u32) {
        let mut zero = [0u16; 3];
        for j in 0..3 {
            let mean = sums[j] as f64 / f64::from(n);
            let offset = mean - self.units.adc_mid;
            let volts = offset * self.units.amps_per_count_to_volts();
            if offset.abs() > self.units.offset_max_counts + 0.5 {
                self.step_failed(
                    Startup::Calibrating,
                    Some(j),
                    format!(
                        "calibration: joint {j}'s current sensor reads {mean:.1} ADC counts with \
                         the coils off, {offset:+.1} counts ({:+.0} mV) from Vcc/2; an ACS712 is \
                         within ±{:.0} mV (±{:.1} counts): check the sensor, its supply and its \
                         wiring",
                        volts * 1e3,
                        units::SENSOR_OFFSET_MAX * 1e3,
                        self.units.offset_max_counts
                    ),
                );
                return;
            }
            zero[j] = ((mean * 16.0).round() as u16).min(ADC_FULL_SCALE_Q4);
        }
        self.adc_zero = Some(zero);
        match self.idle_config(self.units.current_clamp) {
            Ok(config) => self.push(Message::Config(config)),
            Err(e) => {
                self.raise(e);
                return;
            }
        }
        self.phase = Phase::HomeWait;
    }

    /// Every joint stands still on its stop: stop, set the counts, idle.
    fn homed_on_stops(&mut self) {
        self.send(&Message::Pwm(Pwm { pwm: [0; 3] }), false);
        self.push(Message::SetEncoders(SetEncoders {
            counts: [self.units.stroke[0]; 3],
            mask: crate::link::bits::JOINT_MASK,
        }));
        match self.idle_config(self.units.current_clamp) {
            Ok(config) => self.push(Message::Config(config)),
            Err(e) => self.raise(e),
        }
        self.phase = Phase::Homing(Homing::Finishing);
    }

    /// A step failed: reported once; the board idles; it starts again after a Reset.
    pub(super) fn step_failed(&mut self, step: Startup, joint: Option<usize>, message: String) {
        self.raise(DriverError::Startup {
            step,
            joint,
            message,
        });
        self.acked.clear();
        if let Ok(config) = self.idle_config(self.units.current_clamp) {
            self.push(Message::Config(config));
        }
        self.phase = Phase::Failed {
            retry: step,
            seen_off: false,
        };
    }

    /// An acknowledged command completed.
    pub(super) fn after_ack(&mut self, _what: MessageType, rx_us: u64) {
        if !self.acked.idle() {
            return;
        }
        match &self.phase {
            Phase::Homing(Homing::Configuring) => {
                self.phase = Phase::Homing(Homing::Driving {
                    start_us: None,
                    last: self.telemetry.map_or([0; 3], |t| t.counts),
                    still_since: [0; 3],
                });
            }
            Phase::Homing(Homing::Finishing) => {
                self.homed = true;
                self.phase = Phase::Ready;
            }
            Phase::Configure { .. } => {
                // Telemetry starts with this Config; the link timeout runs from here.
                self.last_telemetry_us.get_or_insert(rx_us);
            }
            _ => {}
        }
        if self.arm == Arm::Arming {
            self.arm = Arm::On { since_us: rx_us };
        }
    }

    /// An acknowledged command was refused or never acknowledged.
    pub(super) fn command_failed(&mut self, e: AckError) {
        let message = format!("{e}");
        match self.phase.clone() {
            Phase::Hello { .. } | Phase::Probe { .. } | Phase::Configure { .. } => {
                self.handshake_failed(DriverError::Protocol {
                    message: format!("start-up on {}: {message}", self.options.port),
                });
                if !self.initial {
                    self.restart_hello(self.now_us);
                }
            }
            Phase::Calibrate { .. } | Phase::HomeWait => self.step_failed(
                Startup::Calibrating,
                None,
                format!("calibration: {message}"),
            ),
            Phase::Homing(_) => {
                self.step_failed(Startup::Homing, None, format!("homing: {message}"))
            }
            Phase::Failed { .. } => {}
            Phase::Ready => self.drive_refused(e),
        }
    }

    /// The start-up steps that wait on power: homing starts when it is allowed and stops when it
    /// is withdrawn; a failed step starts again after the supervisor's reset (power withdrawn,
    /// then allowed).
    pub(super) fn demand_steps(&mut self, power: bool, _now_us: u64) {
        match &mut self.phase {
            Phase::HomeWait if power && self.acked.idle() => {
                self.push(Message::ClearFaults(ClearFaults {
                    mask: FaultBits::ALL,
                }));
                match self.config(Mode::Pwm, HOMING_OVERCURRENT) {
                    Ok(config) => self.push(Message::Config(config)),
                    Err(e) => {
                        self.raise(e);
                        return;
                    }
                }
                self.estop_sent = false;
                self.phase = Phase::Homing(Homing::Configuring);
            }
            Phase::Homing(Homing::Configuring | Homing::Driving { .. }) if !power => {
                self.acked.clear();
                self.send(&Message::Pwm(Pwm { pwm: [0; 3] }), false);
                if let Ok(config) = self.idle_config(self.units.current_clamp) {
                    self.push(Message::Config(config));
                }
                self.phase = Phase::HomeWait;
            }
            Phase::Homing(Homing::Driving { .. }) if self.fresh => {
                self.fresh = false;
                let pwm = -self.units.feedforward_pwm(HOMING_CURRENT);
                self.send(&Message::Pwm(Pwm { pwm: [pwm; 3] }), false);
            }
            Phase::Failed { seen_off, .. } if !power => *seen_off = true,
            Phase::Failed {
                retry,
                seen_off: true,
            } => {
                let retry = *retry;
                self.phase = match retry {
                    Startup::Homing if self.adc_zero.is_some() => Phase::HomeWait,
                    _ => Phase::Calibrate {
                        start_board_us: None,
                        sums: [0; 3],
                        n: 0,
                    },
                };
            }
            _ => {}
        }
    }

    /// Timers of the steps: the first telemetry after configuring.
    pub(super) fn poll_steps(&mut self, now_us: u64) {
        if let Phase::Configure { since_us } = self.phase
            && self.telemetry.is_none()
            && now_us.saturating_sub(since_us)
                >= FIRST_TELEMETRY_US.max(self.options.link_timeout_us)
            && self.acked.idle()
        {
            let message = format!(
                "the board on {} acknowledged its Config but sent no telemetry within {} ms",
                self.options.port,
                FIRST_TELEMETRY_US / 1000
            );
            self.handshake_failed(DriverError::Protocol { message });
            self.restart_hello(now_us);
        }
        self.poll_ping(now_us);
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

    fn poll_ping(&mut self, now_us: u64) {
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

impl units::Units {
    /// Volts per ADC count at the sensor's output (for the calibration's message).
    pub(super) fn amps_per_count_to_volts(&self) -> f64 {
        units::SENSOR_OFFSET_MAX / self.offset_max_counts
    }
}
