//! The plant on its own: at rest, free motion, sensors through the driver.

use super::*;
use crate::robot::{Mounting, PlantDeviations};

#[test]
fn at_power_on_it_rests_on_its_lower_stops() {
    let robot = RobotDescription::vca_delta();
    let mut sim = SimDriver::new(&robot);
    let mut m = sim.read(1e-3).expect("read");
    for _ in 0..500 {
        m = sim.read(1e-3).expect("read");
    }
    assert_eq!(m.encoder_counts, [0; 3], "resting where it powered on");
    // Each on its own stop, as built (nominal plus its encoder zero error).
    let stops = sim.plant().as_built().stops;
    let theta = sim.plant().theta();
    let sinks = [0, 1, 2].map(|i| stops[i][0] - theta[i]);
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
    // An ideal plant, explicitly: no deviations and no friction.
    robot.plant = PlantDeviations::none();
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
    robot.plant.friction.viscous = 1e-3;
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

/// A robot whose joints feel only their motors and friction: no weights, no springs, no force
/// sensor, mid-stroke; Karnopp friction with 10 mN·m of stiction and 5 mN·m of Coulomb friction.
fn on_friction_alone() -> Plant {
    let mut robot = RobotDescription::vca_delta().ideal();
    robot.masses.upper_link = 0.0;
    robot.masses.lower_link = 0.0;
    robot.masses.platform = 0.0;
    robot.spring.stiffness = 0.0;
    robot.force_sensor.enabled = false;
    robot.plant.friction = crate::robot::Friction {
        coulomb: 5e-3,
        stiction: 10e-3,
        viscous: 1e-4,
    };
    let mid = robot.geometry.mid_stroke();
    Plant::at_rest(&robot, [mid; 3])
}

/// The torque one PWM count gives at rest, N·m: M · V / pwm_max / R.
fn torque_per_pwm(plant: &Plant) -> f64 {
    let r = plant.robot();
    r.actuator.torque_constant * r.electronics.supply_voltage
        / f64::from(r.electronics.pwm_max)
        / r.actuator.resistance
}

/// Runs `plant` for `seconds` both ways the tests of friction care about: fixed steps of 0.1 ms,
/// and the driver's 1 ms periods through [`Plant::advance`] (its free steps, bounded by the stick
/// band's step rule, `friction::max_step`).
fn run_both_ways(make: impl Fn() -> Plant, seconds: f64, check: impl Fn(&Plant, &str)) {
    let mut fine = make();
    for _ in 0..(seconds / 1e-4).round() as u32 {
        fine.step(1e-4);
    }
    check(&fine, "0.1 ms steps");
    let mut cycles = make();
    for _ in 0..(seconds / 1e-3).round() as u32 {
        cycles.advance(1e-3);
    }
    check(&cycles, "advance(1 ms)");
}

#[test]
fn stiction_holds_a_joint_at_rest_under_a_small_torque() {
    let make = || {
        let mut plant = on_friction_alone();
        plant.set_pwm([2, 2, 2]);
        plant
    };
    let plant = on_friction_alone();
    // 2 counts: 7.1 mN·m, under the 10 mN·m of stiction.
    assert!(2.0 * torque_per_pwm(&plant) < 10e-3);
    let start = plant.theta();
    run_both_ways(make, 1.0, |plant, how| {
        let moved = (0..3).map(|i| (plant.theta()[i] - start[i]).abs());
        let moved = moved.fold(0.0f64, f64::max);
        // Under a hundredth of an encoder count (0.79 mrad) in a second: still. (The old friction,
        // a Coulomb ramp through zero with no stiction, let it slide: 7.1 mN·m is over 5 mN·m.)
        assert!(moved < 1e-5, "{how}: crept {moved:e} rad in 1 s");
    });
}

#[test]
fn above_the_stiction_a_joint_breaks_away() {
    let make = || {
        let mut plant = on_friction_alone();
        plant.set_pwm([4, 0, 0]);
        plant
    };
    let plant = on_friction_alone();
    // 4 counts: 14.1 mN·m, over the stiction.
    assert!(4.0 * torque_per_pwm(&plant) > 10e-3);
    let start = plant.theta();
    run_both_ways(make, 0.1, |plant, how| {
        assert!(
            plant.theta()[0] - start[0] > 1e-3,
            "{how}: joint 0 moved {:e} rad in 0.1 s",
            plant.theta()[0] - start[0]
        );
        assert!(
            (plant.theta()[1] - start[1]).abs() < 1e-5,
            "{how}: the unpowered joints stay"
        );
    });
}

#[test]
fn the_driver_steps_respect_the_stick_band() {
    // The shipped robot keeps its 1 kHz free steps (the band allows about 2 ms); the joints of
    // `on_friction_alone` (the rotor's 0.03 g·m² alone) get shorter ones.
    let shipped = Plant::new(&RobotDescription::vca_delta());
    let rule = friction::max_step(&shipped.as_built().friction, 1.9e-4);
    assert!(rule > 1.5e-3, "{rule:e} s");
    let mut light = on_friction_alone();
    let before = light.steps();
    light.advance(1e-3);
    let rule = friction::max_step(&light.robot().plant.friction, 3e-5);
    assert!(light.steps() - before >= (1e-3 / rule).ceil() as u64);
}

/// The measured currents' spread over `reads` 1 ms reads with PWM 128 held (the joints driven onto
/// their upper stops, so the mean current settles at the stalled coil's), A, and one ADC count, A.
fn held_ripple(robot: &RobotDescription, reads: usize) -> ([f64; 3], f64) {
    let mut sim = SimDriver::new(robot);
    sim.write(&ActuatorCommand { pwm: [128; 3] })
        .expect("write");
    for _ in 0..800 {
        sim.read(1e-3).expect("read");
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for _ in 0..reads {
        let m = sim.read(1e-3).expect("read");
        for i in 0..3 {
            lo[i] = lo[i].min(m.current[i]);
            hi[i] = hi[i].max(m.current[i]);
        }
    }
    (
        [0, 1, 2].map(|i| hi[i] - lo[i]),
        robot.sensors.amps_per_count(),
    )
}

#[test]
fn the_measured_current_ripples_as_v_d_one_minus_d_over_l_f() {
    // Noise off, the sensor's filter opened up: what the ADC reads spreads over the coil's whole
    // ripple, V_s D (1 − D) / (L f) = 71.7 mA at D = 128/255, to within a count of quantisation.
    let mut robot = RobotDescription::vca_delta();
    robot.simulation.noise = false;
    robot.sensors.current_bandwidth = 1e9;
    let ripple = pwm_ripple::PwmRipple::new(&robot).peak_to_peak(128);
    let (spread, count) = held_ripple(&robot, 500);
    println!("ripple {ripple} A, measured {spread:?} A, a count {count} A");
    for s in spread {
        assert!(
            (s - ripple).abs() <= 1.01 * count,
            "{s} A against {ripple} A"
        );
    }
    // With the ACS712's own 2 kHz a tenth passes: 7 mA, a reading moves by a count at most.
    robot.sensors.current_bandwidth = 2000.0;
    let (spread, _) = held_ripple(&robot, 500);
    assert!(spread.iter().all(|s| *s <= 1.01 * count), "{spread:?}");
    // And a PWM so fast the coil cannot ripple reads one steady count.
    robot.electronics.pwm_frequency = 1e12;
    robot.sensors.current_bandwidth = 1e9;
    let (spread, _) = held_ripple(&robot, 500);
    assert!(spread.iter().all(|s| *s < 0.5 * count), "{spread:?}");
}
