//! What the supervisor reports after each cycle: the robot as the control loop saw it, commanded
//! and measured. The state frame on the wire is this plus what only the server knows (the wall clock,
//! the operator, a replay).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{Fault, Mode, Motion, Supervisor};
use crate::control::haptics::Wall;
use crate::control::{Compliance, Gains, JointStatus};
use crate::driver::{DriverInfo, LinkQuality, Startup};
use crate::motion::{TrajectoryKind, TrajectoryState};

/// One snapshot of the robot, as the control loop took it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Snapshot {
    /// Increases by one every control cycle.
    pub seq: u64,
    /// Seconds since the control loop started.
    pub t: f64,
    /// The active control mode.
    pub mode: Mode,
    /// The board's clock when the measurement was taken, µs (wraps), where a board reports one:
    /// over the link a cycle reads the latest telemetry, which is up to a tick old and now and
    /// then the same as the last cycle's. `None` on the simulator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board_time_us: Option<u32>,
    /// End-effector (platform centre) position from the measured joint angles, m.
    pub ee: [f64; 3],
    /// The Cartesian target the controller tracks, m.
    pub target: [f64; 3],
    /// E-stop latched: coils unpowered until `reset`.
    pub estop: bool,
    /// The latched driver fault, `null` when there is none.
    #[serde(default)]
    pub fault: Option<Fault>,
    /// What drives the robot: `{"kind": "sim" | "serial" | "replay", "port"?, "baud"?,
    /// "inner_loop"?}`.
    #[serde(default)]
    pub driver: DriverInfo,
    /// How far the driver's start-up has come: `"handshake" | "calibrating" | "homing" |
    /// "ready"`; motion commands are refused until `ready`.
    #[serde(default)]
    pub startup: Startup,
    /// The serial link's quality in brief (absent without a link; the full figures are in
    /// `GET /api/metrics`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkQuality>,
    /// External force applied to the platform by `push` (simulator only), N.
    #[serde(default)]
    pub force_ext: [f64; 3],
    /// The point the joint loops track now (the target, shaped by the speed and acceleration
    /// limits, or the virtual position in admittance mode), m.
    #[serde(default)]
    pub setpoint: [f64; 3],
    /// The platform force sensor's reading, N, where one is fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_sensor: Option<[f64; 3]>,
    /// The current limit.
    #[serde(default)]
    pub compliance: Compliance,
    /// The virtual wall.
    #[serde(default)]
    pub wall: Wall,
    /// The trajectory being followed.
    #[serde(default)]
    pub trajectory: TrajectoryState,
    /// The joint PIDs' gains.
    #[serde(default)]
    pub gains: Gains,
    /// The three legs, in leg order (0 along +X, then +120°, +240°).
    pub joints: [JointSnapshot; 3],
}

/// One actuated joint.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct JointSnapshot {
    /// Measured θ1, rad.
    pub theta: f64,
    /// θ1 the controller is driving towards, rad.
    pub theta_target: f64,
    /// Measured coil current, A.
    pub current: f64,
    /// The current this joint may draw now, A.
    pub current_limit: f64,
    /// What the joint is doing.
    pub status: JointStatus,
    /// The current the static model (VCA paper eq. 10) expects to hold the measured pose, A.
    #[serde(default)]
    pub current_expected: f64,
    /// Signed PWM duty written this cycle (the sign is the H-bridge direction).
    #[serde(default)]
    pub pwm: i16,
    /// The PWM the coils got over the interval this cycle's measurement starts, as the board's
    /// telemetry reports it, where a board reports it. With the joint loop in the server
    /// (`--inner-loop pc`) the duty written this cycle reaches the coils a tick or two later, so
    /// `pwm` and the measured current are not of the same interval; this one is (the calibration's
    /// coil equation pairs them). `None` on the simulator, whose `pwm` is applied at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pwm_applied: Option<i16>,
    /// Encoder counts since power-on.
    #[serde(default)]
    pub encoder_counts: i32,
    /// Tension of the leg's spring at the measured angle (model), N.
    #[serde(default)]
    pub spring_force: f64,
    /// The current limit has paused this joint's PID.
    #[serde(default)]
    pub paused: bool,
}

impl Supervisor {
    /// The snapshot of the last cycle (of power-on, before the first).
    pub fn snapshot(&self) -> Snapshot {
        let expected = self.expected;
        let clamp = self.robot.electronics.current_clamp;
        let compliance = self.loops.compliance();
        let limited = compliance.enabled && self.mode == Mode::Position;
        // The joint loops' own report, or the board's where the loop runs there.
        let (statuses, paused) = match (self.loop_on_board(), self.last.board_loop) {
            (true, Some(board)) => (
                [0, 1, 2].map(|i| {
                    if board.limiting[i] {
                        JointStatus::Limiting
                    } else if board.saturated[i] {
                        JointStatus::Saturated
                    } else {
                        JointStatus::Tracking
                    }
                }),
                board.limiting,
            ),
            (true, None) => ([JointStatus::Tracking; 3], [false; 3]),
            (false, _) => (self.loops.status(&self.command), self.loops.paused()),
        };
        let pwm_max = i32::from(self.robot.electronics.pwm_max);
        // The cycle's figures for these angles (a snapshot before the first cycle works them out).
        let spring_force = if self.measured.is_for(&self.last.theta) {
            self.measured.spring_force
        } else {
            self.spring_forces(&self.last.theta)
        };
        let joint = |i: usize| {
            let status = if self.fault.is_some() {
                JointStatus::Fault
            } else if self.estop {
                JointStatus::Estop
            } else if self.mode == Mode::Impedance {
                if i32::from(self.command.pwm[i]).abs() >= pwm_max {
                    JointStatus::Saturated
                } else {
                    JointStatus::Tracking
                }
            } else {
                statuses[i]
            };
            JointSnapshot {
                theta: self.last.theta[i],
                theta_target: self.theta_target[i],
                current: self.last.current[i],
                current_limit: if limited {
                    expected[i].abs() + compliance.margin
                } else {
                    clamp
                },
                status,
                current_expected: expected[i],
                pwm: self.command.pwm[i],
                pwm_applied: self.last.board_loop.map(|b| b.pwm[i]),
                encoder_counts: self.last.encoder_counts[i],
                spring_force: spring_force[i],
                paused: paused[i] && self.mode == Mode::Position,
            }
        };
        // Written out: `[_; 3].map` with a closure does not always inline.
        let joints = [joint(0), joint(1), joint(2)];
        let trajectory = match &self.motion {
            Motion::Path(p) => TrajectoryState {
                kind: p.kind(),
                elapsed: p.elapsed(),
                progress: p.progress(),
            },
            Motion::Velocity { refreshed, .. } => TrajectoryState {
                kind: TrajectoryKind::Velocity,
                elapsed: self.t - refreshed,
                progress: None,
            },
            Motion::ToTarget => TrajectoryState::default(),
        };
        Snapshot {
            seq: self.seq,
            t: self.t,
            mode: self.mode,
            board_time_us: self.last.board_loop.map(|b| b.board_time_us),
            ee: self.ee.into(),
            target: self.target.into(),
            estop: self.estop,
            fault: self.fault.clone(),
            driver: self.driver_info(),
            startup: self.startup,
            link: self.link,
            force_ext: self.force_ext.into(),
            setpoint: self.shaper.position().into(),
            force_sensor: self.last.force,
            compliance,
            wall: self.wall,
            trajectory,
            gains: self.loops.gains(),
            joints,
        }
    }
}
