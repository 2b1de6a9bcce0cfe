//! `delta-server emulate-board`: the board without the board. delta-core's model of the firmware
//! ([`delta_core::board::Board`]) runs its 1 kHz tick against the physics simulator
//! ([`delta_core::board::Rig`]: the `Plant` and the sensor models `SimDriver` reads), paced to the
//! wall clock, and speaks the link protocol on a pseudo-terminal whose slave a stable symlink
//! names: `delta-server --driver serial:PATH` opens it like the real board's port.
//!
//! - **stdout**: the symlink's path, bare, as the first line; then one line per stdin command.
//! - **stdin**: the bench's commands ([`delta_core::board::bench`], the same as `delta-hil`'s):
//!   `unplug`, `replug`, `stall MS`, `corrupt P`, `push FX FY FZ`, `quit`, and the queries `pwm`,
//!   `state`, `plant`. The end of stdin quits too.
//! - **The line** ([`wire`]): each direction carries baud/10 bytes a second; the board's frames
//!   wait in its UART's 128-byte ring (a `Telemetry` that finds it full is dropped, as the
//!   firmware drops it); the PC's bytes reach the board at the line's pace.
//!
//! One named thread ([`BOARD_THREAD`]) runs the simulation, the pty (non-blocking) and the
//! replies, a millisecond of simulated time per turn: before each physics substep it reads what
//! the PC wrote and hands the board the bytes the line has carried, after it writes the bytes the
//! board's UART has sent; at the end of the millisecond the board ticks. A second thread reads
//! stdin lines into a bounded channel; the main thread waits for both. Paced, a turn never
//! finishes ahead of the wall clock; behind it (a busy machine), the simulation catches up at most
//! [`MAX_CATCH_UP`] and lets the rest of the lag go, so simulated time never races to catch up
//! under a PC that sends at wall-clock rate (50 ms of the board's
//! watchdog could pass between two of its frames).

pub mod wire;

use std::io::{BufRead, Write};
use std::process::ExitCode;
use std::sync::mpsc::{Receiver, TryRecvError, sync_channel};
use std::time::{Duration, Instant};

use anyhow::Context;
use delta_core::board::bench::{self, Command};
use delta_core::board::{Board, Identity, Rig};
use delta_core::robot::RobotDescription;
use delta_pty::{Link, Pty};

use crate::cli::EmulateBoardArgs;
use wire::{BoardTx, PcTx};

/// The most simulated time a paced emulator runs ahead of a slipped clock to catch up, s.
pub const MAX_CATCH_UP: f64 = 0.005;
/// Stdin lines waiting for the simulation thread; a faster writer waits for room.
const COMMAND_QUEUE: usize = 64;

/// The name of the thread that runs the board and the physics.
pub const BOARD_THREAD: &str = "emulator-board";

/// Runs `emulate-board` until `quit` or the end of stdin: the board and the physics on their own
/// named thread ([`BOARD_THREAD`]), stdin's lines on another (`emulator-stdin`); this one waits
/// for the board's to end.
pub fn run(args: &EmulateBoardArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let mut emulator = Emulator::new(&robot, args)?;
    let commands = stdin_lines()?;
    let board = std::thread::Builder::new()
        .name(BOARD_THREAD.into())
        .spawn(move || {
            let mut out = std::io::stdout().lock();
            let result = (|| {
                writeln!(out, "{}", emulator.link.path().display())?;
                out.flush()?;
                emulator.run(&commands, &mut out)
            })();
            emulator.link.remove();
            result.map(|()| emulator.summary())
        })
        .context("starting the board's thread")?;
    let summary = board
        .join()
        .map_err(|_| anyhow::anyhow!("the board's thread panicked"))??;
    eprintln!("delta-server emulate-board: {summary}");
    Ok(ExitCode::SUCCESS)
}

/// The board on its port.
struct Emulator {
    rig: Rig,
    tx: BoardTx,
    pc: PcTx,
    link: Link,
    pty: Option<Pty>,
    /// Until when the board's bytes are lost (`stall`), simulated s.
    stall_until: f64,
    started: Instant,
    /// Wall time given up on (behind by more than [`MAX_CATCH_UP`]), s.
    slipped: f64,
    worst_lag: f64,
    from_pty: Vec<u8>,
    to_board: Vec<u8>,
    to_pc: Vec<u8>,
}

/// What a command line asks of the loop.
enum Reply {
    /// Answer this and go on.
    Line(String),
    /// Answer this and stop.
    Quit(String),
}

impl Emulator {
    fn new(robot: &RobotDescription, args: &EmulateBoardArgs) -> anyhow::Result<Self> {
        if let Some(path) = &args.link
            && let Ok(meta) = std::fs::symlink_metadata(path)
            && !meta.file_type().is_symlink()
        {
            anyhow::bail!(
                "--link {}: something that is not a symlink is there; refusing to replace it",
                path.display()
            );
        }
        let version = args.protocol_version;
        let board = Board::with_version(Identity::EMULATOR, version);
        let mut rig = Rig::new(robot, board);
        let mut tx = BoardTx::new(args.baud, version, robot.simulation.seed ^ 0xC0FF_EE00);
        rig.boot(&mut tx);
        let link = Link::new(args.link.clone(), "delta-board").context("making the link path")?;
        let pty = Pty::open().context("opening a pseudo-terminal")?;
        link.point(pty.slave_path())
            .with_context(|| format!("linking {}", link.path().display()))?;
        Ok(Self {
            rig,
            tx,
            pc: PcTx::new(args.baud),
            link,
            pty: Some(pty),
            stall_until: 0.0,
            started: Instant::now(),
            slipped: 0.0,
            worst_lag: 0.0,
            from_pty: Vec::with_capacity(wire::RX_LINE),
            to_board: Vec::with_capacity(wire::RX_LINE),
            to_pc: Vec::with_capacity(wire::TX_RING),
        })
    }

    fn run(&mut self, commands: &Receiver<String>, out: &mut impl Write) -> anyhow::Result<()> {
        self.started = Instant::now();
        loop {
            self.turn()?;
            loop {
                let line = match commands.try_recv() {
                    Ok(line) => line,
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => return Ok(()), // stdin closed
                };
                let reply = self.command(&line)?;
                let (Reply::Line(text) | Reply::Quit(text)) = &reply;
                writeln!(out, "{text}")?;
                out.flush()?;
                if matches!(reply, Reply::Quit(_)) {
                    return Ok(());
                }
            }
            self.pace();
        }
    }

    /// One millisecond of simulated time: the substeps with the line's traffic, then the tick.
    fn turn(&mut self) -> anyhow::Result<()> {
        let dt = self.rig.substep_length();
        loop {
            // A stalled board goes silent (its bytes are lost) but still hears the PC, as
            // `delta-hil`'s `stall`: heartbeats keep its watchdog fed.
            let stalled = self.rig.time() < self.stall_until;
            if let Some(pty) = self.pty.as_mut() {
                self.from_pty.clear();
                pty.read_into(&mut self.from_pty, self.pc.room())
                    .context("reading the pty")?;
                self.pc.push(&self.from_pty);
            }
            self.to_board.clear();
            self.pc.deliver(dt, &mut self.to_board);
            if !self.to_board.is_empty() {
                self.rig.receive(&self.to_board, &mut self.tx);
            }
            let tick_due = self.rig.substep();
            self.to_pc.clear();
            self.tx.drain(dt, &mut self.to_pc);
            // Unplugged or stalled, the board's bytes go nowhere.
            if let Some(pty) = self.pty.as_mut()
                && !stalled
                && !self.to_pc.is_empty()
            {
                pty.write(&self.to_pc).context("writing the pty")?;
            }
            if tick_due {
                self.rig.tick(&mut self.tx);
                return Ok(());
            }
        }
    }

    /// Keeps simulated time with the wall clock (see the module's documentation).
    fn pace(&mut self) {
        let sim = self.rig.time();
        let wall = self.started.elapsed().as_secs_f64() - self.slipped;
        if sim > wall {
            std::thread::sleep(Duration::from_secs_f64(sim - wall));
        } else {
            self.worst_lag = self.worst_lag.max(wall - sim);
            if wall - sim > MAX_CATCH_UP {
                self.slipped += wall - sim - MAX_CATCH_UP;
            }
        }
    }

    fn command(&mut self, line: &str) -> anyhow::Result<Reply> {
        let now = self.rig.time();
        let command = match Command::parse(line) {
            Ok(c) => c,
            Err(why) => return Ok(Reply::Line(format!("error: {why}"))),
        };
        let reply = match command {
            Command::Quit => return Ok(Reply::Quit(bench::ok(line))),
            Command::Unplug => match self.pty.take() {
                Some(_) => {
                    self.pc.clear();
                    bench::ok(line)
                }
                None => "error: already unplugged".into(),
            },
            Command::Replug => {
                if self.pty.is_some() {
                    "error: not unplugged".into()
                } else {
                    let pty = Pty::open().context("opening a pseudo-terminal")?;
                    self.link
                        .point(pty.slave_path())
                        .context("re-pointing the link")?;
                    self.pty = Some(pty);
                    bench::ok(line)
                }
            }
            Command::Stall(ms) => {
                self.stall_until = now + f64::from(ms) / 1000.0;
                bench::ok(line)
            }
            Command::Corrupt(share) => {
                self.tx.corrupt(share);
                bench::ok(line)
            }
            Command::Push(force) => {
                self.rig.push(force);
                bench::ok(line)
            }
            Command::Pwm => bench::pwm_line(now, self.rig.pwm(), self.rig.pwm_since()),
            Command::State => bench::state_line(now, self.tx.last_telemetry()),
            Command::Plant => {
                let plant = self.rig.plant();
                bench::plant_line(now, plant.theta(), plant.current())
            }
            Command::Isr => "error: isr reports the simulated ATmega2560's tick timing; the \
                             emulator runs no chip (delta-hil does)"
                .into(),
        };
        Ok(Reply::Line(reply))
    }

    fn summary(&self) -> String {
        let wall = self.started.elapsed().as_secs_f64();
        format!(
            "summary sim_s={:.3} wall_s={wall:.3} worst_lag_s={:.3} slipped_s={:.3} \
             tx_ring_dropped={} pty_dropped={} corrupted={}",
            self.rig.time(),
            self.worst_lag,
            self.slipped,
            self.tx.dropped,
            self.pty.as_ref().map_or(0, Pty::dropped),
            self.tx.corrupted(),
        )
    }
}

/// Lines of stdin, read on their own thread into a bounded channel; the channel closes at the end
/// of stdin.
fn stdin_lines() -> anyhow::Result<Receiver<String>> {
    let (tx, rx) = sync_channel(COMMAND_QUEUE);
    std::thread::Builder::new()
        .name("emulator-stdin".into())
        .spawn(move || {
            for line in std::io::stdin().lock().lines() {
                match line {
                    Ok(line) if line.trim().is_empty() => {}
                    // Full: wait for the simulation to take the lines before it.
                    Ok(line) => {
                        if tx.send(line).is_err() {
                            return;
                        }
                    }
                    Err(_) => return,
                }
            }
        })
        .context("starting the stdin thread")?;
    Ok(rx)
}
