//! Hardware in the loop, end to end without a server: the real `delta-hil` binary runs the real
//! firmware ELF in simavr on a pty of its own; this test is the PC, through that pty, with
//! delta-core's link encoding: handshake, start-up, setpoints the encoder counts follow, a push
//! the current limit yields to, `stall`, `corrupt`, the firmware's watchdog read back with `pwm`,
//! `unplug`, `replug` and `quit`. And the in-process workout, for the 1 kHz tick's cycle budget.
//!
//! Where simavr or the firmware is missing these tests say so and pass, unless
//! `DELTA_HIL_REQUIRED` is set (`cargo xtask test` sets it after installing both): then they fail.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use delta_core::link::{
    Capabilities, ClearFaults, FaultBits, Frame, Hello, Message, Mode, SetEncoders, StatusBits,
    Telemetry,
};
use delta_core::robot::RobotDescription;
use delta_hil::pc::{self, Client, Units};

/// Generous wall-clock limits: a loaded CI machine may run the harness slower than real time.
const WAIT: Duration = Duration::from_secs(30);

/// The firmware to run, or why the test cannot run here.
fn firmware() -> Option<PathBuf> {
    let required = std::env::var_os("DELTA_HIL_REQUIRED").is_some();
    let elf = delta_hil::default_elf();
    let missing = if !delta_hil::HAS_SIMAVR {
        Some("delta-hil was built without simavr".to_owned())
    } else if !elf.is_file() {
        Some(format!(
            "no firmware at {} (cargo xtask firmware)",
            elf.display()
        ))
    } else {
        None
    };
    match missing {
        None => Some(elf),
        Some(why) if required => panic!("hardware-in-the-loop test cannot run: {why}"),
        Some(why) => {
            eprintln!("skipped: {why}; cargo xtask test installs simavr and builds the firmware");
            None
        }
    }
}

/// The harness process: its stdin, its stdout lines, its port.
struct Harness {
    child: Child,
    stdin: ChildStdin,
    lines: mpsc::Receiver<String>,
    link: PathBuf,
}

impl Harness {
    fn start(elf: &Path) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_delta-hil"))
            .arg("--elf")
            .arg(elf)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start delta-hil");
        let stdin = child.stdin.take().expect("stdin");
        let stdout = child.stdout.take().expect("stdout");
        // One line per command: 64 answers are far more than a test leaves unread.
        let (tx, lines) = mpsc::sync_channel(64);
        std::thread::Builder::new()
            .name("hil-stdout".into())
            .spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        return;
                    }
                }
            })
            .expect("a thread for the harness's stdout");
        let link = PathBuf::from(lines.recv_timeout(WAIT).expect("the link path, first"));
        assert!(link.is_absolute(), "a bare path: {link:?}");
        Self {
            child,
            stdin,
            lines,
            link,
        }
    }

    /// Sends one command and returns its one-line answer.
    fn command(&mut self, line: &str) -> String {
        writeln!(self.stdin, "{line}").expect("write a command");
        self.stdin.flush().expect("flush");
        self.lines.recv_timeout(WAIT).expect("an answer")
    }

    fn ok(&mut self, line: &str) {
        assert_eq!(self.command(line), format!("ok {line}"));
    }

    /// `pwm`: (simulated time, PWM, simulated time it took these values).
    fn pwm(&mut self) -> (f64, [i16; 3], f64) {
        let reply = self.command("pwm");
        let f: Vec<&str> = reply.split_whitespace().collect();
        assert_eq!((f.len(), f[0]), (6, "pwm"), "{reply}");
        let n = |s: &str| s.parse::<i16>().expect("a PWM");
        let t = |s: &str| s.parse::<f64>().expect("a time");
        (t(f[1]), [n(f[2]), n(f[3]), n(f[4])], t(f[5]))
    }
}

/// The PC's end of the port.
struct Port {
    file: File,
    client: Client,
    inbox: Vec<Frame>,
    /// Telemetry from before the board received this frame of ours is stale (`last_rx_seq`).
    fresh_from: u16,
}

impl Port {
    fn open(link: &Path) -> Self {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(link)
            .expect("open the harness's port");
        let flags = nix::fcntl::fcntl(file.as_fd(), nix::fcntl::FcntlArg::F_GETFL).expect("flags");
        let flags = nix::fcntl::OFlag::from_bits_truncate(flags) | nix::fcntl::OFlag::O_NONBLOCK;
        nix::fcntl::fcntl(file.as_fd(), nix::fcntl::FcntlArg::F_SETFL(flags)).expect("set");
        Self {
            file,
            client: Client::new(),
            inbox: Vec::new(),
            fresh_from: 0,
        }
    }

    fn send(&mut self, message: &Message) -> u16 {
        let seq = self.client.next_seq();
        let bytes = self.client.frame(message);
        self.file.write_all(&bytes).expect("write the port");
        seq
    }

    /// Waits for readable bytes (at most `timeout`) and decodes them; true if any came.
    fn pump(&mut self, timeout: Duration) -> bool {
        let mut fds = [nix::poll::PollFd::new(
            self.file.as_fd(),
            nix::poll::PollFlags::POLLIN,
        )];
        let ms = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        if nix::poll::poll(&mut fds, ms).unwrap_or(0) == 0 {
            return false;
        }
        let mut buf = [0u8; 4096];
        match self.file.read(&mut buf) {
            Ok(n) if n > 0 => {
                for f in self.client.decode(&buf[..n]).into_iter().flatten() {
                    self.inbox.push(f);
                }
                true
            }
            _ => false,
        }
    }

    /// The next frame `want` takes (others are kept), within `WAIT`.
    fn expect(&mut self, what: &str, mut want: impl FnMut(&Message) -> bool) -> Frame {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(i) = self.inbox.iter().position(|f| want(&f.message)) {
                return self.inbox.remove(i);
            }
            assert!(Instant::now() < deadline, "no {what} from the board");
            self.pump(Duration::from_millis(100));
        }
    }

    fn command(&mut self, message: Message) {
        let seq = self.send(&message);
        let f = self.expect("Ack or Nack", |m| {
            matches!(m, Message::Ack(a) if a.seq == seq)
                || matches!(m, Message::Nack(n) if n.seq == seq)
        });
        assert!(matches!(f.message, Message::Ack(_)), "{message:?}: {f:?}");
    }

    /// The next fresh telemetry frame, dropping older ones.
    fn telemetry(&mut self) -> Telemetry {
        let fresh = self.fresh_from;
        let f = self.expect(
            "Telemetry",
            |m| matches!(m, Message::Telemetry(t) if t.last_rx_seq >= fresh),
        );
        self.inbox
            .retain(|f| !matches!(f.message, Message::Telemetry(_)));
        let Message::Telemetry(t) = f.message else {
            unreachable!()
        };
        t
    }
}

/// The firmware's watchdog while the test drives: a second, not the default 50 ms, so that a
/// busy machine that holds this test process up for a moment does not trip it (the watchdog
/// itself is tested with 50 ms, below).
const TEST_WATCHDOG_MS: u16 = 1000;

fn config(robot: &RobotDescription, mode: Mode, watchdog_ms: u16) -> delta_core::link::Config {
    delta_core::link::Config {
        watchdog_ms,
        ..pc::config(robot, mode, 2).expect("config")
    }
}

/// Handshake (Hello every 100 ms until answered), start-up and the joint loop, as the serial
/// driver will do it.
fn connect(port: &mut Port, robot: &RobotDescription) {
    let deadline = Instant::now() + WAIT;
    let reply = loop {
        port.file.write_all(&[0]).expect("delimiter");
        port.send(&Message::Hello(Hello { nonce: 0xC0DE }));
        port.pump(Duration::from_millis(100));
        if let Some(i) = port
            .inbox
            .iter()
            .position(|f| matches!(f.message, Message::HelloReply(r) if r.nonce == 0xC0DE))
        {
            break port.inbox.remove(i);
        }
        assert!(Instant::now() < deadline, "no HelloReply");
    };
    let Message::HelloReply(r) = reply.message else {
        unreachable!()
    };
    assert!(
        r.capabilities
            .contains(Capabilities::PWM | Capabilities::JOINT_PID | Capabilities::CURRENT_LIMIT)
    );
    assert!(
        r.capabilities.contains(Capabilities::EMULATED),
        "the simulated board says so"
    );
    assert_eq!((r.board_id, r.loop_hz, r.joints), (2560, 1000, 3));
    port.command(Message::Config(config(robot, Mode::Idle, TEST_WATCHDOG_MS)));
    port.command(Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    port.command(Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }));
    port.fresh_from = port.client.next_seq();
    port.command(Message::Config(config(
        robot,
        Mode::JointPid,
        TEST_WATCHDOG_MS,
    )));
}

/// One setpoint per telemetry towards `target` (rad), until `done` says so; returns the last
/// telemetry.
fn track(
    port: &mut Port,
    units: &Units,
    target: [f64; 3],
    mut done: impl FnMut(&Telemetry) -> bool,
) -> Telemetry {
    let deadline = Instant::now() + WAIT;
    loop {
        let t = port.telemetry();
        assert!(t.faults.is_empty(), "faults: {:?}", t.faults);
        let measured = t.counts.map(|c| units.angle(c));
        port.send(&Message::Setpoint(pc::setpoint(
            units, 255, &target, &measured, true,
        )));
        if done(&t) {
            return t;
        }
        assert!(Instant::now() < deadline, "not done: {t:?}");
    }
}

/// A bound for the silence loop: half a second of simulated time after the board's first
/// telemetry, or forever while there is none yet.
fn zero_at_most(port: &Port, seq: u16) -> f64 {
    port.inbox
        .iter()
        .find_map(|f| match f.message {
            Message::Telemetry(t) if t.last_rx_seq == seq => {
                Some(f64::from(t.board_time_us) * 1e-6 + 0.5)
            }
            _ => None,
        })
        .unwrap_or(f64::INFINITY)
}

#[test]
fn the_firmware_on_its_pty_follows_setpoints_yields_to_a_push_and_stops_on_silence() {
    let Some(elf) = firmware() else { return };
    let robot = RobotDescription::vca_delta();
    let units = Units::new(&robot);
    let mut h = Harness::start(&elf);
    let mut port = Port::open(&h.link);
    connect(&mut port, &robot);

    // The counts follow a setpoint to mid-stroke and settle there.
    let mid = 0.5 * (robot.geometry.joint_range[0] + robot.geometry.joint_range[1]);
    let goal = units.count(mid);
    let mut settled = 0;
    let t = track(&mut port, &units, [mid; 3], |t| {
        let near = t.counts.iter().all(|&c| (c - goal).abs() <= 2);
        settled = if near { settled + 1 } else { 0 };
        settled >= 100
    });
    assert!(t.status.contains(StatusBits::ENABLED));
    // The harness reads the board's own report, and the plant agrees with the encoders.
    let state = h.command("state");
    let f: Vec<&str> = state.split_whitespace().collect();
    assert_eq!(
        (f.len(), f[0], f[2], f[3]),
        (7, "state", "2", "0"),
        "{state}"
    );
    for j in 0..3 {
        let c: i32 = f[4 + j].parse().expect("a count");
        assert!((c - goal).abs() <= 3, "{state}");
    }
    let plant = h.command("plant");
    let p: Vec<f64> = plant
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().expect("a number"))
        .collect();
    assert_eq!(p.len(), 7, "{plant}");
    for j in 0..3 {
        assert!((p[1 + j] - mid).abs() < 0.01, "{plant}");
    }

    // A 5 N push down: the current limit pauses at least one joint's PID, which yields.
    h.ok("push 0 0 -5");
    let mut limited = false;
    track(&mut port, &units, [mid; 3], |t| {
        limited |= (0..3).any(|j| t.status.contains(StatusBits::limit(j)));
        limited
    });
    h.ok("push 0 0 0");

    // A stall: 200 ms of board time without a frame; heartbeats keep the board's watchdog fed.
    let (start, _, _) = h.pwm();
    h.ok("stall 200");
    // Board time is the simulated time to within its 1 ms tick.
    let mut times = vec![(start * 1e6) as u32];
    while times
        .iter()
        .max()
        .is_none_or(|&t| f64::from(t) < 1e6 * (start + 0.25))
    {
        if port.pump(Duration::from_millis(15)) {
            for f in port.inbox.drain(..) {
                if let Message::Telemetry(t) = f.message {
                    assert!(t.faults.is_empty(), "the board's watchdog stayed fed");
                    times.push(t.board_time_us);
                }
            }
        }
        port.send(&Message::Heartbeat);
    }
    // Frames written before the stall began may arrive after `start` was noted.
    times.sort_unstable();
    let gap = times.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    assert!(
        gap >= 198_000,
        "the longest silence was {gap} µs of board time"
    );

    // Corrupt every frame: the decoder refuses them all; then clean again.
    let errors = port.client.decoder().stats().dropped();
    h.ok("corrupt 1");
    let deadline = Instant::now() + WAIT;
    while port.client.decoder().stats().dropped() < errors + 20 {
        assert!(Instant::now() < deadline, "no refused frames");
        port.send(&Message::Heartbeat);
        port.pump(Duration::from_millis(15));
    }
    assert!(
        port.client.decoder().stats().crc_errors > 0,
        "CRC errors among them"
    );
    h.ok("corrupt 0");
    port.inbox.clear();
    track(&mut port, &units, [mid; 3], |_| true);

    // Silence from the PC after its last frame, a Config with the default 50 ms watchdog (new
    // gains in JointPid keep the loop running): the firmware zeroes the PWM within 60 ms of
    // simulated time. The harness says when the PWM went to zero; the board's telemetry says
    // when it had the Config (the first frame naming it as last received, every 2 ms).
    port.inbox.clear();
    let seq = port.client.next_seq();
    port.command(Message::Config(config(&robot, Mode::JointPid, 50)));
    let zero_at = loop {
        let (t, pwm, since) = h.pwm();
        if pwm == [0; 3] {
            break since;
        }
        assert!(t < zero_at_most(&port, seq), "still {pwm:?} at {t:.3} s");
    };
    let had = loop {
        if let Some(t) = port.inbox.iter().find_map(|f| match f.message {
            Message::Telemetry(t) if t.last_rx_seq == seq => Some(t),
            _ => None,
        }) {
            break t;
        }
        assert!(
            port.pump(Duration::from_secs(5)),
            "no telemetry after the Config"
        );
    };
    assert!(
        had.pwm.iter().any(|&p| p != 0),
        "holding takes current: {had:?}"
    );
    let delay = zero_at - (f64::from(had.board_time_us) * 1e-6 - 0.002);
    assert!(
        (0.045..=0.060).contains(&delay),
        "PWM zero {:.1} ms after the PC fell silent",
        1e3 * delay
    );
    let fault = port.expect("Fault", |m| matches!(m, Message::Fault(_)));
    let Message::Fault(f) = fault.message else {
        unreachable!()
    };
    assert_eq!(f.raised, FaultBits::WATCHDOG);

    // Unplugged, the port is gone; replugged, the same board answers on the same path.
    assert!(h.command("stall x").starts_with("error: "));
    h.ok("unplug");
    assert!(std::fs::metadata(&h.link).is_err(), "the port vanished");
    assert!(h.command("unplug").starts_with("error: "));
    h.ok("replug");
    let mut port = Port::open(&h.link);
    let deadline = Instant::now() + WAIT;
    loop {
        port.send(&Message::Hello(Hello { nonce: 7 }));
        port.pump(Duration::from_millis(100));
        if port
            .inbox
            .iter()
            .any(|f| matches!(f.message, Message::HelloReply(r) if r.nonce == 7))
        {
            break;
        }
        assert!(Instant::now() < deadline, "no HelloReply after replug");
    }

    // Noise: 300 bytes without a delimiter (more than the firmware's 256-byte receive ring), then
    // one. Dropped and counted, not a fault, and the link is in step again after it.
    let errors = port.telemetry().rx_errors;
    port.file.write_all(&[0x55; 300]).expect("noise");
    port.file.write_all(&[0]).expect("delimiter");
    port.send(&Message::Hello(Hello { nonce: 8 }));
    port.expect(
        "HelloReply",
        |m| matches!(m, Message::HelloReply(r) if r.nonce == 8),
    );
    let t = loop {
        let t = port.telemetry();
        if t.rx_errors != errors {
            break t;
        }
    };
    assert!(t.rx_errors.wrapping_sub(errors) >= 1, "counted");
    assert!(
        !t.faults.contains(FaultBits::RX_OVERRUN),
        "noise is no overrun: {:?}",
        t.faults
    );

    h.ok("quit");
    let status = h.child.wait().expect("exit");
    assert!(status.success(), "{status}");
    assert!(
        std::fs::symlink_metadata(&h.link).is_err(),
        "the link is removed"
    );
}

#[cfg(simavr)]
#[test]
fn the_workout_keeps_the_tick_in_budget_and_counts_every_encoder_edge() {
    let Some(elf) = firmware() else { return };
    let robot = RobotDescription::vca_delta();
    let report = delta_hil::scenario::workout(&elf, &robot, 3.0).expect("workout");
    eprintln!("{}", report.table());
    assert!(report.telemetry > 1000, "telemetry at 500 Hz");
    assert_eq!(report.bad_frames, 0);
    assert!(report.faults.is_empty(), "{:?}", report.faults);
    // Every edge the harness drove counted, through the drop and its re-arming Config.
    assert_eq!(report.count_error, [0; 3], "counts lost");
    // The main loop never holds interrupts off long (a Config's 870 cycles once did: an encoder
    // at the drop's 22 counts/ms changed both channels before its handler ran, fault ENCODER).
    let (off, at) = report.main_interrupts_off;
    assert!(off <= 200, "interrupts off {off} cycles at {at:#x}");
    // The encoder handlers run before the next edge of the same encoder can come.
    let gap = report.encoders.min_edge_gap.expect("edges");
    assert!(
        report.encoders.max_latency < gap,
        "an encoder interrupt waited {} cycles; edges came {gap} apart",
        report.encoders.max_latency
    );
    assert!(report.limit_ticks.iter().all(|&n| n > 0), "the limit acted");
    assert!(report.saturated_ticks.iter().all(|&n| n > 0), "saturation");
    assert!(
        report.tick.max_own <= 4000,
        "the tick took {} cycles of its 16000",
        report.tick.max_own
    );
    assert!(report.stack_peak < 1024, "stack {} B", report.stack_peak);
}
