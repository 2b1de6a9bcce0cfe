//! The papers' control, against the acceptance numbers: the circle, the push with and without the
//! current limit, the wall in impedance mode, admittance's velocity, the deadman, and tuning.

use delta_core::motion::TrajectoryKind;
use delta_core::robot::RobotDescription;
use delta_core::scenarios::{Rig, fig8, fig9, haptic, score, trips, tune};
use delta_core::supervisor::{Command, CommandError, Mode, ModeRequest, WallRequest};
use nalgebra::Vector3;

fn robot() -> RobotDescription {
    RobotDescription::vca_delta()
}

/// Prints a circle's scores in every view, mm.
fn print_scores(label: &str, fig: &fig8::Fig8) {
    for view in [
        fig8::View::True,
        fig8::View::Registered,
        fig8::View::Encoders,
    ] {
        let s = fig.score(view);
        println!(
            "{label} {view:?}: tracking RMS {:.3} max {:.3} mm, contour RMS {:.3} max {:.3} mm",
            s.tracking_rms * 1e3,
            s.tracking_max * 1e3,
            s.contour_rms * 1e3,
            s.contour_max * 1e3
        );
    }
}

#[test]
fn the_4mm_circle_passes_the_tracking_and_contour_thresholds() {
    let robot = robot();
    assert!(
        robot.simulation.noise,
        "with the encoders and sensor noise on"
    );
    assert!(
        robot.plant != delta_core::robot::PlantDeviations::none(),
        "on the robot as built, deviations and friction included"
    );
    let fig = fig8::run(&robot, &fig8::Options::default()).expect("circle");
    assert!(fig.samples.len() >= 7000, "two laps at 1 kHz");
    print_scores("circle", &fig);
    println!(
        "registration (static error at the centre) {:.3?} mm",
        fig.registration.map(|x| x * 1e3)
    );
    // The loop's own error, the robot's static calibration error at the centre taken out (see
    // `fig8::View::Registered`); the thresholds and why are at `score::CIRCLE`.
    if let Err(over) = fig.score(fig8::View::Registered).check(&score::CIRCLE) {
        panic!("the circle fails: {over:?}");
    }
}

/// A loop that follows the right circle 0.8 mm late: the reference delayed by the time it takes
/// to travel a 0.8 mm chord along it.
fn lagging_circle(lag_mm: f64) -> fig8::Fig8 {
    let options = fig8::Options::default();
    let (r, w) = (options.radius, std::f64::consts::TAU / options.period);
    let delay = 2.0 * (0.5 * lag_mm * 1e-3 / r).asin() / w;
    let centre = [0.0, 0.0, 0.2];
    let at = |t: f64| {
        [
            centre[0] + r * (w * t).cos(),
            centre[1] + r * (w * t).sin(),
            centre[2],
        ]
    };
    let samples = (0..8000)
        .map(|k| {
            let t = f64::from(k) * 1e-3;
            fig8::Sample {
                t,
                desired: at(t),
                actual: at(t - delay),
                measured: at(t - delay),
            }
        })
        .collect();
    fig8::Fig8 {
        centre,
        radius: r,
        registration: [0.0; 3],
        samples,
    }
}

#[test]
fn a_loop_lagging_0_8mm_fails_the_circle() {
    let fig = lagging_circle(0.8);
    print_scores("lagging 0.8 mm", &fig);
    let score = fig.score(fig8::View::Registered);
    assert!((score.tracking_rms - 0.8e-3).abs() < 1e-6, "{score:?}");
    // The old radial score sees nothing wrong: the path is right, only late ...
    let (radial_rms, radial_max) = fig.radial_error_stats();
    assert!(radial_rms < 1e-9 && radial_max < 1e-9);
    assert!(score.contour_max < 1e-9);
    // ... the time-indexed one rejects it.
    let over = score
        .check(&score::CIRCLE)
        .expect_err("a 0.8 mm lag must fail");
    assert!(
        over.iter().any(|o| o.starts_with("tracking RMS")),
        "{over:?}"
    );
    // And the threshold is not so tight that a small lag fails: 0.1 mm passes.
    assert!(
        lagging_circle(0.1)
            .score(fig8::View::Registered)
            .check(&score::CIRCLE)
            .is_ok()
    );
}

#[test]
fn the_current_limit_yields_to_a_push_and_returns_after_it() {
    let robot = robot();
    let options = fig9::Options::default();
    assert_eq!(options.force.norm(), 10.0, "a 10 N sideways push");
    assert_eq!(options.force.z, 0.0);
    let on = fig9::run(&robot, true, &options)
        .expect("limit on")
        .summary(1e-3);
    let off = fig9::run(&robot, false, &options)
        .expect("limit off")
        .summary(1e-3);

    // With the limit: the current stays in its band (never 10% over for more than 20 ms) ...
    assert!(
        on.longest_over_limit <= 0.020,
        "over the limit for {:.3} s",
        on.longest_over_limit
    );
    // ... the platform yields, and comes back.
    assert!(
        on.held_deflection > 5e-3,
        "yields: {:.2} mm",
        on.held_deflection * 1e3
    );
    assert!(
        on.return_error < 0.2e-3,
        "back within {:.3} mm",
        on.return_error * 1e3
    );

    // Without it: the current rises towards the driver's limit while the platform barely moves.
    let stall = robot.stall_current();
    assert!(
        off.peak_current > 0.6 * stall,
        "peak {:.2} A of {stall:.1} A",
        off.peak_current
    );
    assert!(
        off.peak_current > on.peak_current + 0.3,
        "{:.2} vs {:.2} A",
        off.peak_current,
        on.peak_current
    );
    assert!(
        off.longest_over_limit > 1.0,
        "well above the band for the whole push"
    );
    assert!(
        off.held_deflection < 0.5e-3,
        "barely moves: {:.3} mm",
        off.held_deflection * 1e3
    );
}

#[test]
fn impedance_wall_of_2_n_per_mm_under_5_n_sinks_f_over_k() {
    let options = haptic::Options {
        stiffness: 2000.0,
        force: 5.0,
        ..Default::default()
    };
    // On the robot as built the true platform carries the static calibration error of its link
    // lengths and encoder zeros (the inner force loop corrects the force, not where the encoders say
    // the platform is). Measured, not asserted here (docs/MODELS.md); core/tests/haptic.rs asserts
    // the wall on the measured platform, as built, on both robots.
    let built = haptic::run(&robot(), Mode::Impedance, &options).expect("impedance, as built");
    println!(
        "impedance wall as built: penetration {:.3} mm",
        built.held_penetration(&options) * 1e3
    );
    // The wall's law itself, on a plant that matches the model.
    let robot = robot().ideal();
    let run = haptic::run(&robot, Mode::Impedance, &options).expect("impedance");
    let penetration = run.held_penetration(&options);
    let expected = options.force / options.stiffness;
    println!(
        "impedance wall: penetration {:.3} mm vs F/k {:.3} mm",
        penetration * 1e3,
        expected * 1e3
    );
    assert!(
        (penetration - expected).abs() <= 0.1 * expected,
        "{:.3} mm vs {:.3} mm",
        penetration * 1e3,
        expected * 1e3
    );
    // Flat against the wall while pressed.
    assert!(run.z_swing(options.ramp + 0.5, options.ramp + options.hold) < 0.1e-3);
}

#[test]
fn every_wall_the_guard_accepts_stays_bounded() {
    let robot = robot();
    let rig = Rig::new(&robot, 1000.0).expect("rig");
    // What the bound may spend: the device's damping over 1 + K_f of the inner force loop.
    let b = rig.supervisor.passive_damping();
    for damping in [0.0, 0.5 * b] {
        let k_max = rig.supervisor.stiffness_limit(damping);
        assert!(
            k_max > 2000.0,
            "the 2 N/mm wall is accepted with damping {damping}"
        );
        for fraction in [0.25, 0.5, 0.75, 1.0] {
            let options = haptic::Options {
                stiffness: fraction * k_max,
                damping,
                force: 5.0,
                ..Default::default()
            };
            let run = haptic::run(&robot, Mode::Impedance, &options).expect("impedance");
            let early = run.z_swing(options.ramp + 0.1, options.ramp + 0.4);
            let late = run.z_swing(
                options.ramp + options.hold - 0.3,
                options.ramp + options.hold,
            );
            // No growing oscillation: the late swing is no bigger than the early one (or negligible).
            assert!(
                late <= early.max(0.05e-3) * 1.05,
                "K = {:.0} N/m, B = {damping}: swing {:.4} → {:.4} mm",
                options.stiffness,
                early * 1e3,
                late * 1e3
            );
            // Bounded: never deeper than twice the static penetration (plus a millimetre).
            let floor = run.wall_z - 2.0 * options.force / options.stiffness - 1e-3;
            assert!(
                run.samples.iter().all(|s| s.z > floor),
                "K = {:.0} N/m: sank through the wall",
                options.stiffness
            );
        }
    }
}

#[test]
fn walls_beyond_the_passivity_bound_are_refused() {
    let robot = robot();
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    let k_max = rig.supervisor.stiffness_limit(0.0);
    let wall = |stiffness| {
        Command::Wall(WallRequest {
            enabled: true,
            z: None,
            stiffness: Some(stiffness),
            damping: Some(0.0),
            inertia: None,
        })
    };
    match rig.apply(wall(1.01 * k_max)) {
        Err(CommandError::OutOfRange {
            field: "stiffness",
            max,
            ..
        }) => assert!((max - k_max).abs() < 1e-9),
        other => panic!("expected a refusal naming stiffness, got {other:?}"),
    }
    rig.apply(wall(0.99 * k_max))
        .expect("just inside the bound");
}

#[test]
fn admittance_moves_at_force_over_damping() {
    admittance_moves_at_f_over_b(&robot(), 6e-3, 2.0, (0.3, 0.5));
}

/// `robot` in admittance mode, `start` m along −X of home, under a steady push of `force` N along
/// X: after `window.0` s the platform moves at F/B (within 10%), measured over `window.1` s.
pub fn admittance_moves_at_f_over_b(
    robot: &RobotDescription,
    start: f64,
    force: f64,
    window: (f64, f64),
) {
    let mut rig = Rig::new(robot, 1000.0).expect("rig");
    rig.run(1.5);
    let start = rig.supervisor.home() - Vector3::new(start, 0.0, 0.0);
    rig.apply(Command::Target(start)).expect("start");
    rig.run(1.5);
    rig.apply(Command::Mode(ModeRequest {
        mode: Mode::Admittance,
        mass: None,
        damping: None,
        stiffness: None,
    }))
    .expect("admittance");
    rig.apply(Command::Push(Vector3::new(force, 0.0, 0.0)))
        .expect("push");
    rig.run(window.0);
    let x0 = rig.sim.plant().pose().expect("pose").p.x;
    rig.run(window.1);
    let x1 = rig.sim.plant().pose().expect("pose").p.x;
    let v = (x1 - x0) / window.1;
    let expected = force / robot.haptics.admittance_damping;
    println!(
        "{} admittance: {:.2} mm/s vs F/B {:.2} mm/s",
        robot.name,
        v * 1e3,
        expected * 1e3
    );
    assert!(
        (v - expected).abs() <= 0.1 * expected,
        "{:.2} mm/s vs F/B = {:.2} mm/s",
        v * 1e3,
        expected * 1e3
    );
}

#[test]
fn a_continuous_jog_stops_when_not_refreshed() {
    let robot = robot();
    let mut rig = Rig::new(&robot, 1000.0).expect("rig");
    rig.run(1.5);
    let jog = Command::JogVelocity(Vector3::new(0.01, 0.0, 0.0));
    for _ in 0..5 {
        rig.apply(jog.clone()).expect("jog");
        rig.run(0.1);
    }
    let moving = rig.sim.plant().pose().expect("pose").p;
    assert!((moving - rig.supervisor.home()).norm() > 3e-3, "it moved");
    // No more refreshes: within the 200 ms deadman (and the deceleration) it stops.
    rig.run(0.3);
    let a = rig.state.clone().expect("state");
    rig.run(0.2);
    let b = rig.state.clone().expect("state");
    assert_eq!(a.setpoint, b.setpoint, "the setpoint stopped");
    assert_eq!(b.trajectory.kind, TrajectoryKind::None);
    let drift = (Vector3::from(b.ee) - Vector3::from(a.ee)).norm();
    assert!(
        drift < 0.1e-3,
        "the platform stopped: {:.3} mm",
        drift * 1e3
    );
    // Faster than the limit is refused.
    let fast = Command::JogVelocity(Vector3::new(1.0, 0.0, 0.0));
    assert!(matches!(
        rig.apply(fast),
        Err(CommandError::OutOfRange { field: "speed", .. })
    ));
}

#[test]
fn the_relay_test_finds_an_ultimate_gain_and_period() {
    let u = tune::ultimate(&robot()).expect("relay");
    for j in &u {
        assert!(j.gain > 0.5 && j.gain < 50.0, "{j:?}");
        assert!(j.period > 0.005 && j.period < 1.0, "{j:?}");
    }
    // The legs are alike at home.
    assert!((u[0].gain - u[1].gain).abs() < 0.2 * u[0].gain);
    let (kp, ki, kd) = tune::RULES[0].gains(&u[0]);
    assert!((kp - 0.6 * u[0].gain).abs() < 1e-12 && ki > 0.0 && kd > 0.0);
}

fn at_the_tolerance_limits() -> RobotDescription {
    trips::at_the_tolerance_limits(&robot())
}

#[test]
fn the_current_limit_on_the_robot_as_built_against_the_ideal_plant() {
    let mut measured = Vec::new();
    for (label, r) in [
        ("as built", robot()),
        ("at the tolerance limits", at_the_tolerance_limits()),
        ("ideal", robot().ideal()),
    ] {
        let u = trips::unforced(&r).expect("unforced");
        let p = trips::push(&r).expect("push");
        println!(
            "{label}: unforced {} trips, {} of {} cycles paused ({} on the circle), worst hold \
             mismatch {:.3} A at {:.1?} mm joint {} (margin {:.2} A); push: first trip at {:.2?} N, \
             {:.3?} s after it began",
            u.trips,
            u.paused_cycles,
            u.cycles,
            u.circle_paused_cycles,
            u.worst_hold_mismatch,
            u.worst_hold.0.map(|x| x * 1e3),
            u.worst_hold.1,
            u.margin,
            p.force_at_first_trip,
            p.time_to_first_trip
        );
        measured.push((u, p.force_at_first_trip.expect("the push trips the limit")));
    }
    let [(built, built_f), (limits, limits_f), (ideal, ideal_f)] = measured[..] else {
        unreachable!("three runs");
    };
    // Measured (seeded, so every run alike, the PWM ripple at the sensor included), in
    // docs/MODELS.md (without the ripple: 517 trips and 1383 paused at the limits, 1.37 N ideal):
    //   as built               0 trips,   0 cycles paused, worst hold 0.177 A, push trips at 1.60 N
    //   at the tolerance limits 461 trips, 1306 of 46500 paused, worst 0.297 A, push at 1.73 N
    //   ideal                  0 trips,   0 cycles paused, worst hold 0.004 A, push trips at 1.33 N
    // The ideal plant: the model is right, so nothing trips without a hand.
    assert_eq!((ideal.trips, ideal.paused_cycles), (0, 0));
    assert!(ideal.worst_hold_mismatch < 0.02);
    // The shipped robot as built: the model misjudges the holding current by a good part of the
    // margin, but the limit never trips without a hand ...
    assert!(built.worst_hold_mismatch > 0.3 * built.margin);
    assert!(built.worst_hold_mismatch < built.margin);
    assert_eq!(built.trips, 0);
    // ... while at the tolerance limits the misjudgement spends the whole margin and the limit
    // trips falsely in holds, though rarely, and never on the circle.
    assert!(limits.worst_hold_mismatch > 0.9 * limits.margin);
    assert!(limits.trips > 0, "false trips at the tolerance limits");
    assert!(
        limits.paused_cycles * 20 < limits.cycles,
        "under 5% of cycles paused"
    );
    assert_eq!(limits.circle_paused_cycles, 0);
    // A push still trips the limit in every case, late by the model's error: within 2× the ideal
    // plant's force and under 2.5 N of the 10 N push.
    for f in [built_f, limits_f] {
        assert!(
            f >= ideal_f && f < 2.0 * ideal_f && f < 2.5,
            "{f:.2} N vs {ideal_f:.2} N"
        );
    }
}
