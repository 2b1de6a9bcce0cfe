//! One control cycle: read the sensors, run the mode's controller, write the actuators, and describe
//! what happened as a [`Snapshot`].

use nalgebra::Vector3;

use super::{Fault, Mode, Motion, Snapshot, Supervisor};
use crate::control::JointTargets;
use crate::driver::{Actuation, ActuatorCommand, Driver, Startup};
use crate::kinematics::Pose;

/// A continuous jog whose deadman ran out brakes this many times harder than the acceleration limit:
/// from 20 mm/s, 10 ms.
const DEADMAN_BRAKING: f64 = 10.0;

/// Time constant of the joint-rate estimate, s.
const RATE_FILTER: f64 = 2e-3;

impl Supervisor {
    /// One control cycle `dt` seconds after the last: read, update, write. A driver error latches a
    /// fault and unpowers the coils; the returned snapshot is always finite.
    ///
    /// Each cycle computes the joint demand (the θ targets, the static model's expected current for
    /// the limit and feedforward current, whether the limit may act); then either the supervisor's
    /// own [`JointLoops`](crate::control::JointLoops) turn it into PWM, or, where the driver runs
    /// the joint loop on its board, the driver sends the demand there and reports back the PWM the
    /// board applied and what its loops did. Until the driver's start-up is ready the supervisor
    /// demands nothing but allows power ([`Actuation::Standby`]: homing may run); with the e-stop or
    /// a fault latched it demands [`Actuation::Off`].
    pub fn cycle(&mut self, driver: &mut dyn Driver, dt: f64) -> Snapshot {
        let dt = if dt.is_finite() && dt > 0.0 {
            dt
        } else {
            self.period
        };
        self.seq += 1;
        self.t += dt;
        let previous = self.last.theta;
        let fresh = match driver.read(dt) {
            Ok(m) => match Fault::non_finite(&m) {
                None => {
                    self.last = m;
                    true
                }
                Some(fault) => {
                    self.latch_fault(fault);
                    false
                }
            },
            Err(e) => {
                self.latch_fault(Fault::from(&e));
                false
            }
        };
        self.sync_driver(driver);
        let alpha = dt / (dt + RATE_FILTER);
        for i in 0..3 {
            self.joint_rate[i] +=
                alpha * ((self.last.theta[i] - previous[i]) / dt - self.joint_rate[i]);
        }
        self.refresh_measured();
        if let Some(pose) = &self.measured.pose {
            self.ee = pose.p;
        }
        let ready = self.startup == Startup::Ready;
        if !ready {
            // The encoders are not homed yet: wherever they say the robot is means nothing until
            // they are, so the setpoint is placed once start-up is done.
            self.started = false;
        }
        if !self.started && ready && self.fault.is_none() {
            // Power-on: the robot rests wherever it is (on its stops); start the setpoint there, so
            // it travels to the target within the motion limits instead of stepping.
            let here = self
                .kinematics
                .clamp_towards(&self.home, &self.ee)
                .map_or(self.home, |c| c.p);
            self.shaper.hold_at(here);
            self.started = true;
        }
        // The static model at the measured pose: what holding it should cost (VCA paper eq. 10).
        let expected = self.measured.expected;
        self.expected = expected;
        self.check_plausibility(fresh && ready, dt);

        if self.mode != Mode::Impedance {
            self.force_command = None;
        }
        let actuation = if self.estop || self.fault.is_some() {
            self.loops.reset();
            Actuation::Off
        } else if !ready {
            self.loops.reset();
            Actuation::Standby
        } else {
            match self.mode {
                Mode::Position => {
                    let setpoint = self.position_setpoint(dt);
                    self.joint_demand(setpoint.as_ref(), expected, dt)
                }
                Mode::Admittance => {
                    let setpoint = self.admittance_setpoint(dt);
                    self.joint_demand(setpoint.as_ref(), expected, dt)
                }
                Mode::Impedance => {
                    let pose = self.measured.pose;
                    Actuation::Pwm(self.impedance_command(pose.as_ref(), dt))
                }
            }
        };
        let on_board = self.loop_on_board();
        let actuation = match actuation {
            // Not in impedance mode: there the coils' current is the force the hand feels, and a
            // 500 Hz buzz is what a hand feels best.
            Actuation::Pwm(command) if !on_board && self.mode != Mode::Impedance => Actuation::Pwm(
                self.test_signal
                    .apply(command, self.robot.electronics.pwm_max),
            ),
            other => {
                self.test_signal.idle();
                other
            }
        };
        self.command = self.applied(&actuation, on_board && fresh);
        if let Err(e) = driver.actuate(&actuation) {
            self.latch_fault(Fault::from(&e));
            // Best effort: the link just failed, but try to leave the coils unpowered.
            let _ = driver.actuate(&Actuation::Off);
            if !on_board {
                self.command = ActuatorCommand::OFF;
            }
        }
        self.snapshot()
    }

    /// Runs the plausibility monitor on this cycle's measurement and the PWM the coils had over the
    /// cycle just ended, and latches what it finds. Only with the joint loop here: a board's own
    /// loop changes its duty within the cycle, and checks its sensors itself.
    fn check_plausibility(&mut self, run: bool, dt: f64) {
        if !run || !self.plausibility_on || self.loop_on_board() {
            self.plausibility.restart();
            return;
        }
        let compliance = self.loops.compliance();
        // The limit acts in position mode only (the joint demand's `limit`).
        let limit_margin =
            (compliance.enabled && self.mode == Mode::Position).then_some(compliance.margin);
        let inputs = super::plausibility::Inputs {
            measurement: &self.last,
            pwm: self.command.pwm,
            expected: self.expected,
            spring_current: self.measured.spring_current,
            theta_target: self.theta_target,
            rate: self.joint_rate,
            paused: self.loops.paused(),
            tracking: self.mode == Mode::Position,
            limit_margin,
            dt,
        };
        if let Some(found) = self.plausibility.update(&inputs) {
            self.latch_fault(Fault {
                kind: found.kind,
                joint: Some(found.joint),
                message: found.message,
            });
        }
    }

    /// The PWM the coils get this cycle: what this supervisor commands, or, with the loop on the
    /// board and fresh telemetry, what the board says it applied. Without fresh telemetry (the
    /// link is down: a fault is latched and `Off` demanded) it is zero, as commanded and as the
    /// board's watchdog enforces, not the last frame's figures repeated.
    fn applied(&self, actuation: &Actuation, board_reports: bool) -> ActuatorCommand {
        if board_reports {
            return self
                .last
                .board_loop
                .map_or(ActuatorCommand::OFF, |b| ActuatorCommand { pwm: b.pwm });
        }
        match actuation {
            Actuation::Pwm(command) => *command,
            Actuation::Off | Actuation::Standby | Actuation::Joints(_) => ActuatorCommand::OFF,
        }
    }

    /// The position-mode setpoint: the shaper towards the target, a trajectory, or a continuous jog;
    /// always inside the workspace. Returned with its inverse kinematics (solved once a cycle: the
    /// workspace check and the joint loops both need it), or `None` should even the workspace's edge
    /// fail to solve.
    fn position_setpoint(&mut self, dt: f64) -> Option<Pose> {
        let before = self.shaper.position();
        let next = match &mut self.motion {
            Motion::ToTarget => self
                .shaper
                .toward(&self.target, self.robot.motion.max_speed, dt),
            Motion::Path(path) => {
                let p = path.step(&mut self.shaper, dt);
                self.target = p;
                if path.done() {
                    self.motion = Motion::ToTarget;
                }
                p
            }
            Motion::Velocity {
                velocity,
                refreshed,
            } => {
                // The deadman: a continuous jog not refreshed in time commands zero velocity.
                let live = self.t - *refreshed <= self.robot.motion.deadman;
                let p = if live {
                    self.shaper.at_velocity(velocity, dt)
                } else {
                    self.shaper.brake(DEADMAN_BRAKING, dt)
                };
                if !live && self.shaper.velocity() == Vector3::zeros() {
                    self.motion = Motion::ToTarget;
                }
                self.target = p;
                p
            }
        };
        if let Ok(pose) = self.kinematics.inverse(&next) {
            return Some(pose);
        }
        // Only a continuous jog can run into the edge: stop on it.
        let edge = self.edge(&before, &next);
        self.shaper.hold_at(edge);
        self.target = edge;
        self.kinematics.inverse(&edge).ok()
    }

    /// The last reachable point on the way from `from` (reachable) to `to` (not).
    fn edge(&self, from: &Vector3<f64>, to: &Vector3<f64>) -> Vector3<f64> {
        self.kinematics
            .clamp_towards(from, to)
            .map_or(*from, |c| c.p)
    }

    /// The admittance-mode setpoint ([FF] Figs. 6-7): the outer force loop, the force sensor's
    /// reading (and the wall) through the virtual mass-damper to a velocity, through J⁻¹ to joint
    /// rates integrated into the joint reference, which stops on the workspace's edge. Returned as
    /// the pose of that reference, for the joint loops and the feedforward, as in position mode.
    fn admittance_setpoint(&mut self, dt: f64) -> Option<Pose> {
        let force = self.last.force.map_or(Vector3::zeros(), Vector3::from);
        let reference = self
            .admittance
            .update(&self.kinematics, &force, &self.wall, dt)
            .ok()?;
        self.shaper.hold_at(reference.pose.p);
        self.target = reference.pose.p;
        Some(reference.pose)
    }

    /// The joint demand towards `setpoint` (where it has no pose, towards the last target), turned
    /// into PWM by the joint loops here, or handed to the driver for the loop on its board.
    fn joint_demand(&mut self, setpoint: Option<&Pose>, expected: [f64; 3], dt: f64) -> Actuation {
        if let Some(pose) = setpoint {
            self.theta_target = pose.theta();
        }
        let feedforward = setpoint
            .and_then(|p| self.statics.at_pose(p).ok())
            .map_or(expected, |s| s.map(|j| j.current));
        let targets = JointTargets {
            theta: self.theta_target,
            expected_current: expected,
            feedforward_current: feedforward,
            limit: self.mode == Mode::Position,
        };
        if self.loop_on_board() {
            Actuation::Joints(targets)
        } else {
            Actuation::Pwm(self.loops.update(&self.last, &targets, dt))
        }
    }

    /// Impedance mode ([FF] Figs. 5, 8): F_des = virtual spring-damper + wall at the measured
    /// platform, the inner force loop on the force sensor's reading to F_cmd
    /// ([`Impedance::update`](crate::control::haptics::Impedance::update)), τ = Jᵀ F_cmd plus the
    /// static model's holding torque, i = τ / M (M = n·K_T at the joint), V = R i.
    fn impedance_command(&mut self, pose: Option<&Pose>, dt: f64) -> ActuatorCommand {
        let Some(pose) = pose else {
            return ActuatorCommand::OFF;
        };
        let Ok(jacobian) = self.kinematics.jacobian(pose) else {
            return ActuatorCommand::OFF;
        };
        let velocity = jacobian * Vector3::from(self.joint_rate);
        // There is no setpoint to shape in this mode: it is wherever the platform is.
        self.shaper.hold_at(pose.p);
        self.target = self.impedance.anchor;
        let sensor = self.last.force.map(Vector3::from);
        let forces = self
            .impedance
            .update(&pose.p, &velocity, sensor.as_ref(), &self.wall, dt);
        self.force_command = Some(forces);
        let force = forces.command;
        let holding = self
            .statics
            .at_pose(pose)
            .map_or([0.0; 3], |s| s.map(|j| j.torque));
        let torque = jacobian.transpose() * force + Vector3::from(holding);
        let a = &self.robot.actuator;
        let e = &self.robot.electronics;
        let pwm_max = f64::from(e.pwm_max);
        self.theta_target = self.last.theta;
        let pwm = [0, 1, 2].map(|i| {
            let volts = torque[i] / self.robot.torque_constant(i) * a.resistance;
            let duty = (volts / e.supply_voltage * pwm_max).round();
            if duty.is_finite() {
                duty.clamp(-pwm_max, pwm_max) as i16
            } else {
                0
            }
        });
        ActuatorCommand { pwm }
    }
}
