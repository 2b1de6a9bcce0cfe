//! What a joint is doing, as the joint loops (and the supervisor around them) report it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// What a joint is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum JointStatus {
    /// Following its target.
    #[default]
    Tracking,
    /// Paused by the current limit: yielding to an external force.
    Limiting,
    /// Output at the PWM or current limit of the driver.
    Saturated,
    /// Unpowered by the e-stop.
    Estop,
    /// Unpowered after a driver fault.
    Fault,
}
