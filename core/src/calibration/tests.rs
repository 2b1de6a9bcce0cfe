use super::*;
use crate::scenarios::{calibrate, trips};

fn shipped() -> RobotDescription {
    RobotDescription::from_toml(include_str!("../../../assets/robots/vca-delta.toml"))
        .expect("the shipped robot")
}

/// The plant's own values of joint `j`: torque constant, spring rate, preload, Coulomb friction,
/// and the resistance as the current sensor sees it.
fn plant_values(robot: &RobotDescription, j: usize) -> [f64; 5] {
    let p = &robot.plant;
    [
        robot.actuator.torque_constant * (1.0 + p.torque_constant[j]),
        robot.spring.stiffness * (1.0 + p.spring_rate[j]),
        p.spring_preload[j],
        p.friction.coulomb,
        robot.actuator.resistance * (1.0 + p.resistance[j]) / (1.0 + p.current_gain_error[j]),
    ]
}

fn within(what: &str, j: usize, fitted: f64, truth: f64, share: f64) {
    assert!(
        (fitted - truth).abs() <= share * truth.abs(),
        "joint {j}: {what} fitted {fitted}, plant {truth} (allowed ±{:.0}%)",
        share * 100.0
    );
}

#[test]
fn a_sweep_recovers_the_torque_constants_springs_and_friction_of_the_robot_as_built() {
    for robot in [shipped(), trips::at_the_tolerance_limits(&shipped())] {
        let (fitted, moves) = calibrate::run(&robot, Options::default()).expect("calibration");
        assert_eq!(moves.len(), 40, "5 lines, 4 times up and back");
        for (j, f) in fitted.joints.iter().enumerate() {
            let [m, k, _, friction, r] = plant_values(&robot, j);
            eprintln!("joint {j}: {f:?}, plant M {m} k {k} f {friction} R/gain {r}");
            within("torque constant", j, f.torque_constant, m, 0.05);
            within("spring rate", j, f.spring_rate, k, 0.05);
            within("resistance", j, f.resistance, r, 0.03);
            within("Coulomb friction", j, f.coulomb_friction, friction, 0.3);
        }
    }
}

#[test]
fn on_the_ideal_plant_the_sweep_finds_the_nominal_model() {
    let robot = shipped().ideal();
    let (fitted, _) = calibrate::run(&robot, Options::default()).expect("calibration");
    for (j, f) in fitted.joints.iter().enumerate() {
        within("torque constant", j, f.torque_constant, 0.30, 0.03);
        within("spring rate", j, f.spring_rate, 250.0, 0.03);
        within("resistance", j, f.resistance, 4.0, 0.01);
        assert!(f.spring_preload.abs() < 0.05, "joint {j}: {f:?}");
        assert!(f.coulomb_friction < 3e-4, "joint {j}: {f:?}");
    }
}

#[test]
fn the_fitted_model_ends_the_false_trips_of_a_robot_at_its_tolerance_limits() {
    let robot = trips::at_the_tolerance_limits(&shipped());
    let (fitted, _) = calibrate::run(&robot, Options::default()).expect("calibration");
    let calibrated = fitted.apply_to(&robot);
    calibrated.validate().expect("a robot");
    let before = trips::unforced(&robot).expect("nominal model");
    let after = trips::unforced(&calibrated).expect("fitted model");
    eprintln!("before {before:?}\nafter {after:?}");
    assert!(
        before.trips > 0,
        "the nominal model trips falsely: {before:?}"
    );
    assert_eq!(after.trips, 0, "{after:?}");
    assert!(
        after.worst_hold_mismatch < 0.25 * before.worst_hold_mismatch,
        "{before:?} {after:?}"
    );
}

#[test]
fn a_fit_without_moves_is_refused_and_so_is_a_description_that_no_robot_has() {
    assert!(matches!(
        fit(&shipped(), &[]),
        Err(CalibrationError::TooFewSamples {
            what: "electrical",
            ..
        })
    ));
    let mut robot = shipped();
    robot.calibration = Some(Calibration {
        torque_constant: [0.3, -0.3, 0.3],
        spring_rate: [250.0; 3],
        spring_preload: [0.0; 3],
        coulomb_friction: [0.0; 3],
    });
    let e = robot.validate().expect_err("a negative torque constant");
    assert!(e.to_string().contains("calibration.torque_constant"), "{e}");
}

#[test]
fn a_robot_without_springs_is_fitted_for_what_it_has() {
    // The shipped robot with its springs taken off (stiffness 0 is no spring): the fit keeps the
    // torque constant, the friction and a current offset, and gives no spring values.
    let mut robot = shipped();
    robot.spring.stiffness = 0.0;
    robot.plant.spring_rate = [0.0; 3];
    robot.plant.spring_preload = [0.0; 3];
    assert!(!robot.has_spring());
    let options = Options {
        repeats: 1,
        ..Options::default()
    };
    let (fitted, _) = calibrate::run(&robot, options).expect("calibration without springs");
    for (j, f) in fitted.joints.iter().enumerate() {
        let [m, _, _, friction, r] = plant_values(&robot, j);
        eprintln!("joint {j}: {f:?}");
        within("torque constant", j, f.torque_constant, m, 0.05);
        within("resistance", j, f.resistance, r, 0.03);
        within("Coulomb friction", j, f.coulomb_friction, friction, 0.3);
        assert_eq!((f.spring_rate, f.spring_preload), (0.0, 0.0), "joint {j}");
        assert!(f.current_offset.abs() < 0.05, "joint {j}: {f:?}");
    }
    let calibrated = fitted.apply_to(&robot);
    calibrated.validate().expect("a robot");
}

#[test]
fn a_pwm_landing_mid_period_is_credited_from_when_it_landed() {
    // Samples 4 ms apart, the PWM climbing by 4 counts a sample; each new value lands 1 ms after
    // the sample before it, so over each period the coils get the old value for 1 ms and the
    // new one for 3 ms. One sample waited 1 ms longer for the loop: its PWM lands 1 ms later.
    let samples: Vec<Sample> = (0..60)
        .map(|k| Sample {
            t: 0.004 * f64::from(k),
            theta: [0.0; 3],
            current: [0.0; 3],
            pwm: [4 * k as i16; 3],
            loop_t: 0.004 * f64::from(k) + if k == 30 { 0.0015 } else { 0.0005 },
        })
        .collect();
    let m = Move {
        samples,
        direction: [1.0; 3],
    };
    let span = 0.004 * 59.0;
    // ∫PWM dt, count·s: the hold credits p_k for the whole period.
    let hold: f64 = (0..59).map(|k| f64::from(4 * k) * 0.004).sum();
    let landed: f64 = (0..59)
        .map(|k| {
            let old = if k == 30 { 0.002 } else { 0.001 };
            f64::from(4 * k) * old + f64::from(4 * (k + 1)) * (0.004 - old)
        })
        .sum();
    let held = m.means(0, 1.0, None).expect("long enough").volts;
    let timed = m.means(0, 1.0, Some(0.001)).expect("long enough").volts;
    assert!((held - hold / span).abs() < 1e-9, "{held} {}", hold / span);
    assert!(
        (timed - landed / span).abs() < 1e-9,
        "{timed} {}",
        landed / span
    );
    // A landing later than the next sample is the hold.
    let late = m.means(0, 1.0, Some(0.01)).expect("long enough").volts;
    assert!((late - held).abs() < 1e-12);
}
