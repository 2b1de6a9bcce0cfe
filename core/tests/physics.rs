//! The simulator against the static torque model, the papers' numbers, and itself.

use delta_core::kinematics::DeltaKinematics;
use delta_core::robot::RobotDescription;
use delta_core::scenarios::{Rig, fig7};
use delta_core::sim::sensors::CurrentSensor;
use delta_core::statics::StaticModel;
use delta_core::supervisor::Command;
use nalgebra::Vector3;

/// The shipped robot without noise, and with an ideal plant (no `[plant]` deviations, no friction):
/// these tests check the simulator against the model, which agree exactly only then.
fn quiet() -> RobotDescription {
    let mut robot = RobotDescription::vca_delta().ideal();
    robot.simulation.noise = false;
    robot
}

/// One ADC count in amperes, as the firmware converts it.
fn count(robot: &RobotDescription) -> f64 {
    CurrentSensor::new(robot, 0, false, &mut delta_core::rng::Rng::new(0)).amps_per_count()
}

/// Points spread over the workspace: a grid around home, each pulled inside the workspace.
fn grid(k: &DeltaKinematics) -> Vec<Vector3<f64>> {
    let home = k.home().expect("home").p;
    let mut points = Vec::new();
    for x in [-6e-3, 0.0, 6e-3] {
        for y in [-6e-3, 0.0, 6e-3] {
            for z in [-5e-3, 0.0, 5e-3] {
                let c = k
                    .clamp_towards(&home, &(home + Vector3::new(x, y, z)))
                    .expect("clamp");
                // Keep off the very edge, where a joint sits on its end stop.
                points.push(home + 0.9 * (c.p - home));
            }
        }
    }
    points
}

#[test]
fn held_poses_draw_the_current_the_static_model_expects() {
    let robot = quiet();
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    let tolerance = |expected: f64| 0.02 * expected.abs() + count(&robot);
    let points = grid(rig.supervisor.kinematics());
    assert_eq!(points.len(), 27);
    for p in points {
        rig.apply(Command::Target(p))
            .expect("target inside the workspace");
        rig.run(1.5);
        let mean = rig.mean_currents(0.2);
        for i in 0..3 {
            let (m, e) = (mean.measured[i], mean.expected[i]);
            assert!(
                (m - e).abs() <= tolerance(e),
                "at {p:?} joint {i}: measured {m:.4} A, expected {e:.4} A"
            );
        }
    }
}

#[test]
fn with_noise_the_mean_over_half_a_second_agrees() {
    // The ideal plant: the noise is what is under test, not the deviations.
    let robot = RobotDescription::vca_delta().ideal();
    assert!(robot.simulation.noise);
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    let home = rig.supervisor.home();
    for p in [home, home + Vector3::new(4e-3, -3e-3, 3e-3)] {
        rig.apply(Command::Target(p)).expect("target");
        rig.run(1.5);
        let mean = rig.mean_currents(0.5);
        for i in 0..3 {
            let (m, e) = (mean.measured[i], mean.expected[i]);
            assert!(
                (m - e).abs() <= 0.02 * e.abs() + count(&robot),
                "joint {i}: {m:.4} vs {e:.4} A"
            );
        }
    }
}

#[test]
fn full_stroke_takes_60_percent_of_stall_torque() {
    // VCA paper §2.3: "the actuator attained full deflection at 60% of the stall torque".
    let robot = RobotDescription::vca_delta();
    let top = robot.geometry.joint_range[1];
    let s = StaticModel::new(&robot)
        .at_angles(&[top; 3])
        .expect("statics");
    let share = s[0].torque / robot.stall_torque();
    assert!(
        (share - 0.60).abs() < 0.01,
        "{:.1}% of stall",
        share * 100.0
    );
    assert!(
        (robot.spring.stiffness - 250.0).abs() < 1e-12,
        "k = 0.25 N/mm"
    );
}

#[test]
fn fig7_required_and_applied_torque_are_linear_in_theta_and_agree() {
    let robot = quiet();
    let fig = fig7::run(&robot, &fig7::Options::default()).expect("sweep");
    assert_eq!(fig.points.len(), 15);
    let (slope, _, r2) = fig.applied_fit();
    // The paper: "the torque required showed a linear behaviour within the operating range".
    assert!(r2 > 0.995, "R² = {r2}");
    assert!(slope > 0.0, "more lift, more torque");
    for p in &fig.points {
        let tolerance = 0.02 * p.required + count(&robot) * robot.actuator.torque_constant;
        assert!(
            (p.applied - p.required).abs() < tolerance,
            "at {:.2}°: {p:?}",
            p.theta.to_degrees()
        );
    }
    assert!(fig.points.windows(2).all(|w| w[1].required > w[0].required));
}

#[test]
fn a_held_push_costs_the_current_that_j_transpose_says() {
    // Pressing on the platform with F, the joints must add −Jᵀ F to hold: the current rises by
    // −Jᵀ F / M. Checked against the Jacobian by the simulated measurement, not by algebra.
    // The current limit is off: this is about the physics, not about yielding.
    let mut robot = quiet();
    robot.control.compliance = false;
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    rig.run(1.5);
    let before = rig.mean_currents(0.3).measured;
    let force = Vector3::new(1.5, -1.0, -2.0);
    rig.apply(Command::Push(force)).expect("push");
    rig.run(1.5);
    let after = rig.mean_currents(0.3).measured;
    let k = rig.supervisor.kinematics();
    let pose = k.inverse(&rig.supervisor.home()).expect("home");
    let tau = -k.joint_torques(&pose, &force).expect("torques");
    for i in 0..3 {
        let expected = tau[i] / robot.actuator.torque_constant;
        let got = after[i] - before[i];
        assert!(
            (got - expected).abs() < 0.02 * expected.abs() + 2.0 * count(&robot),
            "joint {i}: {got:.4} vs {expected:.4} A"
        );
    }
    assert_eq!(
        rig.state.as_ref().map(|s| s.force_ext),
        Some([1.5, -1.0, -2.0])
    );
}

/// Standard deviation of each joint's measured current over `seconds` of a hold, A.
fn current_spread(robot: &RobotDescription, seconds: f64) -> [f64; 3] {
    let mut rig = Rig::new(robot, 1000.0).expect("rig");
    // The sensor's noise as the loop sees it: without the monitor's test signal, a known square
    // wave of ±80 mA (`supervisor/test_signal.rs`) that is not noise.
    rig.supervisor = rig.supervisor.without_test_signal();
    rig.run(1.5);
    let mut samples: [Vec<f64>; 3] = Default::default();
    rig.run_with(seconds, |s| {
        for i in 0..3 {
            samples[i].push(s.joints[i].current);
        }
    });
    samples.map(|v| {
        let n = v.len().max(1) as f64;
        let mean = v.iter().sum::<f64>() / n;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
    })
}

#[test]
fn the_loop_meets_the_current_sensors_data_sheet_noise() {
    // What the joint loop and the current limit are given to work with, holding home: the ACS712's
    // 21 mV p-p (σ = 3.5 mV, 19 mA at 185 mV/A) through the 10-bit ADC (26 mA a count, σ 7.6 mA of
    // quantisation), on the robot as built. With noise (and the PWM ripple) off only quantisation
    // and the loop's own count-to-count motion are left.
    let robot = RobotDescription::vca_delta();
    assert!(robot.simulation.noise);
    let sigma_sensor = robot.sensors.current_noise_pp / 6.0 / robot.sensors.current_sensitivity;
    let lsb = count(&robot);
    let expected = (sigma_sensor.powi(2) + lsb * lsb / 12.0).sqrt();
    let noisy = current_spread(&robot, 1.0);
    let mut quiet_robot = robot.clone();
    quiet_robot.simulation.noise = false;
    // The PWM ripple (`sim::pwm_ripple`) is not noise and stays on with it off: a tenth of 70 mA
    // through the ACS712's 2 kHz, which tips a reading near a count's edge by one count as the
    // ADC's phase walks through the PWM period. Taken off here too (a PWM so fast the coil cannot
    // ripple) for the quiet case, and shown on its own.
    let ripple_only = current_spread(&quiet_robot, 1.0);
    quiet_robot.electronics.pwm_frequency = 1e12;
    let quiet = current_spread(&quiet_robot, 1.0);
    println!(
        "measured current σ holding home: {:.1?} mA with noise (expected {:.1} mA), {:.1?} mA \
         without, {:.1?} mA without noise but with the PWM ripple",
        noisy.map(|s| s * 1e3),
        expected * 1e3,
        quiet.map(|s| s * 1e3),
        ripple_only.map(|s| s * 1e3)
    );
    for i in 0..3 {
        assert!(
            (noisy[i] - expected).abs() < 0.25 * expected,
            "joint {i}: σ {:.1} mA, data sheet {:.1} mA",
            noisy[i] * 1e3,
            expected * 1e3
        );
        assert!(quiet[i] < 0.5 * expected, "joint {i} without noise");
    }
}
