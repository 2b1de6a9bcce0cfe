//! How much faster than real time the simulator runs: one simulated second of the 1 kHz control
//! loop (supervisor, joint PID, static model, sensors, snapshot) on the 4 mm circle, the load
//! `delta-server bench-sim` times, repeated, on one core; then the physics alone.
//!
//! `cargo bench -p delta-core --bench sim` (or `cargo xtask bench`) prints a table; the goal
//! (issue 12) is at least 1000× real time for the whole loop.

use std::hint::black_box;
use std::time::{Duration, Instant};

use delta_core::robot::RobotDescription;
use delta_core::scenarios::throughput::CircleLoop;
use delta_core::sim::Plant;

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

    // The whole loop on the circle, as `delta-server bench-sim` runs it.
    let mut load = CircleLoop::new(&robot).expect("circle");
    let times = time(|| {
        load.run(1.0);
        black_box(&load.rig().state);
    });
    row(
        &format!(
            "1 kHz loop + physics ({:.0} Hz) + sensors",
            load.physics_rate()
        ),
        1.0,
        &times,
    );
    println!(
        "@figure\tsimulator real-time factor (1 kHz loop + physics + sensors, one core)\t{:.0}× real time (median)\t≥ 1000× (issue 12)",
        1.0 / times[times.len() / 2].as_secs_f64()
    );

    // The physics alone under a fixed PWM, a control period at a time (the steps it picks), and
    // in the fixed 10 kHz steps it took before issue 12.
    let mut plant = Plant::new(&robot);
    plant.set_pwm([140, 120, 100]);
    let times = time(|| {
        for _ in 0..1000 {
            plant.advance(1e-3);
        }
        black_box(plant.theta());
    });
    row("physics only, advance(1 ms) × 1000", 1.0, &times);
    let times = time(|| {
        for _ in 0..10_000 {
            plant.step(1e-4);
        }
        black_box(plant.theta());
    });
    row("physics only, 10 kHz steps", 1.0, &times);
}
