//! Fixed robot states for the app's tests, built from the real kinematics so every pose drawn is
//! one the robot can take.

#![allow(dead_code)] // Each test file uses its own subset.

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{JointState, JointStatus, Mode, State};
use delta_core::robot::RobotDescription;

/// The robot every test draws.
pub fn robot() -> RobotDescription {
    RobotDescription::vca_delta()
}

fn kin() -> DeltaKinematics {
    DeltaKinematics::new(&robot().geometry)
}

/// A state with the measured angles `theta` and the controller heading for `theta_target`;
/// `ee` and `target` are the forward kinematics of those.
pub fn state(
    theta: [f64; 3],
    theta_target: [f64; 3],
    current: [f64; 3],
    status: [JointStatus; 3],
) -> State {
    let kin = kin();
    let ee = kin.forward(&theta).expect("theta inside the stroke").p;
    let target = kin
        .forward(&theta_target)
        .expect("target inside the stroke")
        .p;
    let joints = [0, 1, 2].map(|i| JointState {
        theta: theta[i],
        theta_target: theta_target[i],
        current: current[i],
        current_limit: 6.0,
        status: status[i],
    });
    State {
        seq: 1000,
        t: 1.0,
        mode: Mode::Position,
        ee: ee.into(),
        target: target.into(),
        estop: false,
        fault: None,
        joints,
    }
}

/// All three joints at mid-stroke, holding still.
pub fn home() -> State {
    let mid = robot().geometry.mid_stroke();
    state(
        [mid; 3],
        [mid; 3],
        [0.42, 0.42, 0.42],
        [JointStatus::Tracking; 3],
    )
}

/// Off centre after some jogs: different angles per leg, still moving towards a target a little
/// further on, one joint held back by its current limit.
pub fn jogged() -> State {
    let theta = [3.0f64, 11.0, 6.0].map(f64::to_radians);
    let theta_target = [2.5f64, 11.8, 6.2].map(f64::to_radians);
    let status = [
        JointStatus::Tracking,
        JointStatus::Limiting,
        JointStatus::Tracking,
    ];
    state(theta, theta_target, [0.15, 2.9, 0.61], status)
}

/// E-stop latched off centre: coils unpowered, no current.
pub fn estopped() -> State {
    let theta = [9.0f64, 5.0, 8.0].map(f64::to_radians);
    let mut state = state(theta, theta, [0.0; 3], [JointStatus::Estop; 3]);
    state.estop = true;
    state
}
