//! Starting a trajectory: the check of its whole path against the workspace (inverse kinematics
//! every 0.25 mm) and what is left of it in the control loop once the server has planned the path
//! off the loop (the approach from the setpoint). The worst path the API takes: a thousand
//! waypoints swinging across the reachable width through home.
//!
//! `cargo bench -p delta-core --bench trajectory` (or `cargo xtask bench`) prints a table and the
//! `@figure` lines `cargo xtask bench` collects into `target/bench.md`.

use std::time::{Duration, Instant};

use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;
use delta_core::supervisor::{Command, Supervisor, TrajectoryRequest};
use nalgebra::Vector3;

const RUNS: usize = 7;

/// The median of `RUNS` timings of `f`, each on a fresh supervisor.
fn median(supervisor: &Supervisor, mut f: impl FnMut(&mut Supervisor, &mut SimDriver)) -> Duration {
    let robot = RobotDescription::vca_delta();
    let mut times: Vec<Duration> = (0..RUNS)
        .map(|_| {
            let (mut s, mut d) = (supervisor.clone(), SimDriver::new(&robot));
            let start = Instant::now();
            f(&mut s, &mut d);
            start.elapsed()
        })
        .collect();
    times.sort();
    times[RUNS / 2]
}

fn main() {
    let robot = RobotDescription::vca_delta();
    let supervisor = Supervisor::new(&robot).expect("supervisor");
    let home = supervisor.home();
    let kinematics = supervisor.kinematics();
    let reachable = |d: f64| {
        kinematics.inverse(&(home + Vector3::x() * d)).is_ok()
            && kinematics.inverse(&(home - Vector3::x() * d)).is_ok()
    };
    let reach = (1..400)
        .map(|k| f64::from(k) * 0.1e-3)
        .take_while(|&d| reachable(d))
        .last()
        .expect("some reach around home");
    let points: Vec<[f64; 3]> = (0..1000)
        .map(|k| {
            let x = if k % 2 == 0 { reach } else { -reach };
            [home.x + x, home.y, home.z]
        })
        .collect();
    let request = TrajectoryRequest::Waypoints {
        points,
        speed: None,
    };
    let plan = supervisor
        .planner()
        .plan(&request)
        .expect("a reachable path");

    let in_loop_before = median(&supervisor, |s, d| {
        s.apply(Command::Trajectory(request.clone()), d)
            .expect("started");
    });
    let planning = median(&supervisor, |s, _| {
        s.planner().plan(&request).expect("planned");
    });
    let in_loop_now = median(&supervisor, |s, d| {
        s.apply(Command::PlannedTrajectory(plan.clone()), d)
            .expect("started");
    });

    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let us = |d: Duration| d.as_secs_f64() * 1e6;
    println!(
        "1000 waypoints across ±{:.1} mm, median of {RUNS}:",
        reach * 1e3
    );
    println!("| step | time |");
    println!("|---|---|");
    println!(
        "| whole check in the loop (as before) | {:.2} ms |",
        ms(in_loop_before)
    );
    println!("| plan, off the loop | {:.2} ms |", ms(planning));
    println!(
        "| start in the loop (approach only) | {:.1} µs |",
        us(in_loop_now)
    );
    println!(
        "@figure\ttrajectory start in the loop, 1000 waypoints\t{:.1} µs (its path planned off the loop in {:.1} ms)\t< 100 µs of the 1 ms cycle (ours)",
        us(in_loop_now),
        ms(planning)
    );
}
