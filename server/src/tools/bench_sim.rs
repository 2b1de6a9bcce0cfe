//! `delta-server bench-sim`: how much faster than real time the closed loop runs with nothing else
//! in the way: the supervisor, its controllers and the simulated robot at 1 kHz on the VCA paper's
//! 4 mm circle ([`delta_core::scenarios::throughput`]), timed on this thread with no server, no
//! sleeping and no output until the end. One JSON line, for people and scripts alike.
//!
//! `real_time_factor` is simulated over wall-clock seconds, what a user waits for. On a shared
//! machine the thread may not have had a whole core: `cpu_s` is the thread's own CPU time over the
//! same run, so `sim_s / cpu_s` is the factor a core to itself would give.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use delta_core::scenarios::throughput::{CONTROL_RATE, CircleLoop};
use delta_server::cli::BenchSimArgs;
use nix::time::{ClockId, clock_gettime};
use serde::Serialize;

/// The line printed, in this order.
#[derive(Debug, Serialize)]
struct Figures {
    robot: String,
    sim_s: f64,
    wall_s: f64,
    real_time_factor: f64,
    physics_hz: f64,
    control_hz: f64,
    cpu_s: f64,
}

/// This thread's CPU time, s.
fn thread_cpu() -> anyhow::Result<f64> {
    let t = clock_gettime(ClockId::CLOCK_THREAD_CPUTIME_ID).context("no thread CPU clock")?;
    Ok(t.tv_sec() as f64 + t.tv_nsec() as f64 * 1e-9)
}

pub fn run(args: &BenchSimArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let mut load = CircleLoop::new(&robot).context("cannot start the circle")?;
    let cpu_start = thread_cpu()?;
    let start = Instant::now();
    load.run(args.seconds);
    let wall = start.elapsed().as_secs_f64();
    let cpu = thread_cpu()? - cpu_start;
    let sim = load.simulated();
    let figures = Figures {
        robot: robot.name.clone(),
        sim_s: sim,
        wall_s: wall,
        real_time_factor: sim / wall.max(f64::MIN_POSITIVE),
        physics_hz: load.physics_rate(),
        control_hz: CONTROL_RATE,
        cpu_s: cpu,
    };
    println!("{}", serde_json::to_string(&figures)?);
    Ok(ExitCode::SUCCESS)
}
