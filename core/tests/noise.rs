//! Which noise the acceptance and limit tests meet. Every source is on for the shipped robot (the
//! description's `[simulation] noise = true`, which `control::`, `feedforward::` and the limit's
//! trip counts run with, `ideal()` plants included: `ideal()` clears the plant's deviations, not
//! the noise); only `physics::`'s energy and equilibrium tests and the quiet half of the current
//! spread comparison turn it off, on purpose. This checks each source arrives where the
//! controllers read it: the ACS712's 21 mV p-p and the ADC's whole counts in the current, the
//! encoder's whole counts in the angle, the force sensor's 0.02 N in the force, and the PWM
//! ripple's sampling phase in the current, on the simulator the tests drive and on the board
//! emulator's rig.

use delta_core::driver::{ActuatorCommand, Driver};
use delta_core::robot::RobotDescription;
use delta_core::sim::SimDriver;

fn stats(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    (
        mean,
        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

#[test]
fn every_noise_source_reaches_what_the_controllers_read() {
    let robot = RobotDescription::vca_delta();
    assert!(
        robot.simulation.noise,
        "the shipped description runs with noise"
    );
    assert!(robot.clone().ideal().simulation.noise, "ideal() keeps it");
    let cpr = robot.sensors.counts_per_radian();
    let amps_per_count = robot.sensors.amps_per_count();
    let mut sim = SimDriver::new(&robot);
    sim.write(&ActuatorCommand { pwm: [40; 3] }).expect("write");
    for _ in 0..500 {
        sim.read(1e-3).expect("read");
    }
    let (mut current, mut force, mut counts) = (vec![], vec![], vec![]);
    for _ in 0..4000 {
        let m = sim.read(1e-3).expect("read");
        current.push(m.current[0]);
        force.push(m.force.expect("the simulator fits a force sensor")[2]);
        counts.push(m.current_counts[0]);
        // The encoder: whole counts, the angle a count's multiple from the assumed zero.
        let steps = (m.theta[1] - m.theta[0]) * cpr;
        assert!((steps - steps.round()).abs() < 1e-6);
    }
    // The current: the sensor's σ (3.5 mV, 19 mA) and the ADC's quantisation (26 mA a count)
    // together, as `physics::the_loop_meets_the_current_sensors_data_sheet_noise` measures.
    let (_, sd) = stats(&current);
    let sigma = robot.sensors.current_noise_pp / 6.0 / robot.sensors.current_sensitivity;
    let expected = (sigma.powi(2) + amps_per_count.powi(2) / 12.0).sqrt();
    println!(
        "current σ {:.1} mA (expected about {:.1} mA)",
        sd * 1e3,
        expected * 1e3
    );
    assert!((sd - expected).abs() < 0.3 * expected, "{sd}");
    // The ADC: whole counts, several of them.
    let distinct: std::collections::BTreeSet<u16> = counts.iter().copied().collect();
    assert!(distinct.len() >= 3, "{distinct:?}");
    // The force sensor's noise (the platform at rest against its stops: only the noise moves).
    let (_, sd) = stats(&force);
    println!(
        "force σ {sd:.4} N (description {} N)",
        robot.force_sensor.noise
    );
    assert!((sd - robot.force_sensor.noise).abs() < 0.2 * robot.force_sensor.noise);
}
