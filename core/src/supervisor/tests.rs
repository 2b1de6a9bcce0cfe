//! The supervisor and the first simulator together, far faster than real time.

use nalgebra::Vector3;

use super::*;
use crate::control::JointStatus;
use crate::driver::{DriverError, DriverInfo, DriverKind};
use crate::sim::SimDriver;

const DT: f64 = 1e-3;

fn rig() -> (Supervisor, SimDriver) {
    let robot = RobotDescription::vca_delta();
    (
        Supervisor::new(&robot).expect("supervisor"),
        SimDriver::new(&robot),
    )
}

fn run(sup: &mut Supervisor, driver: &mut dyn Driver, seconds: f64) -> Snapshot {
    let mut state = sup.cycle(driver, DT);
    for _ in 1..(seconds / DT).round() as usize {
        state = sup.cycle(driver, DT);
        assert_finite(&state);
    }
    state
}

fn assert_finite(state: &Snapshot) {
    let joints = state
        .joints
        .iter()
        .flat_map(|j| [j.theta, j.theta_target, j.current, j.current_limit]);
    assert!(
        state
            .ee
            .iter()
            .chain(&state.target)
            .copied()
            .chain(joints)
            .all(f64::is_finite),
        "non-finite state {state:?}"
    );
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    (Vector3::from(a) - Vector3::from(b)).norm()
}

#[test]
fn rises_from_the_end_stops_to_home() {
    let (mut sup, mut sim) = rig();
    let first = sup.cycle(&mut sim, DT);
    assert!(
        distance(first.ee, first.target) > 1e-3,
        "starts resting on the stops"
    );
    let mut state = run(&mut sup, &mut sim, 1.5);
    // Settled, each joint rests on a count next to its target, within eq. 12's band of 2 counts,
    // and the sensor noise moves it between them: at home that is 0.03 mm or 0.10 mm away. With
    // stiction (`[plant.friction]`) a joint stays on whichever of them it lands, so all three may
    // rest a count off. So the check is over half a second: within 0.15 mm on average (measured
    // 0.104 mm on the robot as built), never more than two counts' worth.
    let (mut sum, mut worst) = (0.0, 0.0f64);
    let samples = 500;
    for _ in 0..samples {
        state = sup.cycle(&mut sim, DT);
        let d = distance(state.ee, sup.home().into());
        sum += d;
        worst = worst.max(d);
    }
    let mean = sum / f64::from(samples);
    println!(
        "settled at home: mean {:.4} mm, worst {:.4} mm over 0.5 s",
        mean * 1e3,
        worst * 1e3
    );
    assert!(mean < 0.15e-3, "mean {:.3} mm from home", mean * 1e3);
    assert!(worst < 0.2e-3, "{:.3} mm from home", worst * 1e3);
    assert!(
        state
            .joints
            .iter()
            .all(|j| j.status == JointStatus::Tracking)
    );
}

#[test]
fn a_1mm_jog_settles_within_0_2mm_in_2s_on_every_axis() {
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let (mut sup, mut sim) = rig();
            run(&mut sup, &mut sim, 1.0);
            let mut delta = Vector3::zeros();
            delta[axis] = sign * 1e-3;
            let outcome = sup.apply(Command::Jog(delta), &mut sim).expect("jog");
            assert!(!outcome.clamped);
            let state = run(&mut sup, &mut sim, 2.0);
            let error = distance(state.ee, outcome.target.into());
            assert!(
                error < 0.2e-3,
                "axis {axis} sign {sign}: error {:.3} mm",
                error * 1e3
            );
        }
    }
}

#[test]
fn currents_follow_the_load() {
    let (mut sup, mut sim) = rig();
    run(&mut sup, &mut sim, 1.5);
    let (home_theta, home_current) = mean(&mut sup, &mut sim, 0.3);
    // Holding home takes current against spring and gravity.
    for i in home_current {
        assert!(i > 0.2 && i < 3.0, "hold current {i} A");
    }
    // Up by 3 mm stretches the springs further: more current.
    sup.apply(Command::Jog(Vector3::new(0.0, 0.0, 3e-3)), &mut sim)
        .expect("jog");
    run(&mut sup, &mut sim, 1.5);
    let (theta, current) = mean(&mut sup, &mut sim, 0.3);
    for k in 0..3 {
        assert!(theta[k] > home_theta[k], "joint {k} rose");
        assert!(
            current[k] > home_current[k] + 0.05,
            "joint {k}: {} -> {} A",
            home_current[k],
            current[k]
        );
    }
}

/// Mean measured angles and currents over `seconds`.
fn mean(sup: &mut Supervisor, driver: &mut dyn Driver, seconds: f64) -> ([f64; 3], [f64; 3]) {
    let n = (seconds / DT).round() as usize;
    let (mut theta, mut current) = ([0.0; 3], [0.0; 3]);
    for _ in 0..n {
        let s = sup.cycle(driver, DT);
        for k in 0..3 {
            theta[k] += s.joints[k].theta / n as f64;
            current[k] += s.joints[k].current / n as f64;
        }
    }
    (theta, current)
}

#[test]
fn estop_unpowers_and_latches_until_reset() {
    let (mut sup, mut sim) = rig();
    run(&mut sup, &mut sim, 1.0);
    sup.apply(Command::Estop, &mut sim).expect("estop");
    let state = run(&mut sup, &mut sim, 0.5);
    assert!(state.estop);
    // The coils carry nothing; the sensors read noise of a few ADC counts around zero.
    assert!(
        sim.plant().current().iter().all(|i| i.abs() < 1e-6),
        "{:?}",
        sim.plant().current()
    );
    assert!(
        state
            .joints
            .iter()
            .all(|j| j.status == JointStatus::Estop && j.current.abs() < 0.1)
    );
    assert_eq!(
        sup.apply(Command::Jog(Vector3::x() * 1e-3), &mut sim),
        Err(CommandError::EstopLatched)
    );
    assert_eq!(
        sup.apply(Command::Home, &mut sim),
        Err(CommandError::EstopLatched)
    );

    let dropped = state.ee;
    let outcome = sup.apply(Command::Reset, &mut sim).expect("reset");
    assert!(
        distance(outcome.target.into(), dropped) < 1e-3,
        "reset holds where it dropped"
    );
    let state = run(&mut sup, &mut sim, 0.2);
    assert!(!state.estop);
    sup.apply(Command::Home, &mut sim)
        .expect("home after reset");
    let state = run(&mut sup, &mut sim, 1.5);
    assert!(distance(state.ee, sup.home().into()) < 0.2e-3);
}

#[test]
fn refused_commands_change_nothing() {
    let (mut sup, mut sim) = rig();
    run(&mut sup, &mut sim, 0.1);
    let before = sup.target();
    let far = before + Vector3::new(0.0, 0.0, 0.5);
    assert!(matches!(
        sup.apply(Command::Target(far), &mut sim),
        Err(CommandError::Unreachable(_))
    ));
    assert_eq!(
        sup.apply(Command::Jog(Vector3::new(f64::NAN, 0.0, 0.0)), &mut sim),
        Err(CommandError::NonFinite { field: "dx" })
    );
    assert_eq!(sup.target(), before);
}

#[test]
fn jogs_past_the_edge_are_clamped_to_it() {
    let (mut sup, mut sim) = rig();
    let outcome = sup
        .apply(Command::Jog(Vector3::new(0.1, 0.0, 0.0)), &mut sim)
        .expect("jog");
    assert!(outcome.clamped);
    assert!(sup.kinematics().is_reachable(&outcome.target));
    assert!(
        outcome.target.x > sup.home().x + 1e-3,
        "moved as far as it could"
    );
    // Further jogs the same way stay on the edge.
    let again = sup
        .apply(Command::Jog(Vector3::new(1e-3, 0.0, 0.0)), &mut sim)
        .expect("jog");
    assert!(again.clamped && (again.target - outcome.target).norm() < 1e-9);
}

/// A driver whose link breaks after a number of cycles.
struct Breaking {
    inner: SimDriver,
    reads_left: u32,
    last_write: Option<ActuatorCommand>,
}

impl Driver for Breaking {
    fn info(&self) -> DriverInfo {
        DriverInfo {
            kind: DriverKind::Serial,
            ..DriverInfo::default()
        }
    }
    fn read(&mut self, period: f64) -> Result<Measurement, DriverError> {
        if self.reads_left == 0 {
            return Err(DriverError::Timeout { after_ms: 5 });
        }
        self.reads_left -= 1;
        self.inner.read(period)
    }
    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        self.last_write = Some(*command);
        self.inner.write(command)
    }
}

#[test]
fn a_driver_error_latches_a_fault_and_unpowers() {
    let robot = RobotDescription::vca_delta();
    let mut sup = Supervisor::new(&robot).expect("supervisor");
    let mut driver = Breaking {
        inner: SimDriver::new(&robot),
        reads_left: 500,
        last_write: None,
    };
    let state = run(&mut sup, &mut driver, 0.6);
    assert!(
        state
            .fault
            .as_ref()
            .is_some_and(|f| f.kind == FaultKind::DriverTimeout
                && f.joint.is_none()
                && f.message.contains("did not answer")),
        "{:?}",
        state.fault
    );
    assert!(state.joints.iter().all(|j| j.status == JointStatus::Fault));
    assert_eq!(driver.last_write, Some(ActuatorCommand::OFF));
    assert!(matches!(
        sup.apply(Command::Home, &mut driver),
        Err(CommandError::Faulted { .. })
    ));
}

#[test]
fn pushes_are_refused_by_drivers_that_cannot_push() {
    let robot = RobotDescription::vca_delta();
    let mut sup = Supervisor::new(&robot).expect("supervisor");
    let mut hardware_like = Breaking {
        inner: SimDriver::new(&robot),
        reads_left: u32::MAX,
        last_write: None,
    };
    match sup.apply(Command::Push(Vector3::x()), &mut hardware_like) {
        Err(CommandError::Unsupported(why)) => {
            assert!(why.contains("serial driver cannot push"), "{why}")
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
    let state = sup.cycle(&mut hardware_like, DT);
    assert_eq!(state.force_ext, [0.0; 3], "nothing changed");

    let too_hard = Command::Push(Vector3::new(40.0, 40.0, 0.0));
    assert!(matches!(
        sup.apply(too_hard, &mut hardware_like),
        Err(CommandError::ForceTooLarge { .. })
    ));
}
