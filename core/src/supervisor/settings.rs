//! Applying the commands that change how the robot is controlled: mode, current limit, gains, wall and
//! trajectories. Every range is checked before anything changes.

use nalgebra::Vector3;

use super::command::{CommandError, in_range};
use super::{Motion, Supervisor};
use crate::control::haptics::{Admittance, Wall};
use crate::motion::{Path, Trajectory};
use crate::protocol::{
    ComplianceRequest, GainsRequest, Mode, ModeRequest, TrajectoryRequest, WallRequest,
};

/// Spacing of the points a path is checked at against the workspace, m.
const PATH_CHECK_STEP: f64 = 0.25e-3;

impl Supervisor {
    pub(super) fn set_mode(&mut self, request: &ModeRequest) -> Result<(), CommandError> {
        self.require_armed()?;
        let here = self
            .kinematics
            .clamp_towards(&self.home, &self.ee)
            .map_err(CommandError::Unreachable)?
            .p;
        match request.mode {
            Mode::Position => {
                if request.mass.is_some()
                    || request.damping.is_some()
                    || request.stiffness.is_some()
                {
                    return Err(CommandError::Unsupported(
                        "position mode takes no mass, damping or stiffness".into(),
                    ));
                }
                if self.mode != Mode::Position {
                    self.target = here;
                    self.shaper.hold_at(here);
                    self.motion = Motion::ToTarget;
                    self.loops.adopt(self.command.pwm, self.expected_at(&here));
                }
            }
            Mode::Admittance => {
                if request.stiffness.is_some() {
                    return Err(CommandError::Unsupported(
                        "admittance mode takes mass and damping, not stiffness".into(),
                    ));
                }
                if self.last.force.is_none() {
                    return Err(CommandError::Unsupported(
                        "admittance mode needs a force sensor on the platform, and this robot has none".into(),
                    ));
                }
                let mass = in_range(
                    "mass",
                    request.mass.unwrap_or(self.admittance.mass),
                    0.05,
                    20.0,
                    "kg",
                )?;
                let damping = in_range(
                    "damping",
                    request.damping.unwrap_or(self.admittance.damping),
                    5.0,
                    5000.0,
                    "N·s/m",
                )?;
                if self.mode != Mode::Admittance {
                    self.admittance = Admittance::new(mass, damping, here);
                    self.shaper.hold_at(here);
                    self.loops.adopt(self.command.pwm, self.expected_at(&here));
                } else {
                    self.admittance.mass = mass;
                    self.admittance.damping = damping;
                }
            }
            Mode::Impedance => {
                if request.mass.is_some() {
                    return Err(CommandError::Unsupported(
                        "impedance mode takes stiffness and damping, not mass".into(),
                    ));
                }
                let (stiffness, damping) = self.passive_spring_damper(
                    request.stiffness.unwrap_or(self.impedance.stiffness),
                    request.damping.unwrap_or(self.impedance.damping),
                )?;
                self.impedance.stiffness = stiffness;
                self.impedance.damping = damping;
                if self.mode != Mode::Impedance {
                    self.impedance.anchor = self.ee;
                }
            }
        }
        self.mode = request.mode;
        Ok(())
    }

    /// Current the static model expects to hold the platform at `p` (zero where it cannot say).
    fn expected_at(&self, p: &Vector3<f64>) -> [f64; 3] {
        self.statics
            .at_position(p)
            .map_or([0.0; 3], |s| s.map(|j| j.current))
    }

    pub(super) fn set_compliance(
        &mut self,
        request: &ComplianceRequest,
    ) -> Result<(), CommandError> {
        let (enabled, margin) = self.loops.compliance();
        let margin = in_range("margin", request.margin.unwrap_or(margin), 0.05, 3.0, "A")?;
        self.loops
            .set_compliance(request.enabled.unwrap_or(enabled), margin);
        Ok(())
    }

    pub(super) fn set_gains(&mut self, request: &GainsRequest) -> Result<(), CommandError> {
        let joints: Vec<usize> = match request.joint {
            Some(j) if j < 3 => vec![j],
            Some(j) => {
                return Err(CommandError::OutOfRange {
                    field: "joint",
                    value: j as f64,
                    min: 0.0,
                    max: 2.0,
                    unit: "",
                });
            }
            None => vec![0, 1, 2],
        };
        let mut control = *self.loops.control();
        for &j in &joints {
            if let Some(kp) = request.kp {
                control.kp[j] = in_range("kp", kp, 0.0, 100.0, "PWM/count")?;
            }
            if let Some(ki) = request.ki {
                control.ki[j] = in_range("ki", ki, 0.0, 5000.0, "PWM/(count·s)")?;
            }
            if let Some(kd) = request.kd {
                control.kd[j] = in_range("kd", kd, 0.0, 5.0, "PWM·s/count")?;
            }
        }
        if let Some(band) = request.dead_band {
            control.dead_band = in_range("dead_band", f64::from(band), 0.0, 50.0, "counts")? as u32;
        }
        if let Some(ff) = request.feedforward {
            control.feedforward = ff;
        }
        self.loops.set_control(control);
        Ok(())
    }

    /// Heights the wall may be put at: the platform's range along the axis, m.
    pub fn wall_range(&self) -> (f64, f64) {
        let [lo, hi] = self.robot.geometry.joint_range;
        let z = |t: f64| {
            self.kinematics
                .forward(&[t; 3])
                .map_or(self.home.z, |p| p.p.z)
        };
        (z(lo), z(hi))
    }

    /// A virtual spring-damper (the impedance law's or the wall's) checked against the stability
    /// guard (docs/CONTROL.md): damping up to 0.9 of the device's own (the passivity bound leaves
    /// no stiffness at all as it nears the device's), then stiffness up to the bound for that damping.
    fn passive_spring_damper(
        &self,
        stiffness: f64,
        damping: f64,
    ) -> Result<(f64, f64), CommandError> {
        let damping = in_range("damping", damping, 0.0, 0.9 * self.device_damping, "N·s/m")?;
        let k_max = self.stiffness_limit(damping);
        let stiffness = in_range("stiffness", stiffness, 0.0, k_max, "N/m")?;
        Ok((stiffness, damping))
    }

    pub(super) fn set_wall(&mut self, request: &WallRequest) -> Result<(), CommandError> {
        let (z_min, z_max) = self.wall_range();
        let z = in_range("z", request.z.unwrap_or(self.wall.z), z_min, z_max, "m")?;
        let (stiffness, damping) = self.passive_spring_damper(
            request.stiffness.unwrap_or(self.wall.stiffness),
            request.damping.unwrap_or(self.wall.damping),
        )?;
        let inertia = in_range(
            "inertia",
            request.inertia.unwrap_or(self.wall.inertia),
            0.0,
            2.0,
            "kg",
        )?;
        self.wall = Wall {
            enabled: request.enabled,
            z,
            stiffness,
            damping,
            inertia,
        };
        Ok(())
    }

    pub(super) fn start_trajectory(
        &mut self,
        request: &TrajectoryRequest,
    ) -> Result<(), CommandError> {
        let max_speed = self.robot.motion.max_speed;
        let speed =
            |s: Option<f64>| in_range("speed", s.unwrap_or(max_speed), 1e-4, max_speed, "m/s");
        let path = match request {
            TrajectoryRequest::Stop => {
                self.stop_setpoint();
                return Ok(());
            }
            TrajectoryRequest::Circle {
                center,
                radius,
                period,
                revolutions,
            } => Path::Circle {
                centre: center.map_or(self.home, Vector3::from),
                radius: in_range("radius", *radius, 1e-4, 0.02, "m")?,
                period: in_range("period", *period, 0.5, 120.0, "s")?,
                revolutions: revolutions
                    .map(|r| in_range("revolutions", r, 0.01, 10_000.0, ""))
                    .transpose()?,
            },
            TrajectoryRequest::Line { to, speed: s } => Path::Waypoints {
                points: vec![Vector3::from(*to)],
                speed: speed(*s)?,
            },
            TrajectoryRequest::Waypoints { points, speed: s } => {
                if points.is_empty() || points.len() > 1000 {
                    return Err(CommandError::OutOfRange {
                        field: "points",
                        value: points.len() as f64,
                        min: 1.0,
                        max: 1000.0,
                        unit: "points",
                    });
                }
                Path::Waypoints {
                    points: points.iter().copied().map(Vector3::from).collect(),
                    speed: speed(*s)?,
                }
            }
            TrajectoryRequest::Home { speed: s } => Path::Waypoints {
                points: vec![self.home],
                speed: speed(*s)?,
            },
        };
        // The whole path, including the approach from where the setpoint is, must be reachable.
        for p in path.samples(&self.shaper.position(), PATH_CHECK_STEP) {
            self.kinematics
                .inverse(&p)
                .map_err(CommandError::Unreachable)?;
        }
        self.motion = Motion::Path(Trajectory::new(path));
        Ok(())
    }
}
