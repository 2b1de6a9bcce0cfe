//! Each injected fault on the simulator, and how many loop cycles the plausibility monitor takes to
//! latch it: the figures of docs/FAULTS.md, as a function the bench table can call
//! (`cycles × period` is the detection time in loop time). `spring_broken` is measured at rest
//! with the robot's default settings (the current limit on: check 7b), and once more with the
//! limit off (check 7), since the two checks see the fault differently.

use serde::Serialize;

use super::Rig;
use crate::injection::{InjectedFault, InjectedKind};
use crate::kinematics::KinematicsError;
use crate::robot::RobotDescription;
use crate::supervisor::{Command, ComplianceRequest, FaultKind, TrajectoryRequest};

/// One fault's detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Detection {
    /// The fault injected.
    pub fault: InjectedKind,
    /// The current limit was on (the default; off only for the second `spring_broken` run).
    pub current_limit: bool,
    /// Cycles from onset (the first cycle it acts in is 1) to the latched fault; `None`: not within
    /// the run.
    pub cycles: Option<usize>,
    /// The fault latched.
    pub latched: Option<FaultKind>,
    /// The loop period, s.
    pub period: f64,
}

/// How long to wait for a detection, s.
const PATIENCE: f64 = 2.0;

/// Every kind on joint 0 of `robot` at `rate_hz`, with the default settings: on the 4 mm circle
/// at a 0.5 s period, 0.6 s in (the joint then moving), except `spring_broken`, at rest (both
/// checks judge a robot held still: docs/FAULTS.md), where the current limit on makes it check
/// 7b's; then `spring_broken` again with the limit off (check 7's).
pub fn detections(
    robot: &RobotDescription,
    rate_hz: f64,
) -> Result<Vec<Detection>, KinematicsError> {
    let faults = [
        InjectedFault::EncoderJump {
            joint: 0,
            counts: 40,
        },
        InjectedFault::EncoderStuck { joint: 0 },
        InjectedFault::CoilOpen { joint: 0 },
        InjectedFault::DriverSaturated { joint: 0 },
        InjectedFault::CurrentSensorStuck { joint: 0 },
        InjectedFault::CurrentSensorDrift {
            joint: 0,
            amps_per_s: 5.0,
        },
        InjectedFault::LinkStall,
        InjectedFault::SpringBroken { joint: 0 },
    ];
    faults
        .into_iter()
        .map(|fault| detect(robot, rate_hz, fault, true))
        .chain(std::iter::once(detect(
            robot,
            rate_hz,
            InjectedFault::SpringBroken { joint: 0 },
            false,
        )))
        .collect()
}

/// One fault, as [`detections`] runs it, with the current limit on (`current_limit`, the default)
/// or turned off before the run.
pub fn detect(
    robot: &RobotDescription,
    rate_hz: f64,
    fault: InjectedFault,
    current_limit: bool,
) -> Result<Detection, KinematicsError> {
    let mut rig = Rig::new(robot, rate_hz)?;
    rig.run(1.5);
    if !current_limit {
        let _ = rig.apply(Command::Compliance(ComplianceRequest {
            enabled: Some(false),
            margin: None,
        }));
    }
    if matches!(fault, InjectedFault::SpringBroken { .. }) {
        rig.run(0.5);
    } else {
        let _ = rig.apply(Command::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius: 0.004,
            period: 0.5,
            revolutions: None,
        }));
        rig.run(0.6);
    }
    let _ = rig.apply(Command::Inject(fault));
    let mut found = None;
    let limit = (PATIENCE * rate_hz).round() as usize;
    for cycle in 1..=limit {
        rig.run(1.0 / rate_hz);
        if let Some(f) = rig.state.as_ref().and_then(|s| s.fault.as_ref()) {
            found = Some((cycle, f.kind));
            break;
        }
    }
    Ok(Detection {
        fault: fault.kind(),
        current_limit,
        cycles: found.map(|(c, _)| c),
        latched: found.map(|(_, k)| k),
        period: rig.dt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_detected_and_named() {
        let all = detections(&RobotDescription::vca_delta(), 1000.0).expect("runs");
        for d in &all {
            eprintln!(
                "{:?} (limit on: {}): {:?} cycles ({:?})",
                d.fault, d.current_limit, d.cycles, d.latched
            );
            assert!(d.cycles.is_some(), "{d:?}");
        }
        let cycles = |k: InjectedKind| {
            all.iter()
                .find(|d| d.fault == k && d.current_limit)
                .and_then(|d| d.cycles)
        };
        for k in [
            InjectedKind::EncoderJump,
            InjectedKind::EncoderStuck,
            InjectedKind::CoilOpen,
            InjectedKind::DriverSaturated,
            InjectedKind::LinkStall,
        ] {
            assert!(cycles(k).is_some_and(|c| c <= 10), "{k:?}: {:?}", cycles(k));
        }
        let springs: Vec<_> = all
            .iter()
            .filter(|d| d.fault == InjectedKind::SpringBroken)
            .collect();
        assert_eq!(springs.len(), 2, "limit on and off: {springs:?}");
        for d in springs {
            assert!(d.cycles.is_some_and(|c| c <= 500), "{d:?}");
            assert_eq!(d.latched, Some(FaultKind::PlausibilitySpring), "{d:?}");
        }
    }
}
