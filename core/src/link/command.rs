//! What the PC sends the board, besides `Config` ([`super::config`]). Every command the board
//! acknowledges (`Config`, `SetEncoders`, `ClearFaults`, `EStop`) is idempotent, so a PC that
//! misses the `Ack` may send it again.

use crate::control::fixed_point::JointSetpoint;

use super::bits::{FaultBits, JOINT_MASK, SetpointFlags};
use super::bytes::{Reader, Writer};
use super::config::{Config, within};
use super::error::LinkError;
use super::layout::{Field, Ty};
use super::message::{FieldError, MessageType};

/// `Hello`: opens (or reopens) the link. The board answers with `HelloReply` echoing the nonce,
/// and goes to mode `Idle`: a PC that (re)connects starts from unpowered coils.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Hello {
    /// Any value; the reply carries it back so the PC knows which hello was answered.
    pub nonce: u32,
}

impl Hello {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[Field::one(
        "nonce",
        Ty::U32,
        "-",
        "echoed in HelloReply.nonce",
    )];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.nonce);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self { nonce: r.u32() }
    }
}
/// `Setpoint`: the joint loop's targets for the next ticks (mode `JointPid`), held until the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Setpoint {
    /// Target encoder count per joint (within `count_min..=count_max`).
    pub target: [i32; 3],
    /// Feedforward PWM per joint: the static model's holding voltage at the target (|·| ≤ pwm_max).
    pub feedforward_pwm: [i16; 3],
    /// Current the static model expects at the measured pose: the limit's reference, 1/16 ADC
    /// counts from the calibrated zero, signed as the PWM that drives it.
    pub expected_current_q4: [i16; 3],
    /// Options.
    pub flags: SetpointFlags,
}

impl Setpoint {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::per_joint("target", Ty::I32, "counts", "target encoder count"),
        Field::per_joint(
            "feedforward_pwm",
            Ty::I16,
            "PWM",
            "added to the PID output; |·| <= pwm_max",
        ),
        Field::per_joint(
            "expected_current_q4",
            Ty::I16,
            "ADC/16",
            "static model's current, from the zero",
        ),
        Field::one(
            "flags",
            Ty::U8,
            "bits",
            "bit 0 LIMIT: the current limit may act",
        ),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.i32s(&self.target);
        w.i16s(&self.feedforward_pwm);
        w.i16s(&self.expected_current_q4);
        w.u8(self.flags.bits());
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let target = r.i32s();
        let feedforward_pwm = r.i16s();
        let expected_current_q4 = r.i16s();
        let flags_at = r.offset();
        let flags = SetpointFlags(r.u8());
        if flags.unknown() != 0 {
            return Err(FieldError {
                field: "flags",
                offset: flags_at,
                value: flags.bits().into(),
            });
        }
        Ok(Self {
            target,
            feedforward_pwm,
            expected_current_q4,
            flags,
        })
    }

    /// The board's range checks against the configuration in force.
    pub fn validate(&self, config: &Config) -> Result<(), LinkError> {
        let (t, f) = (MessageType::Setpoint, Self::FIELDS);
        let pwm_max = i64::from(config.pwm_max);
        for j in 0..3 {
            let (lo, hi) = (config.count_min[j].into(), config.count_max[j].into());
            within(t, f, "target", j * 4, self.target[j].into(), lo, hi)?;
        }
        for j in 0..3 {
            let ff = self.feedforward_pwm[j].into();
            within(t, f, "feedforward_pwm", j * 2, ff, -pwm_max, pwm_max)?;
        }
        Ok(())
    }

    /// Joint `j`'s share of it, as the joint loop takes it (`dc_setpoint`: SERIAL.md section 9).
    pub fn joint(&self, j: usize) -> JointSetpoint {
        JointSetpoint {
            target: self.target[j],
            ff: self.feedforward_pwm[j],
            ie: self.expected_current_q4[j],
            limit: self.flags.contains(SetpointFlags::LIMIT),
        }
    }
}

/// `Pwm`: the duty each H-bridge applies until the next (mode `Pwm`); the sign picks the
/// direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pwm {
    /// Signed duty per joint, |·| ≤ pwm_max.
    pub pwm: [i16; 3],
}

impl Pwm {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[Field::per_joint(
        "pwm",
        Ty::I16,
        "PWM",
        "signed duty; |·| <= pwm_max",
    )];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.i16s(&self.pwm);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self { pwm: r.i16s() }
    }

    /// The board's range checks against the configuration in force.
    pub fn validate(&self, config: &Config) -> Result<(), LinkError> {
        let pwm_max = i64::from(config.pwm_max);
        for j in 0..3 {
            let v = self.pwm[j].into();
            within(
                MessageType::Pwm,
                Self::FIELDS,
                "pwm",
                j * 2,
                v,
                -pwm_max,
                pwm_max,
            )?;
        }
        Ok(())
    }
}

/// `SetEncoders`: sets the encoder counts of the joints in `mask` (homing: the count at the end
/// stop). The board also restarts those joints' PID history, so the jump makes no derivative kick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SetEncoders {
    /// The new count per joint.
    pub counts: [i32; 3],
    /// Bit j: set joint j's count. Bits 3..7 are reserved (zero).
    pub mask: u8,
}

impl SetEncoders {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::per_joint("counts", Ty::I32, "counts", "new encoder count"),
        Field::one("mask", Ty::U8, "bits", "bit j sets joint j; bits 3..7 zero"),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.i32s(&self.counts);
        w.u8(self.mask);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let counts = r.i32s();
        let offset = r.offset();
        let mask = r.u8();
        if mask & !JOINT_MASK != 0 {
            return Err(FieldError {
                field: "mask",
                offset,
                value: mask.into(),
            });
        }
        Ok(Self { counts, mask })
    }
}

/// `ClearFaults`: clears the latched faults in `mask` whose cause has gone (a cause still present
/// raises its bit again on the next tick).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ClearFaults {
    /// The faults to clear.
    pub mask: FaultBits,
}

impl ClearFaults {
    /// Layout.
    pub const FIELDS: &'static [Field] =
        &[Field::one("mask", Ty::U16, "bits", "fault bits to clear")];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u16(self.mask.bits());
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self {
            mask: FaultBits(r.u16()),
        }
    }
}

/// `Ping`: asks for a `Pong` carrying `host_time_us` back, for the round-trip time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Ping {
    /// The PC's clock when sent, µs (any epoch; echoed).
    pub host_time_us: u32,
}

impl Ping {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[Field::one(
        "host_time_us",
        Ty::U32,
        "µs",
        "PC clock at sending; echoed in Pong",
    )];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.host_time_us);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self {
            host_time_us: r.u32(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setpoints_and_pwm_stay_within_the_config() {
        let c = Config {
            pwm_max: 100,
            count_min: [0; 3],
            count_max: [333; 3],
            ..Config::default()
        };
        let mut s = Setpoint {
            target: [0, 333, 100],
            ..Setpoint::default()
        };
        s.validate(&c).unwrap();
        s.target[1] = 334;
        assert!(matches!(
            s.validate(&c),
            Err(LinkError::OutOfRange {
                field: "target",
                offset: 4,
                ..
            })
        ));
        s.target[1] = 0;
        s.feedforward_pwm[2] = -101;
        assert!(matches!(
            s.validate(&c),
            Err(LinkError::OutOfRange {
                field: "feedforward_pwm",
                offset: 16,
                ..
            })
        ));
        let p = Pwm {
            pwm: [100, -100, 0],
        };
        p.validate(&c).unwrap();
        assert!(Pwm { pwm: [0, 101, 0] }.validate(&c).is_err());
    }
}
