//! Faults a simulator can be told to act out, each where it happens on the bench: at an encoder, at
//! a current sensor, in a leg's spring, in a coil, in an H-bridge, on the link. `POST /api/faults`
//! and the WebSocket's `{"type": "inject_fault"}` carry one ([`InjectedFault`]); `DELETE
//! /api/faults` and `{"type": "clear_faults"}` a [`FaultFilter`]. The supervisor's plausibility
//! monitor ([`crate::supervisor::plausibility`]) is what must notice them; docs/FAULTS.md lists
//! each with the check that catches it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::{self, Field, Limit};

/// The largest encoder jump accepted, counts (a full turn at ×4 decoding of a 2000-PPR encoder).
pub const MAX_JUMP_COUNTS: f64 = 8000.0;
/// The fastest current-sensor drift accepted, A/s.
pub const MAX_DRIFT: f64 = 100.0;

const JUMP: Limit = Limit::new(-MAX_JUMP_COUNTS, MAX_JUMP_COUNTS, "counts");
const DRIFT: Limit = Limit::new(-MAX_DRIFT, MAX_DRIFT, "A/s");

/// One fault to act out, `{"kind": ..., "joint": 0-2, ...}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InjectedFault {
    /// The joint's encoder count freezes at the value it last reported.
    EncoderStuck {
        /// The joint, 0-2.
        joint: usize,
    },
    /// The joint's encoder count jumps by `counts` and counts on from there (a lost or spurious
    /// quadrature edge burst).
    EncoderJump {
        /// The joint, 0-2.
        joint: usize,
        /// The jump, counts (signed).
        counts: i32,
    },
    /// The joint's current sensor reading (its ADC count) freezes at the value it last reported.
    CurrentSensorStuck {
        /// The joint, 0-2.
        joint: usize,
    },
    /// The joint's current sensor gains an offset growing at `amps_per_s` (a Hall sensor's zero
    /// drifting as it heats).
    CurrentSensorDrift {
        /// The joint, 0-2.
        joint: usize,
        /// How fast the offset grows, A/s (signed).
        amps_per_s: f64,
    },
    /// The leg's spring breaks: it pulls no more.
    SpringBroken {
        /// The joint, 0-2.
        joint: usize,
    },
    /// The actuator's coil goes open circuit: no current flows, so no torque.
    CoilOpen {
        /// The joint, 0-2.
        joint: usize,
    },
    /// The actuator's H-bridge drives full duty whatever non-zero duty it is commanded (its PWM
    /// input stuck high; the direction pins still obeyed). Zero duty still disables the bridge.
    DriverSaturated {
        /// The joint, 0-2.
        joint: usize,
    },
    /// The link goes silent: every read times out, as a pulled cable would (the former
    /// `/api/sim/fault {"kind": "stall"}`).
    LinkStall,
}

/// What kind of fault an [`InjectedFault`] is, as the API names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum InjectedKind {
    /// [`InjectedFault::EncoderStuck`].
    EncoderStuck,
    /// [`InjectedFault::EncoderJump`].
    EncoderJump,
    /// [`InjectedFault::CurrentSensorStuck`].
    CurrentSensorStuck,
    /// [`InjectedFault::CurrentSensorDrift`].
    CurrentSensorDrift,
    /// [`InjectedFault::SpringBroken`].
    SpringBroken,
    /// [`InjectedFault::CoilOpen`].
    CoilOpen,
    /// [`InjectedFault::DriverSaturated`].
    DriverSaturated,
    /// [`InjectedFault::LinkStall`].
    LinkStall,
}

impl InjectedFault {
    /// Its kind.
    pub fn kind(&self) -> InjectedKind {
        match self {
            InjectedFault::EncoderStuck { .. } => InjectedKind::EncoderStuck,
            InjectedFault::EncoderJump { .. } => InjectedKind::EncoderJump,
            InjectedFault::CurrentSensorStuck { .. } => InjectedKind::CurrentSensorStuck,
            InjectedFault::CurrentSensorDrift { .. } => InjectedKind::CurrentSensorDrift,
            InjectedFault::SpringBroken { .. } => InjectedKind::SpringBroken,
            InjectedFault::CoilOpen { .. } => InjectedKind::CoilOpen,
            InjectedFault::DriverSaturated { .. } => InjectedKind::DriverSaturated,
            InjectedFault::LinkStall => InjectedKind::LinkStall,
        }
    }

    /// The joint it acts on (`None` for the link).
    pub fn joint(&self) -> Option<usize> {
        match *self {
            InjectedFault::EncoderStuck { joint }
            | InjectedFault::EncoderJump { joint, .. }
            | InjectedFault::CurrentSensorStuck { joint }
            | InjectedFault::CurrentSensorDrift { joint, .. }
            | InjectedFault::SpringBroken { joint }
            | InjectedFault::CoilOpen { joint }
            | InjectedFault::DriverSaturated { joint } => Some(joint),
            InjectedFault::LinkStall => None,
        }
    }

    /// Every number it carries, named as on the wire, with its range.
    pub fn numeric_fields(&self) -> Vec<Field> {
        let mut fields = Vec::new();
        if let Some(joint) = self.joint() {
            fields.push(limits::JOINT.field("joint", joint as f64));
        }
        match *self {
            InjectedFault::EncoderJump { counts, .. } => {
                fields.push(JUMP.field("counts", f64::from(counts)));
            }
            InjectedFault::CurrentSensorDrift { amps_per_s, .. } => {
                fields.push(DRIFT.field("amps_per_s", amps_per_s));
            }
            _ => {}
        }
        fields
    }
}

/// Which injected faults to remove: all, or those of one kind and/or joint
/// (`{"kind"?: ..., "joint"?: 0-2}`; an empty body removes all).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FaultFilter {
    /// Only this kind.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<InjectedKind>,
    /// Only this joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<usize>,
}

impl FaultFilter {
    /// Every fault.
    pub const ALL: Self = Self {
        kind: None,
        joint: None,
    };

    /// Whether `fault` is one it removes.
    pub fn matches(&self, fault: &InjectedFault) -> bool {
        self.kind.is_none_or(|k| k == fault.kind())
            && self.joint.is_none_or(|j| fault.joint() == Some(j))
    }

    /// Its numbers (the joint), with their range.
    pub fn numeric_fields(&self) -> Vec<Field> {
        self.joint
            .map(|j| limits::JOINT.field("joint", j as f64))
            .into_iter()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_read_as_the_api_spells_them() {
        let f: InjectedFault =
            serde_json::from_str(r#"{"kind": "encoder_jump", "joint": 1, "counts": -40}"#)
                .expect("jump");
        assert_eq!(
            f,
            InjectedFault::EncoderJump {
                joint: 1,
                counts: -40
            }
        );
        let f: InjectedFault = serde_json::from_str(r#"{"kind": "link_stall"}"#).expect("stall");
        assert_eq!(f.joint(), None);
        for bad in [
            r#"{"kind": "melt", "joint": 0}"#,
            r#"{"kind": "encoder_jump", "joint": 0}"#,
            r#"{"kind": "current_sensor_drift", "joint": 0}"#,
            r#"{"kind": "coil_open"}"#,
            r#"{"kind": "coil_open", "joint": 0, "extra": 1}"#,
            r#"{"kind": "encoder_jump", "joint": 0, "counts": 1.5}"#,
        ] {
            assert!(serde_json::from_str::<InjectedFault>(bad).is_err(), "{bad}");
        }
        let out = InjectedFault::CoilOpen { joint: 3 };
        assert!(crate::supervisor::check_fields(&out.numeric_fields()).is_err());
        let drift = InjectedFault::CurrentSensorDrift {
            joint: 0,
            amps_per_s: 1e9,
        };
        assert!(crate::supervisor::check_fields(&drift.numeric_fields()).is_err());
    }
}
