//! `Config`: the board's whole configuration in one message, and the modes it selects. Applied as
//! a whole or refused as a whole; like every acknowledged command, idempotent.

use super::bits::ConfigFlags;
use super::bytes::{Reader, Writer};
use super::error::LinkError;
use super::layout::{Field, Ty, offset};
use super::message::{FieldError, MessageType};
use crate::control::fixed_point::LoopParams;

/// How long the board waits for a valid frame in a driving mode before it zeroes the PWM, ms (the
/// issue's 50 ms).
pub const DEFAULT_WATCHDOG_MS: u16 = 50;
/// The zero-current reading of an ACS712 on a 10-bit ADC with Vref = Vcc, in 1/16 ADC counts
/// (Vcc/2 = 512 counts): where `adc_zero_q4` starts before calibration.
pub const NOMINAL_ADC_ZERO_Q4: u16 = 512 * 16;
/// Full scale of the 10-bit ADC in 1/16 counts.
pub const ADC_FULL_SCALE_Q4: u16 = 1023 * 16;
/// What the board does with its coils.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum Mode {
    /// PWM zero, H-bridges off. The mode after reset, `Hello`, `EStop` and any fault.
    #[default]
    Idle = 0,
    /// Applies `Pwm` messages as sent (clamped by nothing: out-of-range PWM is refused). For
    /// `--inner-loop pc` and for homing.
    Pwm = 1,
    /// Runs the joint PID (eqs. 11-12) and the current limit at the loop rate, towards `Setpoint`s.
    JointPid = 2,
}

impl Mode {
    /// Every mode, in code order.
    pub const ALL: [Mode; 3] = [Mode::Idle, Mode::Pwm, Mode::JointPid];

    /// The mode with this code.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|m| *m as u8 == code)
    }

    pub(crate) fn read(r: &mut Reader<'_>, field: &'static str) -> Result<Self, FieldError> {
        let offset = r.offset();
        let code = r.u8();
        Self::from_code(code).ok_or(FieldError {
            field,
            offset,
            value: code.into(),
        })
    }
}

/// `Config`: everything the board's loop needs, in the board's own units; applied as a whole, at
/// a tick boundary, or refused as a whole (`Nack` with reason `BadField` and the field's offset).
///
/// Fixed-point formats (`docs/SERIAL.md`, "Fixed-point formats", gives the arithmetic): `_qN`
/// fields carry value × 2^N. The PID gains are per loop tick: `kp_q8` = kp·256 (PWM per count),
/// `ki_q16` = ki·T·65536 (PWM per count per tick), `kd_q8` = kd/T·256 (PWM per count/tick of rate
/// change), with T the board's loop period; [`super::fixed`] converts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// The mode to run once applied.
    pub mode: Mode,
    /// Options.
    pub flags: ConfigFlags,
    /// Watchdog: a driving mode with no valid frame for this long zeroes the PWM, ms.
    pub watchdog_ms: u16,
    /// Telemetry every this many loop ticks.
    pub telemetry_divisor: u16,
    /// Largest |PWM| the board applies (8-bit timers: 255).
    pub pwm_max: u16,
    /// Eq. 12: |error| below this many counts holds the PWM.
    pub dead_band: u16,
    /// Proportional gain per joint, Q8.8 PWM/count.
    pub kp_q8: [u16; 3],
    /// Integral gain × T per joint, Q0.16 PWM/count per tick.
    pub ki_q16: [u16; 3],
    /// Derivative gain / T per joint, Q8.8 PWM per (count/tick).
    pub kd_q8: [u16; 3],
    /// Encoder-rate filter coefficient T/(T+τ_d), Q0.16.
    pub derivative_alpha_q16: u16,
    /// Current filter coefficient T/(T+τ_i), Q0.16 (nonzero).
    pub current_alpha_q16: u16,
    /// PWM the limiter steps back per ADC count of excess current per tick, Q4.12.
    pub limiter_gain_q12: u16,
    /// Current limit band: |filtered − expected| above this pauses the PID, 1/16 ADC counts.
    pub margin_q4: u16,
    /// |Filtered current| above this is fault `OVERCURRENT`, 1/16 ADC counts.
    pub overcurrent_q4: u16,
    /// Each current sensor's zero-current reading (the calibrated ACS712 offset), 1/16 ADC counts.
    pub adc_zero_q4: [u16; 3],
    /// Lowest target count accepted per joint.
    pub count_min: [i32; 3],
    /// Highest target count accepted per joint.
    pub count_max: [i32; 3],
}

impl Default for Config {
    /// Idle, nothing calibrated: nominal sensor zero, zero gains, open count limits.
    fn default() -> Self {
        Self {
            mode: Mode::Idle,
            flags: ConfigFlags::EMPTY,
            watchdog_ms: DEFAULT_WATCHDOG_MS,
            telemetry_divisor: 1,
            pwm_max: 255,
            dead_band: 1,
            kp_q8: [0; 3],
            ki_q16: [0; 3],
            kd_q8: [0; 3],
            derivative_alpha_q16: u16::MAX,
            current_alpha_q16: u16::MAX,
            limiter_gain_q12: 0,
            margin_q4: 0,
            overcurrent_q4: ADC_FULL_SCALE_Q4,
            adc_zero_q4: [NOMINAL_ADC_ZERO_Q4; 3],
            count_min: [i32::MIN; 3],
            count_max: [i32::MAX; 3],
        }
    }
}

impl Config {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("mode", Ty::U8, "enum", "0 Idle, 1 Pwm, 2 JointPid"),
        Field::one(
            "flags",
            Ty::U8,
            "bits",
            "bit 0 COMPLIANCE: the current limit may act; bit 1 AS_PRINTED: eq. 11 as printed",
        ),
        Field::one(
            "watchdog_ms",
            Ty::U16,
            "ms",
            "10..=1000; no valid frame this long in Pwm/JointPid: fault WATCHDOG",
        ),
        Field::one(
            "telemetry_divisor",
            Ty::U16,
            "ticks",
            "1..=1000; Telemetry every N loop ticks",
        ),
        Field::one("pwm_max", Ty::U16, "PWM", "1..=255; largest |PWM| applied"),
        Field::one(
            "dead_band",
            Ty::U16,
            "counts",
            "eq. 12: |error| < dead_band holds the PWM",
        ),
        Field::per_joint("kp_q8", Ty::U16, "Q8.8 PWM/count", "kp·256"),
        Field::per_joint("ki_q16", Ty::U16, "Q0.16 PWM/count/tick", "ki·T·65536"),
        Field::per_joint("kd_q8", Ty::U16, "Q8.8 PWM/(count/tick)", "kd/T·256"),
        Field::one(
            "derivative_alpha_q16",
            Ty::U16,
            "Q0.16",
            "rate filter T/(T+τd)·65536",
        ),
        Field::one(
            "current_alpha_q16",
            Ty::U16,
            "Q0.16",
            "1..; current filter T/(T+τi)·65536",
        ),
        Field::one(
            "limiter_gain_q12",
            Ty::U16,
            "Q4.12 PWM/count",
            "PWM stepped back per ADC count of excess, per tick",
        ),
        Field::one(
            "margin_q4",
            Ty::U16,
            "ADC/16",
            "current band half-width around the expected current",
        ),
        Field::one(
            "overcurrent_q4",
            Ty::U16,
            "ADC/16",
            "1..=16368; |filtered current| above: fault OVERCURRENT",
        ),
        Field::per_joint(
            "adc_zero_q4",
            Ty::U16,
            "ADC/16",
            "0..=16368; zero-current reading (calibrated offset)",
        ),
        Field::per_joint(
            "count_min",
            Ty::I32,
            "counts",
            "lowest accepted Setpoint.target",
        ),
        Field::per_joint(
            "count_max",
            Ty::I32,
            "counts",
            "highest accepted Setpoint.target; >= count_min",
        ),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u8(self.mode as u8);
        w.u8(self.flags.bits());
        w.u16(self.watchdog_ms);
        w.u16(self.telemetry_divisor);
        w.u16(self.pwm_max);
        w.u16(self.dead_band);
        w.u16s(&self.kp_q8);
        w.u16s(&self.ki_q16);
        w.u16s(&self.kd_q8);
        w.u16(self.derivative_alpha_q16);
        w.u16(self.current_alpha_q16);
        w.u16(self.limiter_gain_q12);
        w.u16(self.margin_q4);
        w.u16(self.overcurrent_q4);
        w.u16s(&self.adc_zero_q4);
        w.i32s(&self.count_min);
        w.i32s(&self.count_max);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let mode = Mode::read(r, "mode")?;
        let flags_at = r.offset();
        let flags = ConfigFlags(r.u8());
        if flags.unknown() != 0 {
            return Err(FieldError {
                field: "flags",
                offset: flags_at,
                value: flags.bits().into(),
            });
        }
        Ok(Self {
            mode,
            flags,
            watchdog_ms: r.u16(),
            telemetry_divisor: r.u16(),
            pwm_max: r.u16(),
            dead_band: r.u16(),
            kp_q8: r.u16s(),
            ki_q16: r.u16s(),
            kd_q8: r.u16s(),
            derivative_alpha_q16: r.u16(),
            current_alpha_q16: r.u16(),
            limiter_gain_q12: r.u16(),
            margin_q4: r.u16(),
            overcurrent_q4: r.u16(),
            adc_zero_q4: r.u16s(),
            count_min: r.i32s(),
            count_max: r.i32s(),
        })
    }

    /// The board's range checks: the first field outside its range, with its offset (what a `Nack`
    /// with reason `BadField` carries in `detail`).
    pub fn validate(&self) -> Result<(), LinkError> {
        let f = Self::FIELDS;
        let t = MessageType::Config;
        within(t, f, "watchdog_ms", 0, self.watchdog_ms.into(), 10, 1000)?;
        within(
            t,
            f,
            "telemetry_divisor",
            0,
            self.telemetry_divisor.into(),
            1,
            1000,
        )?;
        within(t, f, "pwm_max", 0, self.pwm_max.into(), 1, 255)?;
        within(
            t,
            f,
            "current_alpha_q16",
            0,
            self.current_alpha_q16.into(),
            1,
            65535,
        )?;
        let full = ADC_FULL_SCALE_Q4.into();
        within(
            t,
            f,
            "overcurrent_q4",
            0,
            self.overcurrent_q4.into(),
            1,
            full,
        )?;
        for j in 0..3 {
            within(
                t,
                f,
                "adc_zero_q4",
                j * 2,
                self.adc_zero_q4[j].into(),
                0,
                full,
            )?;
        }
        for j in 0..3 {
            let max = self.count_max[j].into();
            within(
                t,
                f,
                "count_max",
                j * 4,
                max,
                self.count_min[j].into(),
                i32::MAX.into(),
            )?;
        }
        Ok(())
    }
}

impl Config {
    /// The joint loop's integers this configuration carries (what the board runs: SERIAL.md
    /// section 9).
    pub fn loop_params(&self) -> LoopParams {
        LoopParams {
            pwm_max: self.pwm_max,
            dead_band: self.dead_band,
            kp_q8: self.kp_q8,
            ki_q16: self.ki_q16,
            kd_q8: self.kd_q8,
            derivative_alpha_q16: self.derivative_alpha_q16,
            current_alpha_q16: self.current_alpha_q16,
            limiter_gain_q12: self.limiter_gain_q12,
            margin_q4: self.margin_q4,
            overcurrent_q4: self.overcurrent_q4,
            adc_zero_q4: self.adc_zero_q4,
            compliance: self.flags.contains(ConfigFlags::COMPLIANCE),
            as_printed: self.flags.contains(ConfigFlags::AS_PRINTED),
        }
    }

    /// Writes the joint loop's integers into this configuration: the same integers delta-core's
    /// `JointLoops` runs ([`crate::control::JointLoops::params`]); mode, watchdog, telemetry rate
    /// and count limits stay as they are.
    pub fn set_loop_params(&mut self, p: &LoopParams) {
        self.pwm_max = p.pwm_max;
        self.dead_band = p.dead_band;
        self.kp_q8 = p.kp_q8;
        self.ki_q16 = p.ki_q16;
        self.kd_q8 = p.kd_q8;
        self.derivative_alpha_q16 = p.derivative_alpha_q16;
        self.current_alpha_q16 = p.current_alpha_q16;
        self.limiter_gain_q12 = p.limiter_gain_q12;
        self.margin_q4 = p.margin_q4;
        self.overcurrent_q4 = p.overcurrent_q4;
        self.adc_zero_q4 = p.adc_zero_q4;
        let mut flags =
            self.flags.bits() & !(ConfigFlags::COMPLIANCE | ConfigFlags::AS_PRINTED).bits();
        if p.compliance {
            flags |= ConfigFlags::COMPLIANCE.bits();
        }
        if p.as_printed {
            flags |= ConfigFlags::AS_PRINTED.bits();
        }
        self.flags = ConfigFlags(flags);
    }
}

/// Checks `value` of the field `name` (at byte `element` within it) against `min..=max`.
pub(crate) fn within(
    msg_type: MessageType,
    fields: &[Field],
    name: &'static str,
    element: usize,
    value: i64,
    min: i64,
    max: i64,
) -> Result<(), LinkError> {
    if (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(LinkError::OutOfRange {
            msg_type,
            field: name,
            offset: offset(fields, name) + element,
            value,
            min,
            max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loops_integers_go_in_and_come_out_whole() {
        let robot = crate::robot::RobotDescription::vca_delta();
        let compliance = crate::control::Compliance {
            enabled: true,
            margin: 0.3,
        };
        let p = LoopParams::new(&robot, &robot.control, compliance, 1e-3);
        let mut c = Config::default();
        c.set_loop_params(&p);
        assert_eq!(c.loop_params(), p);
        assert!(c.flags.contains(ConfigFlags::COMPLIANCE));
        c.validate().expect("a valid config");
        c.set_loop_params(&LoopParams {
            compliance: false,
            as_printed: true,
            ..p
        });
        assert!(!c.flags.contains(ConfigFlags::COMPLIANCE));
        assert_eq!(c.flags, ConfigFlags::AS_PRINTED);
        assert!(c.loop_params().as_printed);
    }

    #[test]
    fn default_config_is_valid() {
        Config::default().validate().unwrap();
    }

    #[test]
    fn validate_names_the_field_and_its_offset() {
        let mut c = Config {
            watchdog_ms: 5,
            ..Config::default()
        };
        let err = c.validate().unwrap_err();
        assert!(
            matches!(
                err,
                LinkError::OutOfRange {
                    field: "watchdog_ms",
                    offset: 2,
                    value: 5,
                    ..
                }
            ),
            "{err:?}"
        );
        c.watchdog_ms = 50;
        c.count_min[2] = 10;
        c.count_max[2] = 9;
        let err = c.validate().unwrap_err();
        assert!(
            matches!(
                err,
                LinkError::OutOfRange {
                    field: "count_max",
                    offset: 64,
                    ..
                }
            ),
            "{err:?}"
        );
    }
}
