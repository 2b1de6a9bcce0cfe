//! The harness as a board on a port: the [`Rig`] in lockstep, UART0 bridged to the harness's own
//! pty behind a stable symlink, stdin commands ([`delta_core::board::bench`], shared with `emulate-board`), paced to the wall clock
//! (or not: `--unpaced` runs as fast as it can).
//!
//! Time is the chip's: one simulated millisecond (ten substeps) per turn of the loop; commands are
//! read and answered between turns, the pty is read before every substep, and the board's bytes
//! are written to the pty frame by frame as the splitter completes them. Paced, a turn never
//! finishes ahead of the wall clock, and the simulation never runs much faster than it either:
//! when the harness falls behind (a busy machine), it catches up at most [`MAX_CATCH_UP`] and lets
//! the rest of the lag go (`slipped_s` in the summary). Catching up a long lag at full speed would
//! squeeze simulated time under a client that sends at wall-clock rate: 50 ms of the firmware's
//! watchdog could pass between two of its frames.

use std::collections::VecDeque;
use std::io::{BufRead, Write};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context;
use delta_core::link::tamper::{Corrupter, Splitter};
use delta_core::link::{Decoder, Message, Telemetry};
use delta_core::robot::RobotDescription;
use delta_pty::{Link, Pty};

use crate::board_map;
use crate::rig::Rig;
use delta_core::board::bench::{self, Command};

/// How the harness runs.
#[derive(Debug, Clone)]
pub struct Options {
    /// The firmware.
    pub elf: PathBuf,
    /// The robot.
    pub robot: RobotDescription,
    /// Where the symlink goes (None: a fresh temporary path).
    pub link: Option<PathBuf>,
    /// Keep to the wall clock.
    pub paced: bool,
    /// Stop after this much simulated time, s.
    pub seconds: Option<f64>,
}

/// Substeps per turn of the loop: 1 ms.
const TURN_SUBSTEPS: u32 = 10;
/// The most simulated time a paced harness runs ahead of a slipped clock to catch up, s.
pub const MAX_CATCH_UP: f64 = 0.005;

/// Runs the harness: prints the link path as the first line of `out`, then answers commands, until
/// `quit`, the end of stdin, or `seconds`. Returns the summary line.
pub fn run(options: Options, out: &mut dyn Write) -> anyhow::Result<String> {
    let mut rig = Rig::new(&options.elf, &options.robot)
        .with_context(|| format!("loading {}", options.elf.display()))?;
    let link = Link::new(options.link.clone(), "delta-hil").context("making the link path")?;
    let mut pty = Some(Pty::open().context("opening a pty")?);
    if let Some(p) = &pty {
        link.point(p.slave_path())
            .with_context(|| format!("linking {}", link.path().display()))?;
    }
    writeln!(out, "{}", link.path().display())?;
    out.flush()?;

    let commands = stdin_lines();
    let mut splitter = Splitter::default();
    // The board's own frames, read as they leave it (before any corruption): its last telemetry
    // answers `state`.
    let mut watch = Decoder::new();
    let mut last_telemetry: Option<Telemetry> = None;
    let mut corrupter = Corrupter::new(options.robot.simulation.seed ^ 0xC0FF_EE00);
    let mut stall_until = 0.0;
    let mut from_pc: VecDeque<u8> = VecDeque::new();
    let mut read_buf = Vec::new();
    let mut board_bytes = Vec::new();
    let started = Instant::now();
    let mut worst_lag = 0.0f64;
    // Wall time the simulation has given up on (paced, behind by more than MAX_CATCH_UP), s.
    let mut slipped = 0.0f64;

    let result = (|| -> anyhow::Result<()> {
        loop {
            for _ in 0..TURN_SUBSTEPS {
                if let Some(p) = pty.as_mut() {
                    read_buf.clear();
                    p.read_into(&mut read_buf, usize::MAX)
                        .context("reading the pty")?;
                    from_pc.extend(&read_buf);
                }
                while let Some(&b) = from_pc.front() {
                    if !rig.avr().uart_push(b) {
                        break;
                    }
                    from_pc.pop_front();
                }
                rig.step()?;
                board_bytes.clear();
                rig.avr().uart_take(&mut board_bytes);
                for frame in watch.feed(&board_bytes) {
                    if let Ok(f) = frame
                        && let Message::Telemetry(t) = f.message
                    {
                        last_telemetry = Some(t);
                    }
                }
                match pty.as_mut() {
                    Some(p) if rig.time() >= stall_until => {
                        let mut failed = None;
                        splitter.feed(&board_bytes, |frame| {
                            corrupter.apply(frame);
                            if let Err(e) = p.write(frame) {
                                failed = Some(e);
                            }
                        });
                        if let Some(e) = failed {
                            return Err(e).context("writing the pty");
                        }
                    }
                    // Unplugged or stalled: the board's bytes go nowhere.
                    _ => splitter.clear(),
                }
            }

            while let Ok(line) = commands.try_recv() {
                let Some(line) = line else {
                    return Ok(()); // stdin closed
                };
                let reply = match Command::parse(&line) {
                    Err(why) => format!("error: {why}"),
                    Ok(Command::Quit) => {
                        writeln!(out, "{}", bench::ok(&line))?;
                        out.flush()?;
                        return Ok(());
                    }
                    Ok(Command::Unplug) => match pty.take() {
                        Some(_) => {
                            from_pc.clear();
                            bench::ok(&line)
                        }
                        None => "error: already unplugged".into(),
                    },
                    Ok(Command::Replug) => {
                        if pty.is_some() {
                            "error: not unplugged".into()
                        } else {
                            let p = Pty::open().context("opening a pty")?;
                            link.point(p.slave_path()).context("re-pointing the link")?;
                            pty = Some(p);
                            bench::ok(&line)
                        }
                    }
                    Ok(Command::Stall(ms)) => {
                        stall_until = rig.time() + f64::from(ms) / 1000.0;
                        bench::ok(&line)
                    }
                    Ok(Command::Corrupt(share)) => {
                        corrupter.set_share(share);
                        bench::ok(&line)
                    }
                    Ok(Command::Push(force)) => {
                        rig.push(force);
                        bench::ok(&line)
                    }
                    Ok(Command::Pwm) => bench::pwm_line(rig.time(), rig.pwm(), rig.pwm_since()),
                    Ok(Command::State) => bench::state_line(rig.time(), last_telemetry.as_ref()),
                    Ok(Command::Plant) => plant_line(&rig),
                    Ok(Command::Isr) => {
                        let s = rig
                            .avr_ref()
                            .isr_stats(board_map::vector::TICK)
                            .unwrap_or_default();
                        format!("isr {} {} {}", s.count, s.max_own, s.max_response)
                    }
                };
                writeln!(out, "{reply}")?;
                out.flush()?;
            }

            let sim = rig.time();
            if options.seconds.is_some_and(|s| sim >= s) {
                return Ok(());
            }
            if options.paced {
                let wall = started.elapsed().as_secs_f64() - slipped;
                if sim > wall {
                    std::thread::sleep(Duration::from_secs_f64(sim - wall));
                } else {
                    worst_lag = worst_lag.max(wall - sim);
                    if wall - sim > MAX_CATCH_UP {
                        slipped += wall - sim - MAX_CATCH_UP;
                    }
                }
            }
        }
    })();
    link.remove();
    result?;

    let wall = started.elapsed().as_secs_f64();
    let tick = rig
        .avr_ref()
        .isr_stats(board_map::vector::TICK)
        .unwrap_or_default();
    let enc = rig.encoder_timing();
    let cli = rig.avr_ref().max_main_cli();
    Ok(format!(
        "summary sim_s={:.3} wall_s={:.3} speed={:.2} worst_lag_s={:.3} slipped_s={:.3} \
         tick_runs={} tick_max_own={} tick_max_response={} stack_peak={} pty_dropped={} \
         corrupted={} enc_min_edge_gap={} enc_max_latency={} enc_max_response={} \
         enc_max_substep_counts={} main_cli_max={} main_cli_pc={:#x}",
        rig.time(),
        wall,
        rig.time() / wall.max(1e-9),
        worst_lag,
        slipped,
        tick.count,
        tick.max_own,
        tick.max_response,
        rig.avr_ref().stack_peak(),
        pty.as_ref().map_or(0, Pty::dropped),
        corrupter.corrupted(),
        enc.min_edge_gap.map_or("none".into(), |g| g.to_string()),
        enc.max_latency,
        enc.max_response,
        enc.max_substep_counts,
        cli.0,
        cli.1,
    ))
}

fn plant_line(rig: &Rig) -> String {
    let p = rig.plant();
    bench::plant_line(rig.time(), p.theta(), p.current())
}

/// Lines of stdin, read on their own thread; `None` once stdin ends. The queue holds 64 lines: a
/// client that types faster than the harness answers (one turn, 1 ms) waits at its pipe.
fn stdin_lines() -> mpsc::Receiver<Option<String>> {
    let (tx, rx) = mpsc::sync_channel(64);
    std::thread::Builder::new()
        .name("delta-hil-stdin".into())
        .spawn(move || {
            for line in std::io::stdin().lock().lines() {
                match line {
                    Ok(line) if line.trim().is_empty() => continue,
                    Ok(line) => {
                        if tx.send(Some(line)).is_err() {
                            return;
                        }
                    }
                    Err(_) => break,
                }
            }
            let _ = tx.send(None);
        })
        .ok();
    rx
}
