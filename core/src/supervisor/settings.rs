//! Applying the commands that change how the robot is controlled: the current limit, the gains and
//! the wall. Every range is checked before anything changes.

use nalgebra::Vector3;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::Supervisor;
use super::command::{CommandError, check};
use crate::control::Compliance;
use crate::control::haptics::{ForceCommand, Wall};
use crate::driver::{Driver, LoopSettings};
use crate::limits::{self, Field};
use crate::robot::PidForm;

/// Set the current limit (`POST /api/compliance`, `{"type": "compliance"}`). Missing fields stay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComplianceRequest {
    /// On or off.
    #[serde(default)]
    pub enabled: Option<bool>,
    /// Margin, A.
    #[serde(default)]
    pub margin: Option<f64>,
}

impl ComplianceRequest {
    /// The numbers given, with their ranges.
    pub fn numeric_fields(&self) -> Vec<Field> {
        self.margin
            .map(|v| limits::COMPLIANCE_MARGIN.field("margin", v))
            .into_iter()
            .collect()
    }
}

/// Set joint PID gains, PWM counts per encoder count (`POST /api/gains`, `{"type": "gains"}`).
/// `joint` picks one joint (0-2); without it every joint. Missing fields stay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GainsRequest {
    /// Which joint, 0-2; all when missing.
    #[serde(default)]
    pub joint: Option<usize>,
    /// PWM/count.
    #[serde(default)]
    pub kp: Option<f64>,
    /// PWM/(count·s).
    #[serde(default)]
    pub ki: Option<f64>,
    /// PWM·s/count.
    #[serde(default)]
    pub kd: Option<f64>,
    /// Counts (eq. 12), for every joint.
    #[serde(default)]
    pub dead_band: Option<u32>,
    /// Static-model feedforward on or off, for every joint.
    #[serde(default)]
    pub feedforward: Option<bool>,
    /// Eq. 11 as derived (`restored`) or as printed (`as_printed`), for every joint.
    #[serde(default)]
    pub pid_form: Option<PidForm>,
}

impl GainsRequest {
    /// The numbers given, with their ranges.
    pub fn numeric_fields(&self) -> Vec<Field> {
        [
            self.joint.map(|j| limits::JOINT.field("joint", j as f64)),
            self.kp.map(|v| limits::KP.field("kp", v)),
            self.ki.map(|v| limits::KI.field("ki", v)),
            self.kd.map(|v| limits::KD.field("kd", v)),
            self.dead_band
                .map(|b| limits::DEAD_BAND.field("dead_band", f64::from(b))),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

/// Set the virtual wall (`POST /api/wall`, `{"type": "wall"}`). Missing numbers stay as they were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct WallRequest {
    /// On or off.
    pub enabled: bool,
    /// Height of the surface, m.
    #[serde(default)]
    pub z: Option<f64>,
    /// N/m.
    #[serde(default)]
    pub stiffness: Option<f64>,
    /// N·s/m.
    #[serde(default)]
    pub damping: Option<f64>,
    /// kg.
    #[serde(default)]
    pub inertia: Option<f64>,
}

impl WallRequest {
    /// The numbers given, with their ranges (the robot narrows the height and the spring-damper).
    pub fn numeric_fields(&self) -> Vec<Field> {
        [
            self.z.map(|v| limits::POSITION.field("z", v)),
            self.stiffness
                .map(|v| limits::VIRTUAL_STIFFNESS.field("stiffness", v)),
            self.damping
                .map(|v| limits::VIRTUAL_DAMPING.field("damping", v)),
            self.inertia
                .map(|v| limits::WALL_INERTIA.field("inertia", v)),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

impl Supervisor {
    /// Current the static model expects to hold the platform at `p` (zero where it cannot say).
    pub(super) fn expected_at(&self, p: &Vector3<f64>) -> [f64; 3] {
        self.statics
            .at_position(p)
            .map_or([0.0; 3], |s| s.map(|j| j.current))
    }

    pub(super) fn set_compliance(
        &mut self,
        request: &ComplianceRequest,
        driver: &mut dyn Driver,
    ) -> Result<(), CommandError> {
        let now = self.loops.compliance();
        let margin =
            check(limits::COMPLIANCE_MARGIN.field("margin", request.margin.unwrap_or(now.margin)))?;
        let compliance = Compliance {
            enabled: request.enabled.unwrap_or(now.enabled),
            margin,
        };
        self.configure_driver(
            &LoopSettings {
                compliance,
                ..self.loop_settings()
            },
            driver,
        )?;
        self.loops.set_compliance(compliance);
        Ok(())
    }

    pub(super) fn set_gains(
        &mut self,
        request: &GainsRequest,
        driver: &mut dyn Driver,
    ) -> Result<(), CommandError> {
        let joints: Vec<usize> = match request.joint {
            Some(j) => {
                check(limits::JOINT.field("joint", j as f64))?;
                vec![j]
            }
            None => vec![0, 1, 2],
        };
        let mut control = *self.loops.control();
        for &j in &joints {
            if let Some(kp) = request.kp {
                control.kp[j] = check(limits::KP.field("kp", kp))?;
            }
            if let Some(ki) = request.ki {
                control.ki[j] = check(limits::KI.field("ki", ki))?;
            }
            if let Some(kd) = request.kd {
                control.kd[j] = check(limits::KD.field("kd", kd))?;
            }
        }
        if let Some(band) = request.dead_band {
            check(limits::DEAD_BAND.field("dead_band", f64::from(band)))?;
            control.dead_band = band;
        }
        if let Some(ff) = request.feedforward {
            control.feedforward = ff;
        }
        if let Some(form) = request.pid_form {
            control.pid_form = form;
        }
        self.configure_driver(
            &LoopSettings {
                control,
                ..self.loop_settings()
            },
            driver,
        )?;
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

    /// The device damping the virtual wall's passivity bound may spend, N·s/m: the device's own
    /// ([`Self::device_damping`]) divided by 1 + K_f where an impedance inner force loop of gain K_f
    /// is closed on a force sensor. That loop scales everything the actuators render, the wall's
    /// stiffness and damping both, by 1 + K_f (F_cmd = (1 + K_f) F_des + ...), so the bound
    /// b > (1 + K_f)(K T / 2 + |B|) is the plain one on b / (1 + K_f). Admittance and position mode
    /// are held to it too: one guard for the wall in every mode.
    pub fn passive_damping(&self) -> f64 {
        self.device_damping / (1.0 + self.inner_force_gain())
    }

    /// The largest wall (or impedance) stiffness accepted with virtual damping `damping`, N/m.
    pub fn stiffness_limit(&self, damping: f64) -> f64 {
        crate::control::haptics::passive_stiffness_limit(
            self.passive_damping(),
            damping,
            self.period,
            super::WALL_SAFETY,
        )
    }

    /// K_f of the impedance inner force loop, where there is a force sensor to close it on.
    fn inner_force_gain(&self) -> f64 {
        if self.robot.force_sensor.enabled {
            self.impedance.force_gain
        } else {
            0.0
        }
    }

    /// The impedance loop's forces of the last cycle, N: desired (virtual spring-damper and wall),
    /// displayed (the force sensor's reading, as the hand feels it) and commanded. `None` outside
    /// impedance mode.
    pub fn force_command(&self) -> Option<ForceCommand> {
        self.force_command
    }

    /// A virtual spring-damper (the impedance law's or the wall's) checked against the stability
    /// guard (docs/CONTROL.md): damping up to 0.9 of the device's own (the passivity bound leaves
    /// no stiffness at all as it nears the device's), then stiffness up to the bound for that damping.
    pub(super) fn passive_spring_damper(
        &self,
        stiffness: f64,
        damping: f64,
    ) -> Result<(f64, f64), CommandError> {
        let damping = check(
            limits::VIRTUAL_DAMPING
                .at_most(0.9 * self.passive_damping())
                .field("damping", damping),
        )?;
        let k_max = self.stiffness_limit(damping);
        let stiffness = check(
            limits::VIRTUAL_STIFFNESS
                .at_most(k_max)
                .field("stiffness", stiffness),
        )?;
        Ok((stiffness, damping))
    }

    pub(super) fn set_wall(&mut self, request: &WallRequest) -> Result<(), CommandError> {
        let (z_min, z_max) = self.wall_range();
        let heights = limits::Limit::new(z_min, z_max, "m");
        let z = check(heights.field("z", request.z.unwrap_or(self.wall.z)))?;
        let (stiffness, damping) = self.passive_spring_damper(
            request.stiffness.unwrap_or(self.wall.stiffness),
            request.damping.unwrap_or(self.wall.damping),
        )?;
        let inertia = check(
            limits::WALL_INERTIA.field("inertia", request.inertia.unwrap_or(self.wall.inertia)),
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
}
