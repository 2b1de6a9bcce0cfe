//! Faults: why the supervisor unpowered the robot and latched, as a kind a program can act on and a
//! message a person can read.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::driver::{BoardFault, DriverError, Measurement, Startup};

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
    /// No telemetry from the board within the link timeout; the driver is reconnecting.
    LinkTimeout,
    /// The serial port went away (unplugged); the driver is reopening it.
    LinkLost,
    /// A flood of corrupt frames from the board.
    CorruptFrames,
    /// The board speaks another version of the link protocol.
    VersionMismatch,
    /// The board's watchdog: it heard nothing valid from the server in time and unpowered.
    BoardWatchdog,
    /// The board measured a joint's current beyond its overcurrent limit.
    BoardOvercurrent,
    /// The board's hardware e-stop input.
    BoardEstop,
    /// The board's 1 kHz tick overran, or its UART lost a byte.
    BoardOverrun,
    /// The board saw an impossible encoder step on a joint.
    BoardEncoder,
    /// A current sensor on the board read 0 or full scale.
    BoardAdc,
    /// The board reset while running: its encoders must be homed again.
    BoardReset,
    /// The current sensors' calibration at rest failed.
    Calibration,
    /// Homing failed.
    Homing,
    /// The plausibility monitor: an encoder's count moved as no torque can move the joint, or
    /// stood still while the joint was driven.
    PlausibilityEncoder,
    /// The plausibility monitor: a measured current the coil electrics cannot give for the duty
    /// (coil open, bridge saturated, current sensor stuck or drifting).
    PlausibilityCurrent,
    /// The plausibility monitor: at rest, one joint's current off the static model alone (a
    /// broken spring).
    PlausibilitySpring,
}

impl FaultKind {
    /// Every kind.
    pub const ALL: [FaultKind; 21] = [
        FaultKind::DriverTimeout,
        FaultKind::DriverLink,
        FaultKind::DriverProtocol,
        FaultKind::DriverUnsupported,
        FaultKind::NonFiniteMeasurement,
        FaultKind::LinkTimeout,
        FaultKind::LinkLost,
        FaultKind::CorruptFrames,
        FaultKind::VersionMismatch,
        FaultKind::BoardWatchdog,
        FaultKind::BoardOvercurrent,
        FaultKind::BoardEstop,
        FaultKind::BoardOverrun,
        FaultKind::BoardEncoder,
        FaultKind::BoardAdc,
        FaultKind::BoardReset,
        FaultKind::Calibration,
        FaultKind::Homing,
        FaultKind::PlausibilityEncoder,
        FaultKind::PlausibilityCurrent,
        FaultKind::PlausibilitySpring,
    ];

    /// The kind's name in the API.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::DriverTimeout => "driver_timeout",
            FaultKind::DriverLink => "driver_link",
            FaultKind::DriverProtocol => "driver_protocol",
            FaultKind::DriverUnsupported => "driver_unsupported",
            FaultKind::NonFiniteMeasurement => "non_finite_measurement",
            FaultKind::LinkTimeout => "link_timeout",
            FaultKind::LinkLost => "link_lost",
            FaultKind::CorruptFrames => "corrupt_frames",
            FaultKind::VersionMismatch => "version_mismatch",
            FaultKind::BoardWatchdog => "board_watchdog",
            FaultKind::BoardOvercurrent => "board_overcurrent",
            FaultKind::BoardEstop => "board_estop",
            FaultKind::BoardOverrun => "board_overrun",
            FaultKind::BoardEncoder => "board_encoder",
            FaultKind::BoardAdc => "board_adc",
            FaultKind::BoardReset => "board_reset",
            FaultKind::Calibration => "calibration",
            FaultKind::Homing => "homing",
            FaultKind::PlausibilityEncoder => "plausibility_encoder",
            FaultKind::PlausibilityCurrent => "plausibility_current",
            FaultKind::PlausibilitySpring => "plausibility_spring",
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
        let (kind, joint) = match e {
            DriverError::Timeout { .. } => (FaultKind::DriverTimeout, None),
            DriverError::Link { .. } => (FaultKind::DriverLink, None),
            DriverError::Protocol { .. } => (FaultKind::DriverProtocol, None),
            DriverError::Unsupported { .. } => (FaultKind::DriverUnsupported, None),
            DriverError::LinkTimeout { .. } => (FaultKind::LinkTimeout, None),
            DriverError::LinkLost { .. } => (FaultKind::LinkLost, None),
            DriverError::CorruptFlood { .. } => (FaultKind::CorruptFrames, None),
            DriverError::VersionMismatch { .. } => (FaultKind::VersionMismatch, None),
            DriverError::Board { fault, joint, .. } => {
                let kind = match fault {
                    BoardFault::Watchdog => FaultKind::BoardWatchdog,
                    BoardFault::Overcurrent => FaultKind::BoardOvercurrent,
                    BoardFault::Estop => FaultKind::BoardEstop,
                    BoardFault::Overrun => FaultKind::BoardOverrun,
                    BoardFault::Encoder => FaultKind::BoardEncoder,
                    BoardFault::Adc => FaultKind::BoardAdc,
                    BoardFault::Reset => FaultKind::BoardReset,
                };
                (kind, *joint)
            }
            DriverError::Startup { step, joint, .. } => {
                let kind = match step {
                    Startup::Calibrating => FaultKind::Calibration,
                    Startup::Homing => FaultKind::Homing,
                    Startup::Handshake | Startup::Ready => FaultKind::DriverProtocol,
                };
                (kind, *joint)
            }
        };
        Self {
            kind,
            joint,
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
        for kind in FaultKind::ALL {
            assert_eq!(
                serde_json::to_value(kind).expect("kind"),
                serde_json::json!(kind.name())
            );
        }
    }
}
