//! What the joint loops are set to: the current limit and the PID gains, as the loops report them.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::robot::{Control, PidForm};

/// The current limit's settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Compliance {
    /// On or off.
    pub enabled: bool,
    /// A joint whose measured current leaves expected ± margin pauses, A.
    pub margin: f64,
}

/// The joint PIDs' gains (the VCA paper's eq. 11), PWM counts per encoder count.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Gains {
    /// PWM/count, per joint.
    pub kp: [f64; 3],
    /// PWM/(count·s), per joint.
    pub ki: [f64; 3],
    /// PWM·s/count, per joint.
    pub kd: [f64; 3],
    /// Eq. 12's threshold, counts.
    pub dead_band: u32,
    /// Static-model feedforward on.
    pub feedforward: bool,
    /// Which reading of eq. 11 runs.
    #[serde(default)]
    pub pid_form: PidForm,
}

impl From<&Control> for Gains {
    fn from(c: &Control) -> Self {
        Self {
            kp: c.kp,
            ki: c.ki,
            kd: c.kd,
            dead_band: c.dead_band,
            feedforward: c.feedforward,
            pid_form: c.pid_form,
        }
    }
}
