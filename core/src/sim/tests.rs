//! The plant on its own: at rest, free motion, sensors through the driver.

use super::*;
use crate::robot::Mounting;

#[test]
fn at_power_on_it_rests_on_its_lower_stops() {
    let robot = RobotDescription::vca_delta();
    let mut sim = SimDriver::new(&robot);
    let mut m = sim.read(1e-3).expect("read");
    for _ in 0..500 {
        m = sim.read(1e-3).expect("read");
    }
    assert_eq!(m.encoder_counts, [0; 3], "resting where it powered on");
    let sinks = sim
        .plant()
        .theta()
        .map(|t| robot.geometry.joint_range[0] - t);
    let per_count = std::f64::consts::TAU / 8000.0;
    assert!(
        sinks.iter().all(|s| *s >= 0.0 && *s < 0.25 * per_count),
        "stop penetration {sinks:?}"
    );
    assert!(
        m.current.iter().all(|i| i.abs() < 0.1),
        "coils off, {:?}",
        m.current
    );
}

#[test]
fn measurements_are_whole_counts() {
    let robot = RobotDescription::vca_delta();
    let mut sim = SimDriver::new(&robot);
    sim.write(&ActuatorCommand { pwm: [120, 90, 60] })
        .expect("write");
    let per_count = std::f64::consts::TAU / 8000.0;
    for _ in 0..300 {
        let m = sim.read(1e-3).expect("read");
        for i in 0..3 {
            let counts = (m.theta[i] - robot.geometry.joint_range[0]) / per_count;
            assert!(
                (counts - f64::from(m.encoder_counts[i])).abs() < 1e-6,
                "{counts}"
            );
        }
        assert!(m.current_counts.iter().all(|&c| c < 1024));
    }
    let m = sim.read(1e-3).expect("read");
    assert!(
        m.encoder_counts[0] > m.encoder_counts[2],
        "more PWM lifts further"
    );
}

/// A hanging robot (base above) whose springs and weight balance inside the stroke, with every loss
/// removed: a free, conservative oscillation.
fn lossless() -> Plant {
    let mut robot = RobotDescription::vca_delta();
    robot.geometry.mounting = Mounting::BaseAbove;
    robot.actuator.viscous_friction = 0.0;
    robot.actuator.coulomb_friction = 0.0;
    robot.actuator.end_stop_damping = 0.0;
    robot.force_sensor.damping = 0.0;
    let mut plant = Plant::at_rest(
        &robot,
        [
            1.6f64.to_radians(),
            2.4f64.to_radians(),
            1.0f64.to_radians(),
        ],
    );
    plant.set_coils_open(true);
    plant
}

#[test]
fn free_motion_keeps_its_energy() {
    let mut plant = lossless();
    plant.set_omega([0.05, -0.04, 0.03]);
    let start = plant.energy().total();
    let (mut worst, mut kinetic_max) = (0.0f64, 0.0f64);
    let [lo, hi] = plant.robot().geometry.joint_range;
    for _ in 0..100_000 {
        plant.step(1e-4);
        let e = plant.energy();
        worst = worst.max((e.total() - start).abs());
        kinetic_max = kinetic_max.max(e.kinetic);
        assert!(
            plant.theta().iter().all(|t| (lo..=hi).contains(t)),
            "stayed off the stops"
        );
    }
    assert!((plant.time() - 10.0).abs() < 1e-9);
    // The energy's zero is arbitrary (gravity from the base plane); measure the drift against the
    // energy that actually moves: the largest kinetic energy of the motion.
    assert!(kinetic_max > 1e-5, "it moved: {kinetic_max} J");
    assert!(
        worst < 1e-3 * kinetic_max,
        "drift {worst:e} J of {kinetic_max:e} J"
    );
}

#[test]
fn free_motion_keeps_its_energy_in_the_steps_the_driver_takes() {
    // The same motion in control periods, as the driver advances it: 1 ms steps away from the
    // stops (physics_rate 1 kHz), the tolerance unchanged.
    let mut plant = lossless();
    assert_eq!(plant.robot().simulation.physics_rate, 1000.0);
    plant.set_omega([0.05, -0.04, 0.03]);
    let start = plant.energy().total();
    let (mut worst, mut kinetic_max) = (0.0f64, 0.0f64);
    for _ in 0..10_000 {
        plant.advance(1e-3);
        let e = plant.energy();
        worst = worst.max((e.total() - start).abs());
        kinetic_max = kinetic_max.max(e.kinetic);
    }
    assert!((plant.time() - 10.0).abs() < 1e-9);
    assert_eq!(plant.steps(), 10_000, "one step a period, off the stops");
    assert!(kinetic_max > 1e-5, "it moved: {kinetic_max} J");
    assert!(
        worst < 1e-3 * kinetic_max,
        "drift {worst:e} J of {kinetic_max:e} J"
    );
}

#[test]
fn a_pwm_step_at_the_loops_rate_follows_a_fine_reference() {
    // From rest at mid-stroke, a PWM step and 40 ms of response: the 1 kHz steps (coil integrated
    // exactly within each) against 100 kHz steps, in angle and in current, every millisecond.
    let run = |rate: f64| {
        let mut robot = RobotDescription::vca_delta();
        robot.simulation.physics_rate = rate;
        let mid = robot.geometry.mid_stroke();
        let mut plant = Plant::at_rest(&robot, [mid; 3]);
        plant.set_pwm([90, 60, 30]);
        (0..40)
            .map(|_| {
                plant.advance(1e-3);
                (plant.theta(), plant.current(), plant.sensed_current())
            })
            .collect::<Vec<_>>()
    };
    let fine = run(100_000.0);
    let travel = (fine[39].0[0] - fine[0].0[0]).abs();
    assert!(travel > 1e-3, "it moved: {travel} rad");
    let worst = |coarse: &[([f64; 3], [f64; 3], [f64; 3])]| {
        let (mut angle, mut current, mut sensed) = (0.0f64, 0.0f64, 0.0f64);
        for (c, f) in coarse.iter().zip(&fine) {
            for i in 0..3 {
                angle = angle.max((c.0[i] - f.0[i]).abs());
                current = current.max((c.1[i] - f.1[i]).abs());
                sensed = sensed.max((c.2[i] - f.2[i]).abs());
            }
        }
        (angle, current, sensed)
    };
    for rate in [10_000.0, 1000.0] {
        let (angle, current, sensed) = worst(&run(rate));
        println!(
            "PWM step, {rate} Hz vs 100 kHz physics: angle {angle:.2e} rad of {travel:.2e} travel, current {current:.2e} A, sensed {sensed:.2e} A"
        );
    }
    let (angle, current, sensed) = worst(&run(1000.0));
    let robot = RobotDescription::vca_delta();
    let (per_count, amps_per_count) = (
        1.0 / robot.sensors.counts_per_radian(),
        robot.sensors.amps_per_count(),
    );
    assert!(angle < 0.1 * per_count, "angle off by {angle:e} rad");
    assert!(
        current < 0.5 * amps_per_count && sensed < 0.5 * amps_per_count,
        "{current:e} A, {sensed:e} A"
    );
}

#[test]
fn near_a_stop_the_steps_are_fine() {
    // Resting on its lower stops the plant takes the contact steps (≤ 0.16/√(k/I), ≤ 0.5 I/c):
    // eleven a millisecond for the shipped robot.
    let robot = RobotDescription::vca_delta();
    let mut plant = Plant::new(&robot);
    plant.advance(1e-3);
    assert_eq!(plant.steps(), 11);
}

#[test]
fn losses_take_energy_out() {
    let mut plant = lossless();
    let mut robot = plant.robot().clone();
    robot.actuator.viscous_friction = 1e-3;
    let mut lossy = Plant::at_rest(&robot, plant.theta());
    lossy.set_coils_open(true);
    for p in [&mut plant, &mut lossy] {
        p.set_omega([0.05, -0.04, 0.03]);
    }
    let (e0, l0) = (plant.energy().total(), lossy.energy().total());
    for _ in 0..20_000 {
        plant.step(1e-4);
        lossy.step(1e-4);
    }
    assert!(lossy.energy().total() < l0 - 0.5 * (e0 - plant.energy().total()).abs() - 1e-6);
}

#[test]
fn same_seed_same_run() {
    let robot = RobotDescription::vca_delta();
    let run = || {
        let mut sim = SimDriver::new(&robot);
        sim.write(&ActuatorCommand { pwm: [100; 3] })
            .expect("write");
        (0..200)
            .map(|_| sim.read(1e-3).expect("read"))
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}
