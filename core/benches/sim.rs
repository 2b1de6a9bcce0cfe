//! How much faster than real time the simulator runs: one simulated second of the 1 kHz control
//! loop (supervisor, joint PID, static model, sensors) over 10 kHz physics, repeated, on one core.
//!
//! `cargo bench -p delta-core --bench sim` (or `cargo xtask bench`) prints a table; the goal is at
//! least 300× real time, 1000× hoped for.

use std::hint::black_box;
use std::time::{Duration, Instant};

use delta_core::robot::RobotDescription;
use delta_core::scenarios::Rig;
use delta_core::sim::Plant;
use delta_core::supervisor::Command;
use nalgebra::Vector3;

const RUNS: usize = 30;

fn time<F: FnMut()>(mut f: F) -> Vec<Duration> {
    f(); // warm up caches and branch predictors
    let mut times: Vec<Duration> = (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed()
        })
        .collect();
    times.sort();
    times
}

fn row(name: &str, simulated: f64, times: &[Duration]) {
    let median = times[times.len() / 2].as_secs_f64();
    let best = times[0].as_secs_f64();
    println!(
        "| {name:<44} | {:>9.3} ms | {:>9.3} ms | {:>8.0}× | {:>8.0}× |",
        median * 1e3,
        best * 1e3,
        simulated / median,
        simulated / best
    );
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: measure only when asked.
    if !std::env::args().any(|a| a == "--bench") {
        println!("benchmark: run it with `cargo bench` (or `cargo xtask bench`)");
        return;
    }
    let robot = RobotDescription::vca_delta();
    println!(
        "| {:<44} | {:>12} | {:>12} | {:>9} | {:>9} |",
        "one simulated second of", "median", "best", "RT median", "RT best"
    );
    println!(
        "|{:-<46}|{:-<14}|{:-<14}|{:-<11}|{:-<11}|",
        "", "", "", "", ""
    );

    // The whole loop, holding a moving target (a 4 mm circle, as in the paper's Fig. 8).
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    rig.run(1.0);
    let home = rig.supervisor.home();
    let mut t = 0.0f64;
    let times = time(|| {
        for _ in 0..50 {
            t += 0.02;
            let a = std::f64::consts::TAU * t / 4.0;
            let target = home + 0.004 * Vector3::new(a.cos(), a.sin(), 0.0);
            rig.apply(Command::Target(target)).expect("on the circle");
            rig.run(0.02);
        }
        black_box(&rig.state);
    });
    row("1 kHz loop + 10 kHz physics + sensors", 1.0, &times);

    // The physics alone: 10 000 substeps under a fixed PWM.
    let mut plant = Plant::new(&robot);
    plant.set_pwm([140, 120, 100]);
    let times = time(|| {
        for _ in 0..10_000 {
            plant.step(1e-4);
        }
        black_box(plant.theta());
    });
    row("10 kHz physics only", 1.0, &times);
}
