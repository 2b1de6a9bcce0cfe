//! `--driver serial:PATH`: the board on a serial port. The link's logic is `delta-core`'s
//! [`HostSession`] (handshake, calibration, homing, setpoints, faults, metrics); this driver only
//! adds the port and the thread that serves it, so that the control loop never blocks on I/O.
//!
//! One named thread (`delta-serial`) owns the port: it reads with a 1 ms timeout, stamps what it
//! read with the time it arrived and hands it over a bounded queue, writes the frames the loop
//! queued (a second bounded queue), and, when the port fails or vanishes, says so and reopens the
//! path every 100 ms (the emulator's `replug` re-points the same path). The loop thread, in
//! [`Driver::read`] and [`Driver::actuate`], only moves bytes between those queues and the session:
//! a full outgoing queue drops the frame and counts it (`tx_dropped`); a full incoming queue makes
//! the port thread wait, never the loop.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_core::driver::{
    Actuation, ActuatorCommand, Driver, DriverError, DriverInfo, DriverKind, InnerLoop,
    LinkQuality, LoopSettings, Measurement, Startup,
};
use delta_core::host_link::{Handshake, HostSession, LinkMetrics, Outgoing, SessionOptions};
use delta_core::robot::RobotDescription;

use port::{PortEvent, PortThread, micros, open_port};

mod port;

/// Chunks of received bytes waiting for the loop at most (at 1 Mbaud and 1 kHz, a cycle brings
/// about 100 bytes; 256 chunks is far more than a cycle's worth).
const RX_QUEUE: usize = 256;
/// Frames waiting for the port at most; beyond, frames are dropped and counted.
const TX_QUEUE: usize = 128;
/// How often the loop publishes the link's metrics for `GET /api/metrics`.
const PUBLISH_EVERY_US: u64 = 20_000;

/// The link's latest metrics, for `GET /api/metrics` (`link`). The loop updates it with
/// `try_lock` (it never waits for a reader); readers copy it out.
pub type LinkCell = Arc<Mutex<LinkMetrics>>;

/// How the serial driver is set up (the command line's `--driver serial:PATH` and its options).
#[derive(Debug, Clone, PartialEq)]
pub struct SerialOptions {
    /// The port, as the user named it.
    pub port: String,
    /// Baud rate (8N1).
    pub baud: u32,
    /// Where the joint loop runs.
    pub inner_loop: InnerLoop,
    /// No telemetry for this long is a link fault.
    pub link_timeout: Duration,
    /// The board's own watchdog (every `Config` carries it), ms, 10..=1000.
    pub watchdog_ms: u16,
    /// The first handshake fails after this long without an answer.
    pub handshake_timeout: Duration,
    /// The server's loop period (`--inner-loop pc` is refused where the round trip is longer).
    pub loop_period: Duration,
}

impl SerialOptions {
    /// The options the command line gives for `port` (`--driver serial:PORT` and the serial
    /// flags), for a loop at `rate_hz`.
    pub fn from_args(port: &str, args: &crate::cli::SerialArgs, rate_hz: f64) -> Self {
        Self {
            port: port.to_owned(),
            baud: args.baud,
            inner_loop: match args.inner_loop {
                crate::cli::InnerLoopArg::Board => InnerLoop::Board,
                crate::cli::InnerLoopArg::Pc => InnerLoop::Pc,
            },
            link_timeout: Duration::from_millis(args.link_timeout_ms),
            watchdog_ms: args.watchdog_ms,
            handshake_timeout: Duration::from_millis(args.handshake_timeout_ms),
            loop_period: Duration::from_secs_f64(1.0 / rate_hz),
        }
    }
}

/// Why the serial driver could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SerialStartError {
    /// The port would not open.
    #[error("cannot open the serial port {port}: {reason}")]
    Open {
        /// The port.
        port: String,
        /// What the system said.
        reason: String,
    },
    /// The board did not answer as it should (silence, garbage, another version, a round trip
    /// too slow for `--inner-loop pc`).
    #[error("{0}")]
    Handshake(DriverError),
    /// The port thread would not start.
    #[error("cannot start the serial port thread: {0}")]
    Thread(std::io::Error),
}

/// The board on a serial port.
pub struct SerialDriver {
    session: HostSession,
    info: DriverInfo,
    epoch: Instant,
    events: Receiver<PortEvent>,
    frames: SyncSender<Outgoing>,
    metrics: LinkCell,
    last_publish_us: u64,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SerialDriver {
    /// Opens the port, starts its thread and handshakes; returns once the board has answered (the
    /// calibration and homing that follow run in the loop, as `state.startup` shows), or with an
    /// error naming the port and what it heard.
    pub fn open(
        robot: &RobotDescription,
        options: &SerialOptions,
    ) -> Result<Self, SerialStartError> {
        let port = open_port(&options.port, options.baud).map_err(|e| SerialStartError::Open {
            port: options.port.clone(),
            reason: e.to_string(),
        })?;
        let session = HostSession::new(
            robot,
            SessionOptions {
                baud: options.baud,
                inner_loop: options.inner_loop,
                link_timeout_us: micros(options.link_timeout),
                watchdog_ms: options.watchdog_ms,
                handshake_timeout_us: micros(options.handshake_timeout),
                loop_period_us: micros(options.loop_period).max(1),
                ..SessionOptions::new(options.port.clone())
            },
        );
        let (event_tx, events) = std::sync::mpsc::sync_channel(RX_QUEUE);
        let (frames, frame_rx) = std::sync::mpsc::sync_channel(TX_QUEUE);
        let stop = Arc::new(AtomicBool::new(false));
        let epoch = Instant::now();
        let thread = {
            let stop = stop.clone();
            let worker = PortThread {
                path: options.port.clone(),
                baud: options.baud,
                epoch,
                events: event_tx,
                frames: frame_rx,
                stop,
            };
            std::thread::Builder::new()
                .name("delta-serial".into())
                .spawn(move || worker.run(port))
                .map_err(SerialStartError::Thread)?
        };
        let mut driver = Self {
            session,
            info: DriverInfo {
                kind: DriverKind::Serial,
                port: Some(options.port.clone()),
                baud: Some(options.baud),
                inner_loop: Some(options.inner_loop),
            },
            epoch,
            events,
            frames,
            metrics: LinkCell::default(),
            last_publish_us: 0,
            stop,
            thread: Some(thread),
        };
        let now = driver.now_us();
        driver.session.port_opened(now);
        driver.flush();
        loop {
            match driver.session.handshake() {
                Handshake::Done => return Ok(driver),
                Handshake::Failed(e) => return Err(SerialStartError::Handshake(e.clone())),
                Handshake::Pending => driver.wait(Duration::from_millis(5)),
            }
        }
    }

    /// The round trip measured so far: right after [`SerialDriver::open`], the handshake's Pings
    /// (for `--inner-loop pc`), sent at no particular phase of the board's tick.
    pub fn round_trip(&self) -> delta_core::host_link::RttPercentiles {
        self.session.metrics().rtt_us
    }

    /// The link's metrics, as the loop last published them.
    pub fn metrics(&self) -> LinkCell {
        self.metrics.clone()
    }

    fn now_us(&self) -> u64 {
        micros(self.epoch.elapsed())
    }

    /// Waits up to `timeout` for the port thread, then takes in everything it said.
    fn wait(&mut self, timeout: Duration) {
        match self.events.recv_timeout(timeout) {
            Ok(event) => self.take(event),
            Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {}
        }
        self.pump();
    }

    /// Takes in what the port thread said, advances the session's timers, sends what it queued.
    fn pump(&mut self) {
        loop {
            match self.events.try_recv() {
                Ok(event) => self.take(event),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    let now = self.now_us();
                    self.session
                        .port_lost(now, "the serial port thread stopped");
                    break;
                }
            }
        }
        let now = self.now_us();
        self.session.poll(now);
        self.flush();
        if now.saturating_sub(self.last_publish_us) >= PUBLISH_EVERY_US {
            self.last_publish_us = now;
            if let Ok(mut cell) = self.metrics.try_lock() {
                *cell = self.session.metrics();
            }
        }
    }

    fn take(&mut self, event: PortEvent) {
        match event {
            PortEvent::Bytes { buf, len, at_us } => self.session.receive(&buf[..len], at_us),
            PortEvent::Reopened => {
                let now = self.now_us();
                self.session.port_opened(now);
            }
            PortEvent::Lost(reason) => {
                let now = self.now_us();
                self.session.port_lost(now, &reason);
            }
        }
    }

    /// Hands the session's frames to the port thread; what does not fit is dropped and counted.
    fn flush(&mut self) {
        while let Some(frame) = self.session.next_outgoing() {
            match self.frames.try_send(frame) {
                Ok(()) => {}
                Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                    self.session.count_tx_dropped(1);
                }
            }
        }
    }
}

impl Drop for SerialDriver {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Driver for SerialDriver {
    fn info(&self) -> DriverInfo {
        self.info.clone()
    }

    fn startup(&self) -> Startup {
        self.session.startup()
    }

    fn read(&mut self, _period: f64) -> Result<Measurement, DriverError> {
        self.pump();
        self.session.measurement()
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        self.actuate(&Actuation::Pwm(*command))
    }

    fn actuate(&mut self, actuation: &Actuation) -> Result<(), DriverError> {
        let now = self.now_us();
        let result = self.session.demand(actuation, now);
        self.flush();
        result
    }

    fn configure(&mut self, settings: &LoopSettings) -> Result<(), DriverError> {
        let result = self.session.configure(settings);
        self.flush();
        result
    }

    fn estop(&mut self) -> Result<(), DriverError> {
        let now = self.now_us();
        self.session.estop(now);
        self.flush();
        Ok(())
    }

    fn link_quality(&self) -> Option<LinkQuality> {
        Some(self.session.quality())
    }
}

#[cfg(test)]
mod tests {
    // The serial driver over a real pseudo-terminal: a board (`delta_core::host_link::test_board`,
    // built on `delta_core::link`'s encoders) answers on the master side at 1 kHz
    // (`delta_pty::ClockedBoard`); the driver opens the slave side by its path.

    use std::time::{Duration, Instant};

    use delta_core::driver::{Actuation, Driver, DriverError, DriverKind, InnerLoop, Startup};
    use delta_core::host_link::test_board::TestBoard;
    use delta_core::link::LINK_VERSION;
    use delta_pty::{ClockedBoard, Pty};

    use super::*;

    fn robot() -> RobotDescription {
        delta_assets::resolve(delta_assets::DEFAULT).expect("the default robot")
    }

    fn options(port: &str) -> SerialOptions {
        SerialOptions {
            port: port.to_owned(),
            baud: 1_000_000,
            inner_loop: InnerLoop::Board,
            // Not the 50 ms default: these tests share a loaded machine, where a thread may wait
            // that long for a core; the session's own tests check the timeout in board time.
            link_timeout: Duration::from_millis(1000),
            watchdog_ms: delta_core::link::config::DEFAULT_WATCHDOG_MS,
            handshake_timeout: Duration::from_millis(400),
            loop_period: Duration::from_millis(1),
        }
    }

    /// A pty for the board, and its slave's path for the driver (as it would open `/dev/ttyACM0`).
    fn pty() -> (Pty, String) {
        let pty = Pty::open().expect("openpty");
        let path = pty.slave_path().to_string_lossy().into_owned();
        (pty, path)
    }

    /// Runs the driver as the control loop would (1 ms cycles, power allowed) until `done`, or fails
    /// after `cycles` cycles.
    fn cycle_until(
        driver: &mut SerialDriver,
        cycles: u32,
        mut done: impl FnMut(&SerialDriver) -> bool,
    ) {
        for _ in 0..cycles {
            let _ = driver.read(1e-3);
            let _ = driver.actuate(&Actuation::Standby);
            if done(driver) {
                return;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!(
            "not done after {cycles} cycles: startup {}, metrics {:?}",
            driver.startup(),
            driver.metrics().lock().map(|m| *m)
        );
    }

    #[test]
    fn over_a_pty_it_handshakes_calibrates_homes_and_counts_the_link() {
        let (pty, path) = pty();
        let _board = ClockedBoard::start(pty, TestBoard::new(LINK_VERSION)).expect("board");
        let mut driver = SerialDriver::open(&robot(), &options(&path)).expect("handshake");
        let info = driver.info();
        assert_eq!(info.kind, DriverKind::Serial);
        assert_eq!(info.port.as_deref(), Some(path.as_str()));
        assert_eq!(info.inner_loop, Some(InnerLoop::Board));
        // The handshake is done; configuring still reads as `handshake` until the first telemetry.
        let mut steps = vec![driver.startup()];
        // 0.5 s of calibration and homing's stand-still on the board's clock: well within 10 s.
        cycle_until(&mut driver, 10_000, |d| {
            if steps.last() != Some(&d.startup()) {
                steps.push(d.startup());
            }
            d.startup() == Startup::Ready
        });
        if steps.first() == Some(&Startup::Handshake) {
            steps.remove(0);
        }
        assert_eq!(
            steps,
            [Startup::Calibrating, Startup::Homing, Startup::Ready],
            "in order, once each"
        );
        assert!(driver.read(1e-3).is_ok());
        // Published every 20 ms: wait for a figure with telemetry in it.
        cycle_until(&mut driver, 1000, |d| {
            d.metrics()
                .lock()
                .map(|m| m.telemetry_hz > 0.0)
                .unwrap_or(false)
        });
        let m = *driver.metrics().lock().expect("metrics");
        assert!(m.frames_rx > 100 && m.frames_tx > 5, "{m:?}");
        assert!(
            m.bytes_rx > m.frames_rx && m.bytes_tx > m.frames_tx,
            "{m:?}"
        );
        assert_eq!(m.crc_errors, 0, "{m:?}");
        assert_eq!(m.reconnects, 0, "{m:?}");
        let q = driver.link_quality().expect("a link");
        assert!(q.telemetry_hz > 0.0, "{q:?}");
    }

    #[test]
    fn a_silent_port_is_a_start_up_error_naming_the_port_within_the_handshake_timeout() {
        let (_pty, path) = pty();
        let started = Instant::now();
        let e = match SerialDriver::open(&robot(), &options(&path)) {
            Ok(_) => panic!("nothing answered, yet the handshake passed"),
            Err(e) => e,
        };
        let took = started.elapsed();
        let message = e.to_string();
        assert!(message.contains(&path), "{message}");
        assert!(
            matches!(e, SerialStartError::Handshake(_)),
            "a handshake error: {message}"
        );
        // The timeout is 400 ms; the session counts it from the first Hello.
        assert!(took >= Duration::from_millis(400), "{took:?}");
    }

    #[test]
    fn a_board_of_another_version_is_refused_naming_both_versions() {
        let (pty, path) = pty();
        let other = LINK_VERSION + 1;
        let _board = ClockedBoard::start(pty, TestBoard::new(other)).expect("board");
        let e = match SerialDriver::open(&robot(), &options(&path)) {
            Ok(_) => panic!("a board of version {other} passed the handshake"),
            Err(e) => e,
        };
        match &e {
            SerialStartError::Handshake(DriverError::VersionMismatch { board, host, port }) => {
                assert_eq!((*board, *host), (other, LINK_VERSION));
                assert_eq!(port, &path);
            }
            _ => panic!("expected a version mismatch, got {e}"),
        }
        let message = e.to_string();
        assert!(
            message.contains(&format!("version {other}"))
                && message.contains(&format!("speaks {LINK_VERSION}")),
            "{message}"
        );
    }

    #[test]
    fn a_port_that_does_not_exist_is_named() {
        let e = match SerialDriver::open(&robot(), &options("/dev/delta-no-such-port")) {
            Ok(_) => panic!("opened a port that does not exist"),
            Err(e) => e,
        };
        let message = e.to_string();
        assert!(
            message.contains("cannot open the serial port /dev/delta-no-such-port"),
            "{message}"
        );
    }
}
