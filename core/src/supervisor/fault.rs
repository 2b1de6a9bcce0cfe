//! Faults: why the supervisor unpowered the robot and latched, as a kind a program can act on and a
//! message a person can read.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::driver::{DriverError, Measurement};

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum FaultKind {
    /// The driver did not answer in time (a silent link, a pulled cable).
    DriverTimeout,
    /// The link to the hardware failed.
    DriverLink,
    /// The hardware answered with something the driver does not understand.
    DriverProtocol,
    /// The driver refused to read or write at all.
    DriverUnsupported,
    /// The driver reported a NaN or infinite measurement.
    NonFiniteMeasurement,
}

impl FaultKind {
    /// The kind's name in the API.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::DriverTimeout => "driver_timeout",
            FaultKind::DriverLink => "driver_link",
            FaultKind::DriverProtocol => "driver_protocol",
            FaultKind::DriverUnsupported => "driver_unsupported",
            FaultKind::NonFiniteMeasurement => "non_finite_measurement",
        }
    }
}

impl std::fmt::Display for FaultKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A latched fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Fault {
    /// What went wrong.
    pub kind: FaultKind,
    /// The joint concerned (0-2), where the fault is one joint's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<usize>,
    /// For people.
    pub message: String,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl From<&DriverError> for Fault {
    fn from(e: &DriverError) -> Self {
        let kind = match e {
            DriverError::Timeout { .. } => FaultKind::DriverTimeout,
            DriverError::Link { .. } => FaultKind::DriverLink,
            DriverError::Protocol { .. } => FaultKind::DriverProtocol,
            DriverError::Unsupported { .. } => FaultKind::DriverUnsupported,
        };
        Self {
            kind,
            joint: None,
            message: e.to_string(),
        }
    }
}

impl Fault {
    /// The fault for a measurement with a non-finite number, naming the first joint (or the force
    /// sensor) that reported one; `None` when every number is finite.
    pub fn non_finite(m: &Measurement) -> Option<Self> {
        let joint = (0..3).find(|&i| !(m.theta[i].is_finite() && m.current[i].is_finite()));
        let force = m.force.is_some_and(|f| f.iter().any(|v| !v.is_finite()));
        let message = match joint {
            Some(i) => format!(
                "driver reported a non-finite measurement on joint {i} (θ1 {} rad, current {} A)",
                m.theta[i], m.current[i]
            ),
            None if force => "driver reported a non-finite force sensor reading".to_owned(),
            None => return None,
        };
        Some(Self {
            kind: FaultKind::NonFiniteMeasurement,
            joint,
            message,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_serialise_with_a_snake_case_kind_and_an_optional_joint() {
        let m = Measurement {
            current: [0.0, f64::NAN, 0.0],
            ..Measurement::default()
        };
        let fault = Fault::non_finite(&m).expect("a fault");
        let v = serde_json::to_value(&fault).expect("json");
        assert_eq!(v["kind"], "non_finite_measurement");
        assert_eq!(v["joint"], 1);
        assert!(v["message"].as_str().is_some_and(|s| s.contains("joint 1")));
        let timeout = Fault::from(&DriverError::Timeout { after_ms: 5 });
        let v = serde_json::to_value(&timeout).expect("json");
        assert_eq!(v["kind"], "driver_timeout");
        assert!(v.get("joint").is_none());
        assert_eq!(Fault::non_finite(&Measurement::default()), None);
        for kind in [
            FaultKind::DriverTimeout,
            FaultKind::DriverLink,
            FaultKind::DriverProtocol,
            FaultKind::DriverUnsupported,
            FaultKind::NonFiniteMeasurement,
        ] {
            assert_eq!(
                serde_json::to_value(kind).expect("kind"),
                serde_json::json!(kind.name())
            );
        }
    }
}
