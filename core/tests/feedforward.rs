//! The static model's feedforward acts along a trajectory, and restarting after an e-stop neither
//! steps the output nor applies the feedforward of the pose before it.

use delta_core::control::FEEDFORWARD_RAMP;
use delta_core::robot::RobotDescription;
use delta_core::scenarios::{Rig, fig8};
use delta_core::supervisor::Command;
use nalgebra::Vector3;

fn with_feedforward(on: bool) -> RobotDescription {
    let mut robot = RobotDescription::vca_delta();
    robot.control.feedforward = on;
    robot
}

#[test]
fn feedforward_cuts_the_circles_tracking_lag() {
    let options = fig8::Options::default();
    let mut measured = Vec::new();
    for on in [true, false] {
        let fig = fig8::run(&with_feedforward(on), &options).expect("circle");
        // The loop's own tracking error: the robot as built has a static error at the centre
        // (encoder zero and link length errors) that no loop can see (`fig8::View::Registered`).
        let score = fig.score(fig8::View::Registered);
        let (rms, max) = (score.tracking_rms, score.tracking_max);
        let lag = fig.phase_lag(options.period);
        println!(
            "feedforward {}: tracking error RMS {:.4} mm, max {:.4} mm; phase lag {:.1} ms",
            if on { "on " } else { "off" },
            rms * 1e3,
            max * 1e3,
            lag * 1e3
        );
        measured.push((rms, max, lag));
    }
    let [(on_rms, on_max, on_lag), (off_rms, off_max, off_lag)] = measured[..] else {
        unreachable!("two runs");
    };
    // Measured on the robot as built (seeded noise, so every run alike): RMS 0.137 mm with against
    // 0.229 mm without, max 0.230 against 0.330 mm, lag 7.8 ms against 33.7 ms. (On the ideal
    // plant it was 0.085 against 0.210 mm: the feedforward is the nominal model's, so the plant's
    // deviations take some of its gain away.)
    assert!(
        on_rms < 0.7 * off_rms,
        "RMS {:.4} mm with, {:.4} mm without",
        on_rms * 1e3,
        off_rms * 1e3
    );
    assert!(
        on_max < 0.8 * off_max,
        "max {:.4} vs {:.4} mm",
        on_max * 1e3,
        off_max * 1e3
    );
    assert!(
        on_lag < 0.6 * off_lag,
        "lag {:.1} vs {:.1} ms",
        on_lag * 1e3,
        off_lag * 1e3
    );
}

/// The largest change of any joint's PWM from one cycle to the next over `pwm`.
fn largest_step(pwm: &[[i16; 3]]) -> i32 {
    pwm.windows(2)
        .flat_map(|w| (0..3).map(move |i| (i32::from(w[1][i]) - i32::from(w[0][i])).abs()))
        .max()
        .unwrap_or(0)
}

#[test]
fn no_output_step_across_estop_and_reset() {
    let robot = with_feedforward(true);
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    // The controllers' own output: the monitor's test signal (a known ±9-step square wave on top,
    // `supervisor/test_signal.rs`) would be a step every cycle by design.
    rig.supervisor = rig.supervisor.without_test_signal();
    rig.run(1.5);
    // Up 3 mm: the springs stretch, and holding there takes a larger feedforward than home.
    rig.apply(Command::Jog(Vector3::new(0.0, 0.0, 3e-3)))
        .expect("jog");
    rig.run(1.5);
    let holding = rig.state.as_ref().expect("state").joints.map(|j| j.pwm);
    assert!(
        holding.iter().all(|&p| p > 20),
        "holding takes current: {holding:?}"
    );
    rig.apply(Command::Estop).expect("estop");
    rig.run(0.5);
    assert!(
        rig.state
            .as_ref()
            .is_some_and(|s| s.joints.iter().all(|j| j.pwm == 0))
    );
    rig.apply(Command::Reset).expect("reset");
    let mut pwm = vec![[0i16; 3]];
    rig.run_with(1.0, |s| pwm.push(s.joints.map(|j| j.pwm)));
    let first = pwm[1];
    println!(
        "holding before the e-stop {holding:?}; first output after reset {first:?}; largest step \
         per cycle over the first second {}",
        largest_step(&pwm)
    );
    // The loops restart from zero: the stale feedforward of the raised pose is not applied ...
    assert!(
        first.iter().all(|p| p.abs() <= 2),
        "first output after reset {first:?}"
    );
    // ... and the output rises without a step: the feedforward over FEEDFORWARD_RAMP, the PID by its
    // increments.
    let step = largest_step(&pwm);
    assert!(step <= 4, "largest step per cycle {step} PWM");
    let ramp_cycles = (FEEDFORWARD_RAMP * 1000.0) as usize;
    let after = pwm[ramp_cycles + 1];
    assert!(
        after.iter().all(|&p| p > 10),
        "holding again after the ramp: {after:?}"
    );
    // And it holds where it was reset.
    let state = rig.state.as_ref().expect("state");
    let drift = (Vector3::from(state.ee) - Vector3::from(state.target)).norm();
    assert!(drift < 0.2e-3, "{:.3} mm from the target", drift * 1e3);
}
