//! Kinematics per call: the closed-form forward kinematics (three spheres), the inverse (per leg)
//! and the Jacobian, beside a numeric forward kinematics on nalgebra (Newton's method on the three
//! leg-length constraints, started from home) as the baseline a generic solver would give.
//!
//! `cargo bench -p delta-core --bench kinematics` (or `cargo xtask bench`) prints a table and the
//! `@figure` lines `cargo xtask bench` collects into `target/bench.md`.

use std::hint::black_box;
use std::time::Instant;

use delta_core::kinematics::DeltaKinematics;
use delta_core::robot::RobotDescription;
use nalgebra::{Matrix3, Vector3};

/// Joint-angle samples across the stroke, and passes over them.
const SAMPLES: usize = 1000;
const PASSES: usize = 200;

/// Newton's method on g_i(p) = |T_i(p) − M_i|² − l2² = 0 (the lower link's length), with the
/// constraints' exact Jacobian (rows 2 (T_i − M_i)ᵀ): the numeric forward kinematics.
fn newton_forward(kin: &DeltaKinematics, theta: &[f64; 3], start: Vector3<f64>) -> Vector3<f64> {
    let g = kin.geometry();
    let elbows: [Vector3<f64>; 3] = std::array::from_fn(|i| kin.legs()[i].elbow(g.l1, theta[i]));
    let mut p = start;
    for _ in 0..30 {
        let link = |i: usize| kin.platform_joint(i, &p) - elbows[i];
        let (a, b, c) = (link(0), link(1), link(2));
        let residual = Vector3::new(
            a.norm_squared() - g.l2 * g.l2,
            b.norm_squared() - g.l2 * g.l2,
            c.norm_squared() - g.l2 * g.l2,
        );
        let jacobian = Matrix3::from_rows(&[
            2.0 * a.transpose(),
            2.0 * b.transpose(),
            2.0 * c.transpose(),
        ]);
        let Some(step) = jacobian.lu().solve(&residual) else {
            break;
        };
        p -= step;
        if step.norm() < 1e-12 {
            break;
        }
    }
    p
}

/// ns per call: the median of [`PASSES`] passes over the samples.
fn per_call(mut pass: impl FnMut() -> f64) -> f64 {
    pass();
    let mut times: Vec<f64> = (0..PASSES)
        .map(|_| {
            let start = Instant::now();
            black_box(pass());
            start.elapsed().as_secs_f64() * 1e9 / SAMPLES as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: measure only when asked.
    if !std::env::args().any(|a| a == "--bench") {
        println!("benchmark: run it with `cargo bench` (or `cargo xtask bench`)");
        return;
    }
    let robot = RobotDescription::vca_delta();
    let kin = DeltaKinematics::new(&robot.geometry);
    let [low, high] = robot.geometry.joint_range;
    // A fixed low-discrepancy spread over the stroke (no randomness: the same samples every run).
    let thetas: Vec<[f64; 3]> = (0..SAMPLES)
        .map(|k| {
            let f = |a: f64| (k as f64 * a).fract();
            [f(0.618_034), f(0.754_878), f(0.569_840)].map(|u| low + 0.05 + u * (high - low - 0.1))
        })
        .collect();
    let poses: Vec<_> = thetas
        .iter()
        .map(|t| kin.forward(t).expect("inside the stroke"))
        .collect();
    let home = kin.home().expect("home").p;
    let worst = thetas
        .iter()
        .zip(&poses)
        .map(|(t, pose)| (newton_forward(&kin, t, home) - pose.p).norm())
        .fold(0.0, f64::max);

    let fk = per_call(|| {
        thetas
            .iter()
            .map(|t| kin.forward(t).map_or(0.0, |p| p.p.z))
            .sum()
    });
    let ik = per_call(|| {
        poses
            .iter()
            .map(|p| kin.inverse(&p.p).map_or(0.0, |q| q.theta()[0]))
            .sum()
    });
    let jac = per_call(|| {
        poses
            .iter()
            .map(|p| kin.jacobian(p).map_or(0.0, |j| j[(0, 0)]))
            .sum()
    });
    let newton = per_call(|| thetas.iter().map(|t| newton_forward(&kin, t, home).z).sum());

    println!("{SAMPLES} poses across the stroke, median of {PASSES} passes (ns per call):");
    println!("| call | ns | notes |");
    println!("|---|---|---|");
    println!("| forward (closed form) | {fk:.0} | |");
    println!("| inverse | {ik:.0} | |");
    println!("| Jacobian | {jac:.0} | |");
    println!(
        "| forward, Newton on nalgebra (baseline) | {newton:.0} | {:.1}× the closed form; agrees within {:.1e} m |",
        newton / fk,
        worst
    );
    println!(
        "@figure\tforward kinematics, per call\t{fk:.0} ns ({:.1}× faster than Newton FK on nalgebra, {newton:.0} ns)\tfaster than the numeric baseline (issue 14)",
        newton / fk
    );
    println!(
        "@figure\tinverse kinematics, per call\t{ik:.0} ns\t< 1 µs (ours: a small share of the 1 ms cycle)"
    );
    println!("@figure\tJacobian, per call\t{jac:.0} ns\t< 1 µs (ours)");
}
