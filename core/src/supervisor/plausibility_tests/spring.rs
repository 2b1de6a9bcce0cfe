//! `spring_broken` at rest, with the current limit off (check 7) and on (check 7b); what it cannot
//! be told from (a push along one joint alone); and why a stuck encoder at a turning point cannot
//! be caught within 10 ms by any monitor (the measurements are the healthy ones).

use nalgebra::Vector3;

use super::{Bench, DT};
use crate::injection::InjectedFault;
use crate::robot::RobotDescription;
use crate::supervisor::{Command, ComplianceRequest, FaultKind, TrajectoryRequest};

/// The limit off: the PID holds the joint, whose current settles without its spring's share.
#[test]
fn a_broken_spring_is_caught_at_rest_within_500_cycles() {
    let mut b = Bench::vca();
    b.apply(Command::Compliance(ComplianceRequest {
        enabled: Some(false),
        margin: None,
    }));
    b.run(0.5);
    let cycles = b
        .detect(InjectedFault::SpringBroken { joint: 2 }, 2000)
        .expect("detected");
    eprintln!("spring broken at rest, limit off: {cycles} cycles");
    assert!(cycles <= 500, "{cycles} cycles");
    b.assert_safe(FaultKind::PlausibilitySpring, 2);
}

/// The limit on (the default): the lost spring's torque makes the limit pause the joint's PID and
/// the joint yields onto its upper stop, where check 7b finds it pinned.
#[test]
fn a_broken_spring_is_caught_at_rest_with_the_current_limit_on_within_500_cycles() {
    for joint in 0..3 {
        let mut b = Bench::vca();
        assert!(
            b.sup.loops.compliance().enabled,
            "the limit is on by default"
        );
        b.run(0.5);
        let cycles = b
            .detect(InjectedFault::SpringBroken { joint }, 2000)
            .unwrap_or_else(|| panic!("joint {joint}'s broken spring not detected"));
        eprintln!("spring broken at rest, limit on, joint {joint}: {cycles} cycles");
        assert!(cycles <= 500, "joint {joint}: {cycles} cycles");
        b.assert_safe(FaultKind::PlausibilitySpring, joint);
    }
}

/// What check 7b cannot tell a broken spring from: a hand's push along J⁻ᵀ e_j (τ = Jᵀ F loads
/// joint j alone) lifting joint j by more than the limit's margin torque drives it onto its upper
/// stop as the lost spring does, and is found as one. The same force turned to lift the other
/// joints too is not.
#[test]
fn a_push_along_one_joint_alone_onto_its_stop_reads_as_a_broken_spring() {
    let mut b = Bench::vca();
    b.run(0.5);
    let pose = b.sup.kinematics().inverse(&b.sup.home()).expect("home");
    let jacobian = b.sup.kinematics().jacobian(&pose).expect("jacobian");
    let inverse_transpose = jacobian.transpose().try_inverse().expect("regular");
    // Twice the margin's torque, M·0.3 A = 0.09 N·m.
    let torque = 2.0 * b.sup.robot.torque_constant(1) * b.sup.loops.compliance().margin;
    let along = inverse_transpose * Vector3::new(0.0, torque, 0.0);
    eprintln!(
        "a push of {:.2} N along J⁻ᵀ e_1 ({:.3}, {:.3}, {:.3})",
        along.norm(),
        along.x,
        along.y,
        along.z
    );
    let mut healthy = b.sup.clone();
    let mut sim = b.sim.clone();
    b.apply(Command::Push(along));
    let cycles = (1..=2000).find(|_| b.cycle().fault.is_some());
    eprintln!("found as a broken spring after {cycles:?} cycles");
    let fault = b
        .last
        .as_ref()
        .and_then(|s| s.fault.clone())
        .expect("found");
    assert_eq!(
        (fault.kind, fault.joint),
        (FaultKind::PlausibilitySpring, Some(1))
    );
    // The same magnitude, lifting all three joints (along J⁻ᵀ (1, 1, 1)): pinned together, not
    // one alone.
    let all = inverse_transpose * Vector3::new(torque, torque, torque);
    let all = all * (along.norm() / all.norm());
    healthy
        .apply(Command::Push(all), &mut sim)
        .expect("accepted");
    for n in 0..2000 {
        let s = healthy.cycle(&mut sim, DT);
        assert!(s.fault.is_none(), "cycle {n}: {:?}", s.fault);
    }
}

/// At the circle's turning points joint 0 does not move by one count for many cycles after onset,
/// so a frozen count is the count the healthy encoder reports: run from the same state twice, once
/// healthy and once with `encoder_stuck` injected, the measurements the supervisor gets (every
/// joint's count, current and ADC count) are the same for the first 10 cycles, so no monitor can
/// tell them apart within 10 ms. Prints the first cycle at which they differ.
#[test]
fn a_stuck_encoder_at_a_turning_point_reads_as_the_healthy_one_for_10_cycles() {
    let mut turning = 0;
    for phase in 0..8 {
        let mut b = Bench::vca();
        b.apply(Command::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius: 0.004,
            period: 0.5,
            revolutions: None,
        }));
        assert_eq!(b.run(0.5 + f64::from(phase) * 0.0625), 0, "no trip before");
        let speed = b.sim.plant().omega()[0].abs();
        if speed >= 0.2 {
            continue;
        }
        turning += 1;
        let (mut sup, mut sim) = (b.sup.clone(), b.sim.clone());
        b.apply(Command::Inject(InjectedFault::EncoderStuck { joint: 0 }));
        let first = (1..=200).find(|_| {
            b.cycle();
            sup.cycle(&mut sim, DT);
            let (stuck, healthy) = (&b.sup.last, &sup.last);
            stuck.encoder_counts != healthy.encoder_counts
                || stuck.current != healthy.current
                || stuck.current_counts != healthy.current_counts
        });
        eprintln!(
            "encoder_stuck at phase {phase} (joint 0 at {speed:.3} rad/s): the measurements \
             first differ at cycle {first:?}"
        );
        let first = first.expect("they differ once the joint counts");
        assert!(first > 10, "phase {phase}: they differ at cycle {first}");
    }
    assert!(turning >= 2, "both turning points of joint 0 tried");
}

/// The robot at its parts' tolerance limits with the nominal model (uncalibrated): the other
/// joints' model error (0.21 A on joint 0) is as large as half the pinned joint's mismatch, which
/// check 7b therefore takes from what the hold learnt of it. Every joint is still found, with the
/// limit on and off.
#[test]
fn a_broken_spring_is_caught_at_rest_on_the_robot_at_its_tolerance_limits() {
    let robot = crate::scenarios::trips::at_the_tolerance_limits(&RobotDescription::vca_delta());
    for limit in [true, false] {
        for joint in 0..3 {
            let mut b = Bench::new(&robot);
            b.apply(Command::Compliance(ComplianceRequest {
                enabled: Some(limit),
                margin: None,
            }));
            b.run(0.5);
            let cycles = b.detect(InjectedFault::SpringBroken { joint }, 2000);
            eprintln!("tolerance limits, limit {limit}, joint {joint}: {cycles:?} cycles");
            let cycles = cycles.unwrap_or_else(|| panic!("limit {limit}, joint {joint}: missed"));
            assert!(
                cycles <= 500,
                "limit {limit}, joint {joint}: {cycles} cycles"
            );
            b.assert_safe(FaultKind::PlausibilitySpring, joint);
        }
    }
}
