//! What the setpoint is following, as the state reports it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// What leads the setpoint in position mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum TrajectoryKind {
    /// Nothing: the setpoint heads for the target (or rests on it).
    #[default]
    None,
    /// A horizontal circle.
    Circle,
    /// Straight lines through waypoints (a line, and going home, are one waypoint).
    Waypoints,
    /// A continuous jog at a commanded velocity.
    Velocity,
}

impl TrajectoryKind {
    /// The kind's name in the API.
    pub fn name(self) -> &'static str {
        match self {
            TrajectoryKind::None => "none",
            TrajectoryKind::Circle => "circle",
            TrajectoryKind::Waypoints => "waypoints",
            TrajectoryKind::Velocity => "velocity",
        }
    }
}

impl std::fmt::Display for TrajectoryKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The trajectory being followed.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct TrajectoryState {
    /// Which kind.
    pub kind: TrajectoryKind,
    /// Seconds since it started.
    pub elapsed: f64,
    /// How far along, 0 to 1; absent for what has no end (a circle until stopped, a continuous
    /// jog, nothing).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_serialise_as_their_names() {
        for kind in [
            TrajectoryKind::None,
            TrajectoryKind::Circle,
            TrajectoryKind::Waypoints,
            TrajectoryKind::Velocity,
        ] {
            assert_eq!(
                serde_json::to_value(kind).expect("kind"),
                serde_json::json!(kind.name())
            );
        }
    }
}
