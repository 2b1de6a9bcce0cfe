//! The supervisor: everything around the controllers that decides what the robot should do.
//!
//! It owns the control mode, the Cartesian target (always reachable) and the setpoint shaped towards
//! it, trajectories, the virtual wall, the e-stop and fault latches, and the controllers, and runs one
//! control cycle at a time against any [`Driver`]. It has no clock: the server's loop thread calls
//! [`Supervisor::cycle`] on its deadlines, tests call it as fast as they like. Commands are applied
//! between cycles; a refused command changes nothing.
//!
//! The domain types it owns live beside the code that applies them: [`Command`] and [`CommandError`]
//! with the one check of every number (`command.rs`), [`Mode`] and [`ModeRequest`] (`mode.rs`), the
//! current-limit, gains and wall requests (`settings.rs`), [`TrajectoryRequest`] (`trajectory.rs`),
//! [`Fault`] (`fault.rs`), and the per-cycle [`Snapshot`] (`snapshot.rs`). Commands are applied in
//! `apply.rs`, the cycle runs in `cycle.rs`.

mod apply;
mod command;
mod cycle;
mod fault;
mod measured;
mod mode;
pub mod plausibility;
mod settings;
mod snapshot;
pub mod test_signal;
mod trajectory;

use nalgebra::{Matrix3, Vector3};

pub use command::{Command, CommandError, check, check_fields};
pub use fault::{Fault, FaultKind};
pub use mode::{Mode, ModeRequest};
pub use settings::{ComplianceRequest, GainsRequest, WallRequest};
pub use snapshot::{JointSnapshot, Snapshot};
pub use trajectory::{PathPlanner, PlannedTrajectory, TrajectoryRequest};

use crate::control::JointLoops;
use crate::control::haptics::{Admittance, ForceCommand, Impedance, Wall};
use crate::driver::{
    ActuatorCommand, Driver, DriverInfo, LinkQuality, LoopSettings, Measurement, Startup,
};
use crate::kinematics::{DeltaKinematics, KinematicsError};
use crate::motion::{Shaper, Trajectory};
use crate::robot::RobotDescription;
use crate::statics::StaticModel;

/// The control period the supervisor assumes for stability bounds until told otherwise, s.
pub const DEFAULT_PERIOD: f64 = 1e-3;

/// What an accepted command did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The target afterwards, m.
    pub target: Vector3<f64>,
    /// True when a jog was cut short at the edge of the workspace.
    pub clamped: bool,
}

/// How the setpoint moves in position mode.
#[derive(Debug, Clone, PartialEq)]
enum Motion {
    /// Towards the target, through the shaper.
    ToTarget,
    /// Along a trajectory.
    Path(Trajectory),
    /// At a commanded velocity, until the deadman runs out.
    Velocity {
        velocity: Vector3<f64>,
        refreshed: f64,
    },
}

/// Modes, targets, latches and controllers of one robot.
#[derive(Debug, Clone)]
pub struct Supervisor {
    robot: RobotDescription,
    kinematics: DeltaKinematics,
    statics: StaticModel,
    loops: JointLoops,
    period: f64,
    /// Damping the device itself has along Z at home, N·s/m: what the wall's stability bound uses.
    device_damping: f64,
    mode: Mode,
    admittance: Admittance,
    impedance: Impedance,
    /// The impedance loop's forces of the last cycle (`None` outside impedance mode).
    force_command: Option<ForceCommand>,
    wall: Wall,
    home: Vector3<f64>,
    target: Vector3<f64>,
    shaper: Shaper,
    motion: Motion,
    theta_target: [f64; 3],
    estop: bool,
    fault: Option<Fault>,
    seq: u64,
    t: f64,
    last: Measurement,
    ee: Vector3<f64>,
    joint_rate: [f64; 3],
    /// The current the static model expects at the measured pose, A (of the last cycle).
    expected: [f64; 3],
    /// The measured pose and its figures, for the angles they were worked out at.
    measured: measured::Measured,
    force_ext: Vector3<f64>,
    command: ActuatorCommand,
    /// A first good measurement has placed the setpoint where the robot is.
    started: bool,
    /// What the driver is, asked once; `None` until the first cycle or command.
    driver: Option<DriverInfo>,
    /// The driver's start-up step, as of the last cycle or command.
    startup: Startup,
    /// The driver's link quality, as of the last cycle.
    link: Option<LinkQuality>,
    /// The plausibility monitor (run with the joint loop here, not on a board).
    plausibility: plausibility::Plausibility,
    plausibility_on: bool,
    /// The square wave on the coils that makes a stuck current sensor show (with the monitor).
    test_signal: test_signal::TestSignal,
    test_signal_on: bool,
    /// The monitor's check 2b runs (off for the calibration sweep).
    lag_check_on: bool,
}

impl Supervisor {
    /// A supervisor for `robot`, in position mode, targeting home.
    pub fn new(robot: &RobotDescription) -> Result<Self, KinematicsError> {
        let kinematics = DeltaKinematics::new(&robot.geometry);
        let home = kinematics.home()?;
        let h = &robot.haptics;
        let m = &robot.motion;
        let device_damping = device_damping_along_z(robot, &kinematics, &home)?;
        Ok(Self {
            robot: robot.clone(),
            statics: StaticModel::new(robot),
            loops: JointLoops::new(robot),
            period: DEFAULT_PERIOD,
            device_damping,
            mode: Mode::Position,
            admittance: Admittance::new(
                h.admittance_mass,
                h.admittance_damping,
                home.theta(),
                home.p,
            ),
            impedance: Impedance::new(
                h.impedance_stiffness,
                h.impedance_damping,
                home.p,
                h.force_gain,
                h.force_integral,
            ),
            force_command: None,
            wall: Wall {
                enabled: false,
                z: home.p.z - 2e-3,
                stiffness: 1000.0,
                damping: 0.0,
                inertia: 0.0,
            },
            home: home.p,
            target: home.p,
            shaper: Shaper::new(m.max_speed, m.max_acceleration, home.p),
            motion: Motion::ToTarget,
            theta_target: home.theta(),
            estop: false,
            fault: None,
            seq: 0,
            t: 0.0,
            last: Measurement::default(),
            ee: home.p,
            joint_rate: [0.0; 3],
            expected: [0.0; 3],
            measured: measured::Measured::NONE,
            force_ext: Vector3::zeros(),
            command: ActuatorCommand::OFF,
            started: false,
            driver: None,
            startup: Startup::Ready,
            link: None,
            plausibility: plausibility::Plausibility::new(robot, DEFAULT_PERIOD),
            plausibility_on: true,
            test_signal: test_signal::TestSignal::for_robot(robot, DEFAULT_PERIOD),
            test_signal_on: true,
            lag_check_on: true,
            kinematics,
        })
    }

    /// Tells the supervisor its control period, s, which the wall's stability bound depends on.
    pub fn with_period(mut self, period: f64) -> Self {
        if period.is_finite() && period > 0.0 {
            self.period = period;
            self.plausibility = plausibility::Plausibility::new(&self.robot, period);
            if !self.lag_check_on {
                self.plausibility = self.plausibility.without_lag_check();
            }
            if self.plausibility_on && self.test_signal_on {
                self.test_signal = test_signal::TestSignal::for_robot(&self.robot, period);
            }
        }
        self
    }

    /// Turns the plausibility monitor off (on by default): for runs that drive the robot as no
    /// healthy robot moves, such as eq. 11 as printed, whose oscillation reverses the joints
    /// within a cycle or two.
    pub fn without_plausibility(mut self) -> Self {
        self.plausibility_on = false;
        self.test_signal_on = false;
        self.test_signal = test_signal::TestSignal::NONE;
        self
    }

    /// No test signal on the coils (on by default with the monitor, `test_signal.rs`): for the
    /// calibration sweep, whose friction fit the signal's dither would bias (a dither is what
    /// breaks stiction). The monitor's slower stuck-sensor checks stay.
    pub fn without_test_signal(mut self) -> Self {
        self.test_signal_on = false;
        self.test_signal = test_signal::TestSignal::NONE;
        self
    }

    /// Set up for the calibration sweep: no test signal ([`Self::without_test_signal`]), and no
    /// check of a count left behind by its target (`Plausibility::without_lag_check`), for the
    /// sweep's slow moves stick and creep by design. The monitor's other checks stay.
    pub fn for_calibration_sweep(mut self) -> Self {
        self.lag_check_on = false;
        self.plausibility = self.plausibility.without_lag_check();
        self.without_test_signal()
    }

    /// The robot being supervised.
    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    /// Its kinematics.
    pub fn kinematics(&self) -> &DeltaKinematics {
        &self.kinematics
    }

    /// The home position, m.
    pub fn home(&self) -> Vector3<f64> {
        self.home
    }

    /// The present target, m.
    pub fn target(&self) -> Vector3<f64> {
        self.target
    }

    /// The control mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The joint loops (gains, compliance).
    pub fn joint_loops(&self) -> &JointLoops {
        &self.loops
    }

    /// The device's own damping along Z, N·s/m (viscous friction and back-EMF through the Jacobian).
    pub fn device_damping(&self) -> f64 {
        self.device_damping
    }

    /// Asks the driver what it is (once) and how far its start-up has come.
    fn sync_driver(&mut self, driver: &dyn Driver) {
        if self.driver.is_none() {
            self.driver = Some(driver.info());
        }
        self.startup = driver.startup();
        self.link = driver.link_quality();
    }

    /// What the driver is (the simulator's until it has been asked).
    pub fn driver_info(&self) -> DriverInfo {
        self.driver.clone().unwrap_or_default()
    }

    /// Whether the joint loop runs on the board rather than in [`JointLoops`] here.
    fn loop_on_board(&self) -> bool {
        self.driver.as_ref().is_some_and(DriverInfo::loop_on_board)
    }

    /// The loop settings in force, as a driver with the loop on its board needs them.
    fn loop_settings(&self) -> LoopSettings {
        LoopSettings {
            control: *self.loops.control(),
            compliance: self.loops.compliance(),
        }
    }

    /// Hands new loop settings to the driver (the board's loop) before they take effect here; a
    /// driver that refuses them (a gain the board's fixed-point field cannot hold) refuses the
    /// command.
    fn configure_driver(
        &self,
        settings: &LoopSettings,
        driver: &mut dyn Driver,
    ) -> Result<(), CommandError> {
        driver
            .configure(settings)
            .map_err(|e| CommandError::Unsupported(e.to_string()))
    }

    fn latch_fault(&mut self, fault: Fault) {
        if self.fault.is_none() {
            self.fault = Some(fault);
            self.loops.reset();
            // What it learnt of the driven robot does not hold for the unpowered one.
            self.plausibility.restart();
        }
    }
}

/// The wall's stability bound is scaled by this for what the sampled-data criterion leaves out (the
/// coil's electrical lag, encoder quantisation); see `docs/CONTROL.md`.
pub const WALL_SAFETY: f64 = 0.5;

/// The device's physical damping along Z at `pose`, N·s/m: each joint's viscous friction plus the
/// back-EMF damping of a voltage-driven coil, M²/R with M = n·K_T at the joint (the force-feedback
/// paper's β = n² K_T K_v / R of eq. 3), seen at the platform through the Jacobian,
/// D = J⁻ᵀ diag(b) J⁻¹, of which the ZZ element resists vertical motion.
fn device_damping_along_z(
    robot: &RobotDescription,
    kinematics: &DeltaKinematics,
    pose: &crate::kinematics::Pose,
) -> Result<f64, KinematicsError> {
    let a = &robot.actuator;
    let m = a.joint_torque_constant();
    let b = robot.plant.friction.viscous + m * m / a.resistance;
    let j = kinematics.jacobian(pose)?;
    let j_inv = j.try_inverse().ok_or(KinematicsError::NearSingular {
        kind: crate::kinematics::Singularity::Parallel,
        leg: None,
        measure: 0.0,
        limit: crate::kinematics::PARALLEL_LIMIT,
    })?;
    let damping = j_inv.transpose() * Matrix3::from_diagonal_element(b) * j_inv;
    Ok(damping[(2, 2)])
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod board_loop_tests;

#[cfg(test)]
mod plausibility_tests;
