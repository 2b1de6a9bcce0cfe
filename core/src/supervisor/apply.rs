//! Applying commands between cycles: the one entry point ([`Supervisor::apply`]), what each command
//! requires first (armed, position mode, a fault gone), and the target, hold and stop it leaves.

use nalgebra::Vector3;

use super::{Command, CommandError, Mode, Motion, Outcome, Supervisor, check};
use crate::driver::{Driver, Startup};

impl Supervisor {
    /// Applies a command between cycles; `driver` is the robot the loop drives (a push and a
    /// simulated fault go to its [`SimControls`](crate::driver::SimControls), the e-stop and new
    /// loop settings to the driver itself). Every number is checked first
    /// ([`Command::check_numbers`]). On error nothing changed.
    pub fn apply(
        &mut self,
        command: Command,
        driver: &mut dyn Driver,
    ) -> Result<Outcome, CommandError> {
        command.check_numbers()?;
        self.sync_driver(driver);
        let mut clamped = false;
        match command {
            Command::Estop => {
                self.estop = true;
                self.loops.reset();
                // The board stops its coils now, not at the next cycle's zero. Should the link be
                // down, the zero demands that follow and the board's own watchdog still stop it.
                let _ = driver.estop();
            }
            Command::Reset => {
                self.require_fault_gone(driver)?;
                self.reset()?;
            }
            Command::Push(force) => {
                self.sim_controls(driver, "push the platform")?
                    .set_external_force(force.into());
                self.force_ext = force;
            }
            Command::Home => {
                self.require_position("home")?;
                self.set_target(self.home)?;
            }
            Command::Target(p) => {
                self.require_position("target")?;
                self.set_target(p)?;
            }
            Command::Jog(delta) => {
                self.require_position("jog")?;
                let moved = self
                    .kinematics
                    .clamp_towards(&self.target, &(self.target + delta))
                    .map_err(CommandError::Unreachable)?;
                clamped = moved.clamped;
                self.set_target(moved.p)?;
            }
            Command::JogVelocity(v) => {
                self.require_position("jog_velocity")?;
                let max = self.robot.motion.max_speed;
                check(crate::limits::Limit::new(0.0, max, "m/s").field("speed", v.norm()))?;
                self.motion = Motion::Velocity {
                    velocity: v,
                    refreshed: self.t,
                };
            }
            Command::Trajectory(request) => {
                self.require_position("trajectory")?;
                self.start_trajectory(&request)?;
            }
            Command::PlannedTrajectory(planned) => {
                self.require_position("trajectory")?;
                self.start_planned(planned)?;
            }
            Command::Hold => self.hold(),
            Command::Fault(fault) => self.sim_controls(driver, "act out faults")?.act_out(fault),
            Command::Inject(fault) => self.sim_controls(driver, "act out faults")?.inject(fault),
            Command::ClearFaults(filter) => {
                self.sim_controls(driver, "act out faults")?.clear(&filter);
            }
            Command::Mode(request) => self.set_mode(&request)?,
            Command::Compliance(request) => self.set_compliance(&request, driver)?,
            Command::Gains(request) => self.set_gains(&request, driver)?,
            Command::Wall(request) => self.set_wall(&request)?,
        }
        Ok(Outcome {
            target: self.target,
            clamped,
        })
    }

    /// The simulator's extras, or a refusal naming the driver that has none.
    pub(super) fn sim_controls<'d>(
        &self,
        driver: &'d mut dyn Driver,
        what: &str,
    ) -> Result<&'d mut dyn crate::driver::SimControls, CommandError> {
        let kind = self.driver_info().kind;
        driver.sim().ok_or_else(|| {
            CommandError::Unsupported(format!(
                "the {} driver cannot {what}: only the simulator can (a real robot is pushed by \
                 hand and fails by itself; on the board emulator, type `push FX FY FZ`, or \
                 `stall MS`, `unplug`, `corrupt P` for link faults, into its stdin)",
                kind.name()
            ))
        })
    }

    pub(super) fn require_armed(&self) -> Result<(), CommandError> {
        if self.startup != Startup::Ready {
            return Err(CommandError::StartingUp { step: self.startup });
        }
        if self.estop {
            return Err(CommandError::EstopLatched);
        }
        if let Some(fault) = &self.fault {
            return Err(CommandError::Faulted {
                fault: fault.clone(),
            });
        }
        Ok(())
    }

    pub(super) fn require_position(&self, command: &'static str) -> Result<(), CommandError> {
        self.require_armed()?;
        if self.mode != Mode::Position {
            return Err(CommandError::WrongMode {
                command,
                needs: Mode::Position,
                mode: self.mode,
            });
        }
        Ok(())
    }

    /// Sets a target after checking it; on error the old target stays. Any trajectory or continuous
    /// jog ends: the setpoint heads for the new target.
    pub(super) fn set_target(&mut self, p: Vector3<f64>) -> Result<(), CommandError> {
        self.kinematics
            .inverse(&p)
            .map_err(CommandError::Unreachable)?;
        self.target = p;
        self.motion = Motion::ToTarget;
        Ok(())
    }

    /// A latched fault may be reset only once it is gone: the simulator acts out no injected
    /// fault, and the plausibility monitor has not seen one for 50 ms.
    pub(super) fn require_fault_gone(&self, driver: &mut dyn Driver) -> Result<(), CommandError> {
        if self.fault.is_none() {
            return Ok(());
        }
        if let Some(sim) = driver.sim() {
            let injected = sim.injected();
            if let Some(f) = injected.first() {
                return Err(CommandError::FaultPresent {
                    what: format!(
                        "the simulator still acts out {} injected fault(s), {:?} first",
                        injected.len(),
                        f.kind()
                    ),
                });
            }
        }
        if self.plausibility.still_seen() {
            return Err(CommandError::FaultPresent {
                what: "the plausibility monitor still sees it".into(),
            });
        }
        Ok(())
    }

    /// Clears the latches and holds where the robot is, in position mode.
    pub(super) fn reset(&mut self) -> Result<(), CommandError> {
        if self.estop || self.fault.is_some() {
            let hold = self
                .kinematics
                .clamp_towards(&self.home, &self.ee)
                .map_err(CommandError::Unreachable)?;
            self.estop = false;
            self.fault = None;
            self.loops.reset();
            self.plausibility.restart();
            self.mode = Mode::Position;
            self.target = hold.p;
            self.shaper.hold_at(hold.p);
            self.motion = Motion::ToTarget;
        }
        Ok(())
    }

    /// Stops any motion and holds: trajectories and continuous jogs end, the setpoint brakes to a stop
    /// where it is, and a haptic mode gives way to position mode holding the platform where it is.
    pub(super) fn hold(&mut self) {
        if self.mode != Mode::Position {
            let here = self
                .kinematics
                .clamp_towards(&self.home, &self.ee)
                .map_or(self.home, |c| c.p);
            self.target = here;
            self.shaper.hold_at(here);
            self.loops.adopt(
                self.test_signal.without(self.command.pwm),
                self.statics
                    .at_position(&here)
                    .map_or([0.0; 3], |s| s.map(|j| j.current)),
            );
            self.mode = Mode::Position;
        } else {
            self.stop_setpoint();
        }
        self.motion = Motion::ToTarget;
    }

    /// Ends any motion: the target becomes the setpoint's stopping point along its present velocity
    /// (within the acceleration limit), on the workspace.
    pub(super) fn stop_setpoint(&mut self) {
        let here = self.shaper.position();
        let v = self.shaper.velocity();
        let stop = here + v * (v.norm() / (2.0 * self.robot.motion.max_acceleration));
        self.target = self
            .kinematics
            .clamp_towards(&here, &stop)
            .map_or(here, |c| c.p);
        self.motion = Motion::ToTarget;
    }
}
