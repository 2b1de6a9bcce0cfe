//! Fixed robot states for the app's tests, built from the real kinematics so every pose drawn is
//! one the robot can take.

pub mod ui;

use delta_core::driver::{DriverInfo, Startup};
use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{
    Compliance, Gains, JointState, JointStatus, Mode, ReplayStatus, Snapshot, State,
    TrajectoryKind, TrajectoryState, Wall,
};
use delta_core::robot::RobotDescription;
use delta_core::statics::loads;

/// The robot every test draws.
pub fn robot() -> RobotDescription {
    RobotDescription::vca_delta()
}

fn kin() -> DeltaKinematics {
    DeltaKinematics::new(&robot().geometry)
}

/// A state with the measured angles `theta` and the controller heading for `theta_target`;
/// `ee` and `target` are the forward kinematics of those. The drive readouts are made up but
/// consistent: the expected current is the measured one less a tenth, the PWM follows the
/// current, the encoder counts are θ in counts (2000 lines ×4) and the spring tension is the
/// model's.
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
    let robot = robot();
    let counts_per_rad = 8000.0 / std::f64::consts::TAU;
    let joints = [0, 1, 2].map(|i| JointState {
        theta: theta[i],
        theta_target: theta_target[i],
        current: current[i],
        current_limit: 6.0,
        status: status[i],
        current_expected: (current[i] - 0.1).max(0.0),
        pwm: (current[i] * 85.0).round() as i16,
        pwm_applied: None,
        encoder_counts: (theta[i] * counts_per_rad).round() as i32,
        spring_force: loads::spring(&robot, i, theta[i]).force,
        paused: status[i] == JointStatus::Limiting,
    });
    let snapshot = Snapshot {
        seq: 1000,
        t: 1.0,
        mode: Mode::Position,
        board_time_us: None,
        ee: ee.into(),
        target: target.into(),
        estop: false,
        fault: None,
        driver: DriverInfo::sim(),
        startup: Startup::Ready,
        link: None,
        force_ext: [0.0; 3],
        setpoint: target.into(),
        force_sensor: Some([0.0; 3]),
        compliance: Compliance {
            enabled: true,
            margin: 0.3,
        },
        wall: Wall::disabled(target.z - 2e-3),
        trajectory: TrajectoryState::default(),
        gains: Gains::from(&robot.control),
        joints,
    };
    State::stamped(snapshot, 0)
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

/// Pushed off centre by 3 N along +X and 2 N down: the legs deflect (the first most, the push
/// being along its radial), their currents differ from what the model expects, and one joint is
/// held back by its current limit.
pub fn pushed() -> State {
    let theta = [4.0f64, 9.5, 8.5].map(f64::to_radians);
    let mid = robot().geometry.mid_stroke();
    let status = [
        JointStatus::Limiting,
        JointStatus::Tracking,
        JointStatus::Tracking,
    ];
    let mut state = state(theta, [mid; 3], [2.4, 0.9, 1.1], status);
    state.force_ext = [3.0, 0.0, -2.0];
    state.joints[0].pwm = -212;
    state.joints[0].current_expected = 0.38;
    state
}

/// Ten seconds at 60 Hz of a push that joint 2's current limit yields to: from t = 4 s a push
/// builds up, joint 2's current climbs from what the static model expects towards the edge of
/// the band (expected + margin), reaches it at t = 6 s and the joint goes limiting (paused),
/// giving way by about 1.5° while its current stays at the edge. Joints 1 and 3 track, with a
/// little ripple. Oldest first; the last state is the one the panel and the 3D view show.
pub fn limiting_history() -> Vec<State> {
    let mid = robot().geometry.mid_stroke();
    let margin = 0.3;
    (0..=600)
        .map(|i| {
            let t = f64::from(i) / 60.0;
            let ramp = ((t - 4.0) / 2.0).clamp(0.0, 1.0);
            let rise = ramp * ramp * (3.0 - 2.0 * ramp);
            let limiting = t >= 6.0;
            let give = ((t - 6.0) / 3.0).clamp(0.0, 1.0) * 1.5f64.to_radians();
            let theta = [mid, mid - give, mid];
            let expected = [0.42, 0.42 + 0.05 * rise, 0.42];
            let ripple = |k: f64| 0.012 * (7.0 * t + k).sin();
            let current = [
                expected[0] + ripple(0.0),
                expected[1]
                    + margin * rise
                    + if limiting {
                        0.004 * (9.0 * t).sin()
                    } else {
                        ripple(1.0)
                    },
                expected[2] + ripple(2.0),
            ];
            let status = [
                JointStatus::Tracking,
                if limiting {
                    JointStatus::Limiting
                } else {
                    JointStatus::Tracking
                },
                JointStatus::Tracking,
            ];
            let mut s = state(theta, [mid; 3], current, status);
            for j in 0..3 {
                s.joints[j].current_expected = expected[j];
            }
            s.t = 100.0 + t;
            s.seq = 100_000 + u64::try_from(i).expect("small");
            s.compliance.margin = margin;
            s.force_ext = [0.0, -2.0 * rise, 0.0];
            s
        })
        .collect()
}

/// Following the paper's circle (4 mm, 4 s) 3.2 s in, with the wall on 2 mm below home
/// (1.5 N/mm, 2 N·s/m): the setpoint is on the circle, off the target at home.
pub fn circling_with_wall() -> State {
    let mut s = home();
    let home = s.target;
    let phase = std::f64::consts::TAU * 3.2 / 4.0;
    s.setpoint = [
        home[0] + 4e-3 * phase.cos(),
        home[1] + 4e-3 * phase.sin(),
        home[2],
    ];
    s.trajectory = TrajectoryState {
        kind: TrajectoryKind::Circle,
        elapsed: 3.2,
        progress: None,
    };
    s.wall = Wall {
        enabled: true,
        z: home[2] - 2e-3,
        stiffness: 1500.0,
        damping: 2.0,
        inertia: 0.0,
    };
    s
}

/// A recording replayed by `delta-server replay`: the jogged pose, 1 min 23.4 s into a 5 min
/// recording, playing at real time.
pub fn replaying() -> State {
    let mut s = jogged();
    s.replay = Some(ReplayStatus {
        position: 83.4,
        duration: 300.0,
        speed: 1.0,
        paused: false,
    });
    s
}

/// Three seconds of jogging from home: +X 8 mm, then +Y 8 mm (a jog's two legs, eased), with
/// the currents following; the trail draws the L. The last state has the target a little ahead
/// of the platform, as a jog in progress does.
pub fn jogging_history() -> Vec<State> {
    let kin = kin();
    let home = kin.home().expect("home").p;
    let corner = home + nalgebra::Vector3::new(0.008, 0.0, 0.0);
    let end = corner + nalgebra::Vector3::new(0.0, 0.008, 0.0);
    let theta_at = |p: &nalgebra::Vector3<f64>| kin.inverse(p).expect("reachable").theta();
    let ahead = theta_at(&(end + nalgebra::Vector3::new(0.0, 0.0015, 0.0)));
    (0..=180)
        .map(|i| {
            let f = f64::from(i) / 180.0;
            let (from, to, g) = if f < 0.5 {
                (home, corner, 2.0 * f)
            } else {
                (corner, end, 2.0 * f - 1.0)
            };
            let ease = g * g * (3.0 - 2.0 * g);
            let p = from + (to - from) * ease;
            let theta = theta_at(&p);
            let target = if i == 180 { ahead } else { theta };
            let current = [0.42 - 0.27 * f, 0.42 + 0.5 * f, 0.42 + 0.19 * f];
            let mut s = state(theta, target, current, [JointStatus::Tracking; 3]);
            s.t = 50.0 + 3.0 * f;
            s.seq = 50_000 + u64::try_from(i).expect("small");
            s
        })
        .collect()
}

/// The platform pressed 2 mm into the virtual wall (on, 1.5 N/mm): the target is below the
/// surface, the platform rests on it, and the wall's force raises the currents.
pub fn wall_contact() -> State {
    let kin = kin();
    let home = kin.home().expect("home").p;
    let below = |dz: f64| {
        let p = home - nalgebra::Vector3::z() * dz;
        kin.inverse(&p).expect("reachable").theta()
    };
    let (surface, deep) = (below(1.0e-3), below(3.0e-3));
    let mut s = state(
        surface,
        deep,
        [1.35, 1.35, 1.35],
        [JointStatus::Tracking; 3],
    );
    s.wall = Wall {
        enabled: true,
        z: s.ee[2],
        stiffness: 1500.0,
        damping: 2.0,
        inertia: 0.0,
    };
    s
}
