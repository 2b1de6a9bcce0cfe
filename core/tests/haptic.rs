//! The force-feedback paper's robot (`assets/robots/haptic-delta.toml`: geared DC motors, no springs,
//! a platform force sensor) and its Cartesian control: the static model on it, admittance's outer
//! force loop, impedance's inner force loop on the force sensor, and the virtual wall on both robots.

use delta_core::robot::RobotDescription;
use delta_core::scenarios::{Rig, haptic};
use delta_core::sim::sensors::CurrentSensor;
use delta_core::supervisor::{Command, Mode};
use nalgebra::Vector3;

fn robot() -> RobotDescription {
    RobotDescription::haptic_delta()
}

#[test]
fn the_static_model_balances_on_the_haptic_robot() {
    // The ideal plant without noise: the model and the plant agree exactly only then.
    let mut robot = robot().ideal();
    robot.simulation.noise = false;
    let count =
        CurrentSensor::new(&robot, 0, false, &mut delta_core::rng::Rng::new(0)).amps_per_count();
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    let home = rig.supervisor.home();
    let mut worst = 0.0f64;
    for offset in [
        Vector3::zeros(),
        Vector3::new(15e-3, 0.0, 0.0),
        Vector3::new(-10e-3, 12e-3, 10e-3),
        Vector3::new(0.0, -15e-3, -15e-3),
    ] {
        let p = home + offset;
        rig.apply(Command::Target(p)).expect("inside the workspace");
        rig.run(1.5);
        let mean = rig.mean_currents(0.3);
        for i in 0..3 {
            let (m, e) = (mean.measured[i], mean.expected[i]);
            worst = worst.max((m - e).abs());
            assert!(
                (m - e).abs() <= 0.02 * e.abs() + count,
                "at {offset:?} joint {i}: measured {m:.4} A, expected {e:.4} A"
            );
            assert!(e > 0.0, "gravity alone, no spring: {e}");
        }
    }
    println!("haptic robot, static model vs plant: worst {worst:.4} A (one count {count:.4} A)");
}

#[test]
fn admittance_moves_at_force_over_damping_on_the_haptic_robot() {
    crate::control::admittance_moves_at_f_over_b(&robot(), 15e-3, 1.0, (0.2, 0.4));
}

/// The haptic robot with motors 15% weaker than their data sheet (a warm magnet, a worn brush):
/// what an open-loop τ = Jᵀ F gets wrong, and the inner force loop must not.
fn weak_motors(inner_loop: bool) -> RobotDescription {
    let mut r = robot();
    r.plant.torque_constant = [-0.15; 3];
    if !inner_loop {
        r.haptics.force_gain = 0.0;
        r.haptics.force_integral = 0.0;
    }
    r
}

#[test]
fn the_impedance_inner_force_loop_makes_the_measured_force_the_commanded_one() {
    let options = haptic::Options::default();
    let mut errors = Vec::new();
    for inner_loop in [true, false] {
        let run =
            haptic::run(&weak_motors(inner_loop), Mode::Impedance, &options).expect("impedance");
        let e = run.force_tracking(&options, 0.5);
        println!(
            "impedance, inner loop {}: force error RMS {:.3} N, max {:.3} N over {} samples; \
             penetration {:.3} mm (measured) vs F/k {:.3} mm",
            if inner_loop { "on" } else { "off" },
            e.rms,
            e.max,
            e.samples,
            run.held_penetration_measured(&options) * 1e3,
            options.force / options.stiffness * 1e3
        );
        assert!(e.samples > 500, "the holds were scored");
        errors.push(e);
    }
    let (closed, open) = (errors[0], errors[1]);
    // Closed: the hand feels what the wall asks, within 5% of the press over each hold, and at
    // most a third of the open loop's error. With noise the closed loop's RMS depends on the draw:
    // 0.056-0.110 N over seeds 1-7 (0.075 N with noise off), so 3% (0.09 N) would test the seed.
    assert!(
        closed.rms < 0.05 * options.force && closed.rms < open.rms / 3.0,
        "closed loop: {:.3} N against {:.3} N open",
        closed.rms,
        open.rms
    );
    // Open: the weak motors show (15% of the press, less the friction that helps hold it).
    assert!(
        open.rms > 0.08 * options.force,
        "open loop: {:.3} N",
        open.rms
    );
}

#[test]
fn the_virtual_wall_holds_on_both_robots() {
    let options = haptic::Options {
        stiffness: 2000.0,
        force: 3.0,
        ..Default::default()
    };
    let expected = options.force / options.stiffness;
    for robot in [RobotDescription::vca_delta(), robot()] {
        for mode in [Mode::Admittance, Mode::Impedance] {
            let run = haptic::run(&robot, mode, &options).expect("run");
            // What the controller is responsible for: the platform where the encoders and the
            // nominal kinematics put it (the true one carries the robot's static calibration error,
            // docs/MODELS.md).
            let measured = run.held_penetration_measured(&options);
            let swing = run.z_swing(options.ramp + 0.5, options.ramp + options.hold);
            println!(
                "{} {mode}: penetration {:.3} mm measured, {:.3} mm true, vs F/k {:.3} mm; swing \
                 {:.3} mm; z tracking RMS {:.3} mm",
                robot.name,
                measured * 1e3,
                run.held_penetration(&options) * 1e3,
                expected * 1e3,
                swing * 1e3,
                run.z_tracking().rms * 1e3
            );
            assert!(
                (measured - expected).abs() <= 0.1 * expected,
                "{} {mode}: {:.3} mm vs {:.3} mm",
                robot.name,
                measured * 1e3,
                expected * 1e3
            );
            // Flat against the wall while pressed.
            assert!(
                swing < 0.15e-3,
                "{} {mode}: swing {:.3} mm",
                robot.name,
                swing * 1e3
            );
        }
    }
}

#[test]
fn the_haptic_robots_design_figures() {
    // The figures docs/MODELS.md quotes for the chosen values, checked rather than restated.
    let robot = robot();
    let rig = Rig::new(&robot, 1000.0).expect("rig");
    let s = &rig.supervisor;
    let k = s.kinematics();
    let home = k.home().expect("home");
    let j = k.jacobian(&home).expect("J");
    let sv = j.svd(false, false).singular_values;
    let stall = robot.stall_torque();
    let axis_force = |axis: usize| {
        // The largest force along `axis` with every joint within ±stall: F = J⁻ᵀ τ, τ = Jᵀ F.
        let unit = Vector3::from_fn(|i, _| if i == axis { 1.0 } else { 0.0 });
        let tau = j.transpose() * unit;
        stall / tau.amax()
    };
    let reach = [Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::z()].map(|d| {
        k.clamp_towards(&home.p, &(home.p + 0.1 * d))
            .map_or(0.0, |c| (c.p - home.p).norm())
    });
    println!(
        "haptic-delta: home {:.1?} mm, J singular values {:.1?} mm/rad, device damping along Z \
         {:.2} N·s/m ({:.2} for the wall bound), wall bound {:.0} N/m, stall {:.2} N·m, force at home \
         X {:.1} Y {:.1} Z {:.1} N, reach +X {:.1} +Y {:.1} +Z {:.1} −Z {:.1} mm",
        (home.p * 1e3).as_slice(),
        (sv * 1e3).as_slice(),
        s.device_damping(),
        s.passive_damping(),
        s.stiffness_limit(0.0),
        stall,
        axis_force(0),
        axis_force(1),
        axis_force(2),
        reach[0] * 1e3,
        reach[1] * 1e3,
        reach[2] * 1e3,
        reach[3] * 1e3,
    );
    assert!(s.stiffness_limit(0.0) > 2000.0, "the report's 2 N/mm wall");
    assert!(axis_force(2) > 5.0, "a haptic device's few newtons");
    assert!(reach.iter().all(|&r| r > 0.02), "±20 mm at least");
}
