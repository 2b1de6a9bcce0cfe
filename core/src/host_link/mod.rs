//! The PC's side of the board link: the session a serial driver runs over its port, as a pure state
//! machine. Bytes come in ([`HostSession::receive`], stamped with when they arrived), frames go out
//! ([`HostSession::next_outgoing`]), the clock is whatever the caller passes (µs, monotonic); no
//! I/O, no threads, no clock of its own, so tests drive it against a board byte by byte and the
//! server's driver (`delta-server`'s `drivers::serial`) only adds the port and the threads.
//!
//! What it does (SERIAL.md sections 10-12):
//!
//! 1. **handshake**: `Hello` every 100 ms until the `HelloReply` with its nonce; a board of another
//!    version is refused at once, naming both versions; a silent or garbled port fails after the
//!    handshake timeout, saying what was heard. Capabilities are checked against the inner loop.
//!    With `--inner-loop pc` the round trip is measured with `Ping`s and the mode refused, giving
//!    p50 and p99, where p99 exceeds the loop period.
//! 2. `Config` (mode `Idle`, the telemetry divisor for the baud rate) → `Ack`, `ClearFaults` → `Ack`.
//! 3. **calibrating**: 0.5 s of raw ADC at zero PWM; each sensor's mean within the ACS712's ±40 mV
//!    of Vcc/2 becomes its zero (`Config.adc_zero_q4`); beyond that is a start-up fault naming the
//!    joint.
//! 4. **homing** (once power is allowed): `Config` mode `Pwm` with a low overcurrent limit, a low
//!    PWM towards the lower stops until every count has stood still for 100 ms of board time, then
//!    `SetEncoders` to the stop's count.
//! 5. **ready**: the supervisor's demands. A joint demand arms the board (`ClearFaults`, `Config`
//!    mode `JointPid`, or `Pwm` for the loop in the server) and streams one `Setpoint` (or `Pwm`) per
//!    telemetry frame, the feedforward ramped in over 200 ms; `Off` idles it (`Config` mode `Idle`);
//!    the e-stop sends `EStop` at once. `Ping` once a second for the round trip.
//!
//! Faults: no telemetry within the link timeout, the port gone, a flood of corrupt frames, a board
//! of another version, a fault the board raised: each is reported once by
//! [`HostSession::measurement`] (and the first two for as long as the link is down); the session
//! then reconnects by itself (`Hello` every 100 ms, which also idles the board), and after a
//! reconnection holds the coils off until the supervisor demands power again (after its Reset).
//! A board that reset meanwhile (its `RESET` fault, or encoders not set) is calibrated and homed
//! again.
//!
//! Where each part is: `handshake` (1, and the link timeout), `startup` (2-4), `drive` (5),
//! `inbound` (bytes and frames from the board), `acked` (commands awaiting their `Ack`), `stats`,
//! `units` (SI to the board's fixed point), `heard` (what a failed handshake heard).

mod acked;
mod drive;
mod handshake;
mod heard;
mod inbound;
mod startup;
mod stats;
mod units;

// Public for the serial driver's tests in `delta-server` (over a real pty); no I/O, like the rest.
pub mod test_board;
#[cfg(test)]
mod tests;

use std::collections::VecDeque;

pub use acked::AckError;
pub use stats::{
    FLOOD_MIN_FRAMES, FLOOD_SHARE, FLOOD_WINDOW_US, LinkMetrics, LinkStats, RttPercentiles,
};
pub use units::{CURRENT_FILTER, ConfigTerms, LIMITER_GAIN, SENSOR_OFFSET_MAX, Units};

use acked::Acked;
use heard::Heard;

use crate::driver::{
    Actuation, DriverError, InnerLoop, LinkQuality, LoopSettings, Measurement, Startup,
};
use crate::link::frame::MAX_WIRE;
use crate::link::{Decoder, Encoder, FaultBits, HelloReply, Message, SeqTracker, Telemetry};
use crate::robot::RobotDescription;

/// Between two `Hello`s, µs.
pub const HELLO_EVERY_US: u64 = 100_000;
/// Between two `Ping`s once ready, µs.
pub const PING_EVERY_US: u64 = 1_000_000;
/// Frames waiting to be sent at most; beyond, the oldest stream frame is dropped (and counted).
const OUTGOING: usize = 64;

/// How a session is run.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionOptions {
    /// The port, as the user named it (for messages).
    pub port: String,
    /// The baud rate (for the telemetry divisor, SERIAL.md section 13).
    pub baud: u32,
    /// Where the joint loop runs.
    pub inner_loop: InnerLoop,
    /// No telemetry for this long is a link fault, µs.
    pub link_timeout_us: u64,
    /// The board's own watchdog, sent in every `Config`: nothing valid from the server this long
    /// in a driving mode and it unpowers the coils, ms (10..=1000, the board's range).
    pub watchdog_ms: u16,
    /// The first handshake fails after this long without an answer, µs (reconnections retry
    /// forever).
    pub handshake_timeout_us: u64,
    /// The server's loop period, µs: `--inner-loop pc` is refused where the round trip's p99 is
    /// longer.
    pub loop_period_us: u64,
    /// `Ping`s for that measurement.
    pub rtt_pings: usize,
}

impl SessionOptions {
    /// The defaults of `delta-server`: 1 Mbaud, the loop on the board, 50 ms link timeout, the
    /// board's 50 ms watchdog, 3 s handshake, a 1 kHz loop, 50 pings.
    pub fn new(port: impl Into<String>) -> Self {
        Self {
            port: port.into(),
            baud: 1_000_000,
            inner_loop: InnerLoop::Board,
            link_timeout_us: 50_000,
            watchdog_ms: crate::link::config::DEFAULT_WATCHDOG_MS,
            handshake_timeout_us: 3_000_000,
            loop_period_us: 1000,
            rtt_pings: 50,
        }
    }
}

/// One frame to send (or the lone delimiter that opens a connection).
#[derive(Clone, Copy)]
pub struct Outgoing {
    bytes: [u8; MAX_WIRE],
    len: usize,
    /// The e-stop: send before anything queued.
    pub urgent: bool,
}

impl Outgoing {
    /// The bytes for the wire.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

impl std::fmt::Debug for Outgoing {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Outgoing({:02x?})", self.bytes())
    }
}

/// How the first handshake went.
#[derive(Debug, Clone, PartialEq)]
pub enum Handshake {
    /// Still trying.
    Pending,
    /// The board answered (and, for `--inner-loop pc`, the round trip fits).
    Done,
    /// It failed: the start-up error to stop the server with.
    Failed(DriverError),
}

/// The session's step.
#[derive(Debug, Clone, PartialEq)]
enum Phase {
    /// `Hello` every 100 ms.
    Hello {
        nonce: u32,
        last_sent_us: Option<u64>,
        started_us: u64,
    },
    /// The round trip, `Ping` after `Pong` (`--inner-loop pc`, first handshake only).
    Probe {
        sent: usize,
        outstanding: Option<u64>,
    },
    /// `Config` idle and `ClearFaults`, then the first telemetry decides what follows.
    Configure { since_us: u64 },
    /// Averaging the sensors at zero PWM.
    Calibrate {
        start_board_us: Option<u64>,
        sums: [u64; 3],
        n: u32,
    },
    /// Homing waits for the supervisor to allow power.
    HomeWait,
    /// Driving onto the stops.
    Homing(startup::Homing),
    /// A start-up step failed; it starts again once power is withdrawn and allowed again (the
    /// supervisor's fault latched, then reset).
    Failed { retry: Startup, seen_off: bool },
    /// Running: the supervisor's demands.
    Ready,
}

/// Whether the board drives its coils for the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arm {
    /// Idle.
    Off,
    /// `ClearFaults` and the driving `Config` on their way.
    Arming,
    /// Driving since this time, µs.
    On { since_us: u64 },
}

/// The PC's side of the link.
#[derive(Debug)]
pub struct HostSession {
    options: SessionOptions,
    units: Units,
    settings: LoopSettings,
    encoder: Encoder,
    decoder: Decoder,
    seq: SeqTracker,
    stats: LinkStats,
    phase: Phase,
    /// The first connection (its handshake failures stop the server).
    initial: bool,
    handshake: Handshake,
    heard: Heard,
    hello: Option<HelloReply>,
    divisor: u16,
    adc_zero: Option<[u16; 3]>,
    homed: bool,
    acked: Acked,
    out: VecDeque<Outgoing>,
    port_open: bool,
    telemetry: Option<Telemetry>,
    last_telemetry_us: Option<u64>,
    /// A telemetry frame arrived since the last stream frame went out.
    fresh: bool,
    known_faults: FaultBits,
    estop_sent: bool,
    estop_retry: Option<(u64, u8)>,
    arm: Arm,
    /// Why the link is down, while it is (returned by every read).
    down: Option<DriverError>,
    /// A fault to report once.
    error: Option<DriverError>,
    flooding: bool,
    last_tx_us: u64,
    last_ping_us: Option<u64>,
    now_us: u64,
    hellos: u32,
}

impl HostSession {
    /// A session for `robot` over a port not yet open.
    pub fn new(robot: &RobotDescription, options: SessionOptions) -> Self {
        Self {
            units: Units::new(robot),
            settings: LoopSettings {
                control: robot.control,
                compliance: crate::control::Compliance {
                    enabled: robot.control.compliance,
                    margin: robot.control.compliance_margin,
                },
            },
            encoder: Encoder::new(),
            decoder: Decoder::new(),
            seq: SeqTracker::new(),
            stats: LinkStats::default(),
            phase: Phase::Hello {
                nonce: 0,
                last_sent_us: None,
                started_us: 0,
            },
            initial: true,
            handshake: Handshake::Pending,
            heard: Heard::default(),
            hello: None,
            divisor: 1,
            adc_zero: None,
            homed: false,
            acked: Acked::default(),
            out: VecDeque::with_capacity(OUTGOING),
            port_open: false,
            telemetry: None,
            last_telemetry_us: None,
            fresh: false,
            known_faults: FaultBits::EMPTY,
            estop_sent: false,
            estop_retry: None,
            arm: Arm::Off,
            down: None,
            error: None,
            flooding: false,
            last_tx_us: 0,
            last_ping_us: None,
            now_us: 0,
            hellos: 0,
            options,
        }
    }

    /// The options.
    pub fn options(&self) -> &SessionOptions {
        &self.options
    }

    /// How the first handshake went.
    pub fn handshake(&self) -> &Handshake {
        &self.handshake
    }

    /// The board's answer to the last handshake.
    pub fn hello_reply(&self) -> Option<&HelloReply> {
        self.hello.as_ref()
    }

    /// The start-up step.
    pub fn startup(&self) -> Startup {
        match &self.phase {
            Phase::Hello { .. } | Phase::Probe { .. } | Phase::Configure { .. } => {
                Startup::Handshake
            }
            Phase::Calibrate { .. } => Startup::Calibrating,
            Phase::HomeWait | Phase::Homing(_) => Startup::Homing,
            Phase::Failed { retry, .. } => *retry,
            Phase::Ready => Startup::Ready,
        }
    }

    /// The link's figures.
    pub fn metrics(&self) -> LinkMetrics {
        self.stats.metrics()
    }

    /// The link's figures in brief.
    pub fn quality(&self) -> LinkQuality {
        self.stats.quality(self.down.is_none() && !self.flooding)
    }

    /// The latest telemetry frame.
    pub fn telemetry(&self) -> Option<&Telemetry> {
        self.telemetry.as_ref()
    }

    /// Counts frames the port could not take.
    pub fn count_tx_dropped(&mut self, frames: u64) {
        self.stats.tx_dropped += frames;
    }

    /// The port is open (first, or again): a new connection, numbered from 0, that starts with a
    /// lone delimiter and a `Hello`.
    pub fn port_opened(&mut self, now_us: u64) {
        self.now_us = now_us;
        self.port_open = true;
        self.encoder = Encoder::new();
        self.decoder = Decoder::new();
        self.stats.new_decoder();
        self.seq = SeqTracker::new();
        self.out.clear();
        let mut opening = Outgoing {
            bytes: [0; MAX_WIRE],
            len: 1,
            urgent: false,
        };
        opening.bytes[0] = crate::link::frame::DELIMITER;
        self.out.push_back(opening);
        self.restart_hello(now_us);
        self.poll(now_us);
    }

    /// The port went away (`reason`: what the system said). The session reopens nothing itself;
    /// it waits for [`HostSession::port_opened`].
    pub fn port_lost(&mut self, now_us: u64, reason: &str) {
        self.now_us = now_us;
        self.port_open = false;
        self.out.clear();
        if !self.initial || self.handshake == Handshake::Done {
            self.link_down(DriverError::LinkLost {
                port: self.options.port.clone(),
                reason: reason.to_owned(),
            });
        }
        self.heard.port_lost(reason);
        self.restart_hello(now_us);
    }

    /// Advances the timers at `now_us`: resends, the handshake's timeout, the link timeout, the
    /// start-up steps, pings and heartbeats.
    pub fn poll(&mut self, now_us: u64) {
        self.now_us = now_us;
        self.poll_handshake(now_us);
        match self.acked.poll(now_us) {
            Ok(Some(message)) => self.send(&message, false),
            Ok(None) => {}
            Err(e) => self.command_failed(e),
        }
        self.poll_estop(now_us);
        self.poll_link(now_us);
        self.poll_steps(now_us);
    }

    /// The next frame to send, urgent ones first.
    pub fn next_outgoing(&mut self) -> Option<Outgoing> {
        self.out.pop_front()
    }

    /// The measurement of the latest telemetry; a fault raised since the last call (once), or why
    /// the link is down (every call while it is).
    pub fn measurement(&mut self) -> Result<Measurement, DriverError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(e) = &self.down {
            return Err(e.clone());
        }
        Ok(match &self.telemetry {
            Some(t) => self.units.measurement(t, self.zero()),
            None => Measurement::default(),
        })
    }

    /// The sensors' zeros in force: calibrated, or nominal (Vcc/2) until then.
    fn zero(&self) -> [u16; 3] {
        self.adc_zero
            .unwrap_or([crate::link::config::NOMINAL_ADC_ZERO_Q4; 3])
    }

    /// This cycle's demand.
    pub fn demand(&mut self, actuation: &Actuation, now_us: u64) -> Result<(), DriverError> {
        self.now_us = now_us;
        let power = !matches!(actuation, Actuation::Off);
        self.demand_steps(power, now_us);
        if self.phase == Phase::Ready {
            self.drive(actuation, now_us)?;
        }
        Ok(())
    }

    /// New loop settings: refused whole where the board's fields cannot hold them, else sent
    /// (now if the board is driving, or with the next driving `Config`).
    pub fn configure(&mut self, settings: &LoopSettings) -> Result<(), DriverError> {
        let loop_hz = self.loop_hz();
        self.units
            .config(
                settings,
                loop_hz,
                &self.terms(crate::link::Mode::Idle, self.units.current_clamp),
            )
            .map_err(|e| DriverError::Unsupported {
                driver: "serial",
                what: format!("set that on the board: {e}"),
            })?;
        if settings.compliance.enabled
            && let Some(hello) = &self.hello
            && !hello
                .capabilities
                .contains(crate::link::Capabilities::CURRENT_LIMIT)
        {
            return Err(DriverError::Unsupported {
                driver: "serial",
                what: "turn the current limit on: the board has no CURRENT_LIMIT capability".into(),
            });
        }
        self.settings = *settings;
        if self.arm != Arm::Off {
            let config = self.drive_config()?;
            self.push(Message::Config(config));
        }
        Ok(())
    }

    /// The e-stop: `EStop` at once, before anything queued, resent until acknowledged (three
    /// tries); the board stops driving.
    pub fn estop(&mut self, now_us: u64) {
        self.acked.clear();
        self.arm = Arm::Off;
        self.estop_sent = true;
        self.estop_retry = Some((now_us, 1));
        self.send(&Message::EStop, true);
    }

    fn poll_estop(&mut self, now_us: u64) {
        if let Some((sent, tries)) = self.estop_retry
            && now_us.saturating_sub(sent) >= acked::RETRY_US
        {
            if tries >= acked::TRIES {
                self.estop_retry = None;
            } else {
                self.estop_retry = Some((now_us, tries + 1));
                self.send(&Message::EStop, true);
            }
        }
    }

    /// The board's loop rate, Hz (1 kHz until it has said).
    fn loop_hz(&self) -> f64 {
        self.hello.map_or(1000.0, |h| f64::from(h.loop_hz.max(1)))
    }

    /// Queues an acknowledged command.
    fn push(&mut self, message: Message) {
        if let Err(e) = self.acked.push(message) {
            self.command_failed(e);
        }
    }

    /// Encodes and queues a frame.
    fn send(&mut self, message: &Message, urgent: bool) {
        if !self.port_open {
            self.stats.tx_dropped += 1;
            return;
        }
        let frame = self.encoder.encode(message);
        let mut out = Outgoing {
            bytes: [0; MAX_WIRE],
            len: frame.len(),
            urgent,
        };
        out.bytes[..frame.len()].copy_from_slice(&frame);
        self.stats.frames_tx += 1;
        self.stats.bytes_tx += frame.len() as u64;
        self.last_tx_us = self.now_us;
        if self.out.len() >= OUTGOING {
            // The port has not kept up: drop the oldest frame that is not the e-stop.
            if let Some(i) = self.out.iter().position(|o| !o.urgent) {
                self.out.remove(i);
                self.stats.tx_dropped += 1;
            }
        }
        if urgent {
            self.out.push_front(out);
        } else {
            self.out.push_back(out);
        }
    }

    /// Reports `e` at the next read (the first such since the last read).
    fn raise(&mut self, e: DriverError) {
        if self.error.is_none() {
            self.error = Some(e);
        }
    }

    /// The link is down for `why`: reported at every read until telemetry flows again; the board
    /// is told `Hello` (which idles it) until it answers.
    fn link_down(&mut self, why: DriverError) {
        if self.down.is_none() {
            self.down = Some(why);
        }
        self.acked.clear();
        self.arm = Arm::Off;
        self.telemetry = None;
        self.last_telemetry_us = None;
        self.initial = false;
    }
}
