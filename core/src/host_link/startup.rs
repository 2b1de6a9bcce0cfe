//! The start-up steps after the handshake (SERIAL.md sections 10 and 11): the first telemetry,
//! calibrating the current sensors at rest, homing onto the stops, and a failed step's retry after
//! a Reset; the `Config`s every step sends.

use super::{Arm, Handshake, HostSession, Phase, acked::AckError, units, units::ConfigTerms};
use crate::driver::{DriverError, InnerLoop, Startup};
use crate::link::config::ADC_FULL_SCALE_Q4;
use crate::link::{
    ClearFaults, Config, FaultBits, Message, MessageType, Mode, Pwm, SetEncoders, StatusBits,
    Telemetry,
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
    /// `Config` with mode `Idle`.
    pub(super) fn idle_config(&self, overcurrent: f64) -> Result<Config, DriverError> {
        self.config(Mode::Idle, overcurrent)
    }

    /// `Config` in `mode` with the settings in force and the options' watchdog.
    pub(super) fn config(&self, mode: Mode, overcurrent: f64) -> Result<Config, DriverError> {
        self.units
            .config(
                &self.settings,
                self.loop_hz(),
                &self.terms(mode, overcurrent),
            )
            .map_err(|e| DriverError::Protocol {
                message: format!("no Config for the board: {e}"),
            })
    }

    /// The session's terms of a `Config` in `mode` with the overcurrent fault at `overcurrent` A.
    pub(super) fn terms(&self, mode: Mode, overcurrent: f64) -> ConfigTerms {
        ConfigTerms {
            mode,
            divisor: self.divisor,
            adc_zero_q4: self.zero(),
            overcurrent,
            watchdog_ms: self.options.watchdog_ms,
        }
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
}

impl units::Units {
    /// Volts per ADC count at the sensor's output (for the calibration's message).
    pub(super) fn amps_per_count_to_volts(&self) -> f64 {
        units::SENSOR_OFFSET_MAX / self.offset_max_counts
    }
}
