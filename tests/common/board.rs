//! A board on a port, for the tests of the serial link: the real `delta-server emulate-board`
//! process ([`Emulator`]: its stdin commands and one-line answers, the port's path from its first
//! stdout line), the PC's end of that port ([`Port`]: raw, non-blocking, framed with delta-core's
//! link), and the PC's conversions of the robot description into the board's integers
//! (`docs/SERIAL.md` section 9, "Converting on the PC"). `delta-hil` prints its port and answers
//! the same commands, so a test written on [`Emulator`]'s methods can drive either
//! ([`Emulator::start_hil`], found by [`Hil::find`]); [`BoardSide`] names the three a server may
//! drive.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Write};
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, sync_channel};
use std::time::{Duration, Instant};

use delta_core::link::fixed::{ContinuousGains, FixedGains, filter_alpha_q16, unsigned_q};
use delta_core::link::{
    Config, ConfigFlags, Decoder, Encoder, Frame, LinkError, Message, Mode, Setpoint,
    SetpointFlags, Telemetry,
};
use delta_core::robot::RobotDescription;
use delta_core::statics::StaticModel;
use nix::fcntl::{FcntlArg, OFlag, fcntl};
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};

use super::{SERVER, TIMEOUT, machine};

/// A running board process, quit (or killed) when dropped: `delta-server emulate-board`
/// ([`Emulator::start`]) or `delta-hil`, the firmware in simavr ([`Emulator::start_hil`]), which
/// print their port's path first and answer the same stdin commands.
pub struct Emulator {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    /// The port's path: the first line it printed.
    pub link: PathBuf,
    _machine: machine::Machine,
}

impl Emulator {
    /// Starts `delta-server emulate-board ARGS` and reads the port's path.
    pub fn start(args: &[&str]) -> Self {
        let mut command = Command::new(SERVER);
        command.arg("emulate-board").args(args);
        Self::spawn(command, "delta-server emulate-board")
    }

    /// Starts `delta-hil` on the firmware (see [`Hil::find`]) and reads the port's path.
    pub fn start_hil(hil: &Hil) -> Self {
        let mut command = Command::new(&hil.exe);
        command.arg("--elf").arg(&hil.elf);
        Self::spawn(command, "delta-hil")
    }

    fn spawn(mut command: Command, what: &str) -> Self {
        let machine = machine::share();
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {what}: {e}"));
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().expect("stdout");
        let (tx, lines) = sync_channel(64);
        std::thread::Builder::new()
            .name("emulator-stdout".into())
            .spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        return;
                    }
                }
            })
            .expect("stdout reader");
        let link = PathBuf::from(
            lines
                .recv_timeout(TIMEOUT)
                .unwrap_or_else(|_| panic!("{what} printed no port path")),
        );
        assert!(link.is_absolute(), "a bare path: {link:?}");
        Self {
            child,
            stdin,
            lines,
            link,
            _machine: machine,
        }
    }

    /// Sends one command and returns its one-line answer.
    pub fn command(&mut self, line: &str) -> String {
        let stdin = self.stdin.as_mut().expect("stdin open");
        writeln!(stdin, "{line}").expect("write a command");
        stdin.flush().expect("flush");
        self.lines.recv_timeout(TIMEOUT).expect("an answer")
    }

    /// Sends a command that must be applied.
    pub fn ok(&mut self, line: &str) {
        assert_eq!(self.command(line), format!("ok {line}"));
    }

    /// `pwm`: simulated time, the PWM the board drives, and the simulated time it took these
    /// values.
    pub fn pwm(&mut self) -> (f64, [i16; 3], f64) {
        let reply = self.command("pwm");
        let f: Vec<&str> = reply.split_whitespace().collect();
        assert_eq!((f.len(), f[0]), (6, "pwm"), "{reply}");
        let n = |s: &str| s.parse::<i16>().expect("a PWM");
        let t = |s: &str| s.parse::<f64>().expect("a time");
        (t(f[1]), [n(f[2]), n(f[3]), n(f[4])], t(f[5]))
    }

    /// `plant`: simulated time, joint angles (rad) and coil currents (A).
    pub fn plant(&mut self) -> (f64, [f64; 3], [f64; 3]) {
        let reply = self.command("plant");
        let v: Vec<f64> = reply
            .split_whitespace()
            .skip(1)
            .map(|v| v.parse().expect("a number"))
            .collect();
        assert_eq!(v.len(), 7, "{reply}");
        (v[0], [v[1], v[2], v[3]], [v[4], v[5], v[6]])
    }

    /// The names of the process's threads (Linux: `/proc/PID/task/*/comm`).
    pub fn threads(&self) -> Vec<String> {
        let tasks = format!("/proc/{}/task", self.child.id());
        let mut names: Vec<String> = std::fs::read_dir(tasks)
            .expect("the process's tasks")
            .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
            .map(|n| n.trim().to_owned())
            .collect();
        names.sort();
        names
    }

    /// Sends `quit` and waits for the process to end.
    pub fn quit(mut self) -> ExitStatus {
        self.ok("quit");
        self.wait()
    }

    /// Waits for the process to end (after `quit`, or the end of its stdin).
    pub fn wait(&mut self) -> ExitStatus {
        self.stdin = None;
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(status) = self.child.try_wait().expect("wait") {
                return status;
            }
            assert!(Instant::now() < deadline, "emulate-board did not exit");
            std::thread::sleep(super::wait::POLL);
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            // The end of stdin quits it (and removes its link); kill it if that does not.
            self.stdin = None;
            let deadline = Instant::now() + Duration::from_secs(2);
            while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < deadline {
                std::thread::sleep(super::wait::POLL);
            }
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Which board the server drives ([`super::side::OnSide`]): the end-to-end scenarios of
/// `tests/sides.rs` run on each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardSide {
    /// `--driver sim`: the simulator in the server.
    Sim,
    /// `--driver serial:PTY` on `delta-server emulate-board`.
    Emulator,
    /// `--driver serial:PTY` on `delta-hil`: the real firmware in simavr against the plant.
    Hil,
}

/// Where `delta-hil` and the firmware are, found beside the server under test.
pub struct Hil {
    /// `delta-hil`, next to `delta-server` in the target directory (cargo builds it with the
    /// workspace; `cargo build -p delta-hil` alone after a change to it).
    pub exe: PathBuf,
    /// `$DELTA_FIRMWARE_ELF`, else `firmware/delta.elf` in the target directory (`cargo xtask
    /// firmware`).
    pub elf: PathBuf,
}

impl Hil {
    /// The harness and firmware, or `None` with the reason on stderr where either is missing
    /// (or `delta-hil` was built without simavr) — hil/tests/hil.rs's convention: the tests say
    /// so and pass, unless `DELTA_HIL_REQUIRED` is set (`cargo xtask test` sets it after
    /// installing the AVR packages and building the firmware), when they fail saying why.
    pub fn find() -> Option<Self> {
        let exe = Path::new(SERVER).with_file_name("delta-hil");
        let elf = std::env::var_os("DELTA_FIRMWARE_ELF").map_or_else(
            || {
                let target = Path::new(SERVER).parent().and_then(Path::parent);
                target
                    .unwrap_or(Path::new("target"))
                    .join("firmware/delta.elf")
            },
            PathBuf::from,
        );
        let built_with_simavr = || {
            Command::new(&exe)
                .arg("--version")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success())
        };
        let missing = if !exe.is_file() {
            Some(format!(
                "no harness at {} (cargo build -p delta-hil)",
                exe.display()
            ))
        } else if !built_with_simavr() {
            Some(format!(
                "{} was built without simavr (install libsimavr-dev, rebuild)",
                exe.display()
            ))
        } else if !elf.is_file() {
            Some(format!(
                "no firmware at {} (cargo xtask firmware)",
                elf.display()
            ))
        } else {
            None
        };
        match missing {
            None => Some(Self { exe, elf }),
            Some(why) if std::env::var_os("DELTA_HIL_REQUIRED").is_some() => {
                panic!("the hardware-in-the-loop case cannot run: {why}")
            }
            Some(why) => {
                eprintln!(
                    "skipped: {why}; cargo xtask test installs simavr and builds the firmware"
                );
                None
            }
        }
    }
}

/// The PC's end of a board's port.
pub struct Port {
    file: File,
    pub encoder: Encoder,
    pub decoder: Decoder,
    /// Frames received and not yet taken.
    pub inbox: Vec<Frame>,
    /// Frames the decoder refused.
    pub refused: Vec<LinkError>,
}

impl Port {
    /// Opens the port at `path` (raw already: the emulator set its slave so), non-blocking.
    pub fn open(path: &Path) -> std::io::Result<Self> {
        Self::open_version(path, delta_core::link::LINK_VERSION)
    }

    /// Opens the port speaking protocol `version`.
    pub fn open_version(path: &Path, version: u8) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)?;
        let flags = fcntl(file.as_fd(), FcntlArg::F_GETFL)?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(file.as_fd(), FcntlArg::F_SETFL(flags))?;
        Ok(Self {
            file,
            encoder: Encoder::with_version(version),
            decoder: Decoder::with_version(version),
            inbox: Vec::new(),
            refused: Vec::new(),
        })
    }

    /// Sends `message` as the next frame; returns its seq.
    pub fn send(&mut self, message: &Message) -> u16 {
        let seq = self.encoder.next_seq();
        let frame = self.encoder.encode(message);
        self.file.write_all(&frame).expect("write the port");
        seq
    }

    /// Writes bytes as they are (a frame of another encoder, noise).
    pub fn write_raw(&mut self, bytes: &[u8]) {
        self.file.write_all(bytes).expect("write the port");
    }

    /// Waits at most `timeout` for bytes and decodes them; false if none came (or the port has
    /// gone: its reads fail).
    pub fn pump(&mut self, timeout: Duration) -> bool {
        let ms = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        let mut fds = [PollFd::new(self.file.as_fd(), PollFlags::POLLIN)];
        if poll(&mut fds, PollTimeout::from(ms)).unwrap_or(0) == 0 {
            return false;
        }
        let mut buf = [0u8; 4096];
        match self.file.read(&mut buf) {
            Ok(n) if n > 0 => {
                for f in self.decoder.feed(&buf[..n]) {
                    match f {
                        Ok(f) => self.inbox.push(f),
                        Err(e) => self.refused.push(e),
                    }
                }
                true
            }
            _ => false,
        }
    }

    /// The first frame `want` takes (the others are kept), within [`TIMEOUT`].
    pub fn expect(&mut self, what: &str, mut want: impl FnMut(&Message) -> bool) -> Frame {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            if let Some(i) = self.inbox.iter().position(|f| want(&f.message)) {
                return self.inbox.remove(i);
            }
            assert!(Instant::now() < deadline, "no {what} from the board");
            self.pump(Duration::from_millis(50));
        }
    }

    /// Sends a command the board acknowledges and waits for its Ack (a Nack fails the test).
    pub fn acked(&mut self, message: &Message) {
        let seq = self.send(message);
        let f = self.expect("Ack or Nack", |m| {
            matches!(m, Message::Ack(a) if a.seq == seq)
                || matches!(m, Message::Nack(n) if n.seq == seq)
        });
        assert!(matches!(f.message, Message::Ack(_)), "{message:?}: {f:?}");
    }

    /// Takes the telemetry frames received so far, oldest first, without waiting.
    pub fn telemetry_now(&mut self) -> Vec<Telemetry> {
        let mut seen = Vec::new();
        self.inbox.retain(|f| match f.message {
            Message::Telemetry(t) => {
                seen.push(t);
                false
            }
            _ => true,
        });
        seen
    }

    /// Takes the telemetry frames received so far, oldest first, waiting for at least one.
    pub fn telemetry(&mut self) -> Vec<Telemetry> {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let seen = self.telemetry_now();
            if !seen.is_empty() {
                return seen;
            }
            assert!(Instant::now() < deadline, "no telemetry from the board");
            self.pump(Duration::from_millis(50));
        }
    }

    /// Whether the port has gone (the emulator closed its pty): it hangs up, or its reads fail.
    pub fn hung_up(&mut self) -> bool {
        let mut fds = [PollFd::new(self.file.as_fd(), PollFlags::POLLIN)];
        if poll(&mut fds, PollTimeout::from(100u16)).unwrap_or(0) == 0 {
            return false;
        }
        let hup = fds[0]
            .revents()
            .is_some_and(|r| r.intersects(PollFlags::POLLHUP | PollFlags::POLLERR));
        let mut buf = [0u8; 4096];
        hup || matches!(self.file.read(&mut buf), Ok(0) | Err(_))
    }
}

/// The PC's view of the robot in the board's units.
pub struct Units {
    robot: RobotDescription,
    statics: StaticModel,
    /// Amperes per ADC count (nominal sensitivity, the 5 V reference, 10 bits).
    pub amps_per_count: f64,
    /// PWM per ampere of holding current: R / (V / pwm_max).
    pub pwm_per_amp: f64,
    /// The current sensors' zero readings, Q4 ADC counts, that `config` sends: mid-scale until the
    /// PC calibrates them at rest ([`Units::calibrate`]), as section 11's start-up does.
    pub adc_zero_q4: [u16; 3],
}

impl Units {
    /// Of the shipped robot.
    pub fn shipped() -> Self {
        let robot = RobotDescription::vca_delta();
        let s = &robot.sensors;
        let e = &robot.electronics;
        Self {
            amps_per_count: s.adc_reference / f64::from(1u32 << s.adc_bits) / s.current_sensitivity,
            pwm_per_amp: robot.actuator.resistance / (e.supply_voltage / f64::from(e.pwm_max)),
            statics: StaticModel::new(&robot),
            robot,
            adc_zero_q4: [8192; 3],
        }
    }

    /// Takes each sensor's zero as the mean raw reading of `frames` (the coils off, at rest): each
    /// unit's offset is the plant's own (`[plant].current_offset`), up to ±40 mV.
    pub fn calibrate(&mut self, frames: &[Telemetry]) {
        let n = frames.len().max(1) as f64;
        self.adc_zero_q4 = [0, 1, 2].map(|j| {
            let sum: f64 = frames.iter().map(|t| f64::from(t.adc[j])).sum();
            (16.0 * sum / n).round() as u16
        });
    }

    /// The robot.
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// The count at angle `theta`, homed on the lower stop.
    pub fn count(&self, theta: f64) -> i32 {
        ((theta - self.robot.geometry.joint_range[0]) * self.robot.sensors.counts_per_radian())
            .round() as i32
    }

    /// The angle at `count`.
    pub fn angle(&self, count: i32) -> f64 {
        self.robot.geometry.joint_range[0]
            + f64::from(count) / self.robot.sensors.counts_per_radian()
    }

    /// Mid-stroke, rad.
    pub fn mid(&self) -> f64 {
        let r = self.robot.geometry.joint_range;
        0.5 * (r[0] + r[1])
    }

    /// The board's `Config` in `mode`: the robot's gains at 1 kHz, telemetry every `divisor`
    /// ticks, the watchdog `watchdog_ms`, the stroke's count limits.
    pub fn config(&self, mode: Mode, divisor: u16, watchdog_ms: u16) -> Config {
        let c = &self.robot.control;
        let gains = FixedGains::from_continuous(
            &ContinuousGains {
                kp: c.kp,
                ki: c.ki,
                kd: c.kd,
                derivative_filter: c.derivative_filter,
            },
            1000.0,
        )
        .expect("the shipped gains fit");
        let limiter = 0.5 * self.amps_per_count * self.pwm_per_amp;
        let mut config = Config {
            mode,
            flags: ConfigFlags::COMPLIANCE,
            watchdog_ms,
            telemetry_divisor: divisor,
            pwm_max: self.robot.electronics.pwm_max,
            dead_band: u16::try_from(c.dead_band).expect("a small dead band"),
            current_alpha_q16: filter_alpha_q16("current", 0.003, 1000.0).expect("alpha"),
            limiter_gain_q12: unsigned_q("limiter", limiter, 12).expect("limiter"),
            margin_q4: unsigned_q("margin", c.compliance_margin / self.amps_per_count, 4)
                .expect("margin"),
            count_min: [0; 3],
            count_max: [self.count(self.robot.geometry.joint_range[1]); 3],
            adc_zero_q4: self.adc_zero_q4,
            ..Config::default()
        };
        gains.apply_to(&mut config);
        config
    }

    /// The setpoint towards `theta` on every joint, with the static model's feedforward there and
    /// its expected current at the `measured` counts; the current limit may act.
    pub fn setpoint(&self, theta: f64, measured: [i32; 3]) -> Setpoint {
        let current = |angles: [f64; 3]| {
            self.statics
                .at_angles(&angles)
                .map(|s| s.map(|j| j.current))
                .unwrap_or([0.0; 3])
        };
        let ff = current([theta; 3]);
        let expected = current(measured.map(|c| self.angle(c)));
        Setpoint {
            target: [self.count(theta); 3],
            feedforward_pwm: ff.map(|i| (i * self.pwm_per_amp).round() as i16),
            expected_current_q4: expected.map(|i| (i / self.amps_per_count * 16.0).round() as i16),
            flags: SetpointFlags::LIMIT,
        }
    }
}
