//! `delta-server bench-sim`: how much faster than real time the closed loop runs with nothing else
//! in the way: the supervisor, its controllers and the simulated robot at 1 kHz on the VCA paper's
//! 4 mm circle ([`delta_core::scenarios::throughput`]), timed on this thread with no server, no
//! sleeping and no output until the end. One JSON line, for people and scripts alike.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use delta_core::scenarios::throughput::{CONTROL_RATE, CircleLoop};
use delta_server::cli::BenchSimArgs;
use serde_json::json;

pub fn run(args: &BenchSimArgs) -> anyhow::Result<ExitCode> {
    let robot = delta_assets::resolve(&args.robot.robot)?;
    let mut load = CircleLoop::new(&robot).context("cannot start the circle")?;
    let start = Instant::now();
    load.run(args.seconds);
    let wall = start.elapsed().as_secs_f64();
    let sim = load.simulated();
    let line = json!({
        "robot": robot.name,
        "sim_s": sim,
        "wall_s": wall,
        "real_time_factor": sim / wall.max(f64::MIN_POSITIVE),
        "physics_hz": load.physics_rate(),
        "control_hz": CONTROL_RATE,
    });
    println!("{line}");
    Ok(ExitCode::SUCCESS)
}
