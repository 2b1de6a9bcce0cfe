//! The fixed-point formats of `Config` and `Setpoint`, and the conversions the PC makes into them.
//!
//! The board runs the joint loop in integers: an ATmega2560 has no FPU, and its 8×8 multiplier
//! makes wide products dear (avr-gcc 5.4 -Os in simavr, call and operand loads included: 81 cycles
//! for i16×i16→i32, 101 for i32×i16→i32, 310 for i32×i16→i64; the 1 kHz tick may take 4000 cycles).
//! So every coefficient is a 16-bit integer chosen so that each product the loop forms is a
//! 16×16→32 multiply that cannot overflow, and the PC sends the integer the loop multiplies by.
//! `_qN` means value × 2^N, rounded to nearest:
//!
//! | field | format | value | range | resolution |
//! |---|---|---|---|---|
//! | `kp_q8` | u16 Q8.8 | kp, PWM/count | 0 ..< 256 | 1/256 |
//! | `ki_q16` | u16 Q0.16 | ki·T, PWM/count per tick | 0 ..< 1 (ki < 1000 at 1 kHz) | 2⁻¹⁶ (ki: 0.0153 at 1 kHz) |
//! | `kd_q8` | u16 Q8.8 | kd/T, PWM per count/tick | 0 ..< 256 (kd < 0.256 at 1 kHz) | 1/256 (kd: 3.9e-6 at 1 kHz) |
//! | `*_alpha_q16` | u16 Q0.16 | T/(T+τ) | 0 ..= 65535/65536 | 2⁻¹⁶ |
//! | `limiter_gain_q12` | u16 Q4.12 | PWM per ADC count | 0 ..< 16 | 1/4096 |
//! | `*_q4` currents | Q4 (1/16 ADC count) | ADC counts | i16 ±2048, u16 0..4096 | 1/16 count |
//!
//! T is the board's loop period, 1/`HelloReply.loop_hz`. `docs/SERIAL.md` gives the arithmetic
//! the board does with them.

use super::config::Config;
use super::error::LinkError;

/// Fraction bits of `kp_q8`.
pub const KP_FRAC_BITS: u32 = 8;
/// Fraction bits of `ki_q16`.
pub const KI_FRAC_BITS: u32 = 16;
/// Fraction bits of `kd_q8`.
pub const KD_FRAC_BITS: u32 = 8;
/// Fraction bits of the filter coefficients.
pub const ALPHA_FRAC_BITS: u32 = 16;
/// Fraction bits of `limiter_gain_q12`.
pub const LIMITER_FRAC_BITS: u32 = 12;
/// Fraction bits of every current field (1/16 ADC count).
pub const CURRENT_FRAC_BITS: u32 = 4;

/// The joint PID's gains as the robot description states them, independent of the loop rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousGains {
    /// Proportional, PWM/count.
    pub kp: [f64; 3],
    /// Integral, PWM/(count·s).
    pub ki: [f64; 3],
    /// Derivative, PWM·s/count.
    pub kd: [f64; 3],
    /// Time constant of the encoder-rate filter, s.
    pub derivative_filter: f64,
}

/// The gain fields of a [`Config`], per tick of the board's loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FixedGains {
    /// kp·256.
    pub kp_q8: [u16; 3],
    /// ki·T·65536.
    pub ki_q16: [u16; 3],
    /// kd/T·256.
    pub kd_q8: [u16; 3],
    /// T/(T+τ_d)·65536.
    pub derivative_alpha_q16: u16,
}

impl FixedGains {
    /// The per-tick integers for a loop running at `loop_hz`; an error names the first gain its
    /// field cannot hold (negative, too large, or not finite).
    pub fn from_continuous(g: &ContinuousGains, loop_hz: f64) -> Result<Self, LinkError> {
        let t = period("loop_hz", loop_hz)?;
        let mut out = Self::default();
        for j in 0..3 {
            out.kp_q8[j] = unsigned_q("kp", g.kp[j], KP_FRAC_BITS)?;
            out.ki_q16[j] = unsigned_q("ki·T", g.ki[j] * t, KI_FRAC_BITS)?;
            out.kd_q8[j] = unsigned_q("kd/T", g.kd[j] / t, KD_FRAC_BITS)?;
        }
        out.derivative_alpha_q16 =
            filter_alpha_q16("derivative_filter", g.derivative_filter, loop_hz)?;
        Ok(out)
    }

    /// The continuous gains these integers stand for at `loop_hz` (what the board really runs).
    pub fn to_continuous(&self, loop_hz: f64) -> ContinuousGains {
        let t = 1.0 / loop_hz;
        let q = |v: u16, bits: u32| f64::from(v) / f64::from(1u32 << bits);
        let alpha = q(self.derivative_alpha_q16, ALPHA_FRAC_BITS);
        ContinuousGains {
            kp: self.kp_q8.map(|v| q(v, KP_FRAC_BITS)),
            ki: self.ki_q16.map(|v| q(v, KI_FRAC_BITS) / t),
            kd: self.kd_q8.map(|v| q(v, KD_FRAC_BITS) * t),
            // α = T/(T+τ)  ⇒  τ = T(1−α)/α.
            derivative_filter: if alpha > 0.0 {
                t * (1.0 - alpha) / alpha
            } else {
                f64::INFINITY
            },
        }
    }

    /// Writes them into a configuration.
    pub fn apply_to(&self, config: &mut Config) {
        config.kp_q8 = self.kp_q8;
        config.ki_q16 = self.ki_q16;
        config.kd_q8 = self.kd_q8;
        config.derivative_alpha_q16 = self.derivative_alpha_q16;
    }

    /// Reads them from a configuration.
    pub fn of(config: &Config) -> Self {
        Self {
            kp_q8: config.kp_q8,
            ki_q16: config.ki_q16,
            kd_q8: config.kd_q8,
            derivative_alpha_q16: config.derivative_alpha_q16,
        }
    }
}

fn period(field: &'static str, hz: f64) -> Result<f64, LinkError> {
    if hz.is_finite() && hz > 0.0 {
        Ok(1.0 / hz)
    } else {
        Err(LinkError::NotRepresentable {
            field,
            value: hz,
            min: f64::MIN_POSITIVE,
            max: f64::MAX,
        })
    }
}

/// `value` × 2^`frac_bits`, rounded, as an unsigned 16-bit field.
pub fn unsigned_q(field: &'static str, value: f64, frac_bits: u32) -> Result<u16, LinkError> {
    let scale = f64::from(1u32 << frac_bits);
    let raw = (value * scale).round();
    if raw.is_finite() && (0.0..=f64::from(u16::MAX)).contains(&raw) {
        Ok(raw as u16)
    } else {
        Err(LinkError::NotRepresentable {
            field,
            value,
            min: 0.0,
            max: f64::from(u16::MAX) / scale,
        })
    }
}

/// `value` × 2^`frac_bits`, rounded, as a signed 16-bit field.
pub fn signed_q(field: &'static str, value: f64, frac_bits: u32) -> Result<i16, LinkError> {
    let scale = f64::from(1u32 << frac_bits);
    let raw = (value * scale).round();
    if raw.is_finite() && (f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(&raw) {
        Ok(raw as i16)
    } else {
        Err(LinkError::NotRepresentable {
            field,
            value,
            min: f64::from(i16::MIN) / scale,
            max: f64::from(i16::MAX) / scale,
        })
    }
}

/// The coefficient α = T/(T+τ) of a first-order filter with time constant `time_constant` (s) at
/// `loop_hz`, in Q0.16. τ = 0 (no filtering, α = 1) gives 65535, the nearest the field holds.
pub fn filter_alpha_q16(
    field: &'static str,
    time_constant: f64,
    loop_hz: f64,
) -> Result<u16, LinkError> {
    let t = period("loop_hz", loop_hz)?;
    if !(time_constant.is_finite() && time_constant >= 0.0) {
        return Err(LinkError::NotRepresentable {
            field,
            value: time_constant,
            min: 0.0,
            max: f64::MAX,
        });
    }
    let alpha = (t / (t + time_constant) * 65536.0).round();
    Ok(alpha.min(65535.0) as u16)
}

/// A current in ADC counts from the calibrated zero (fractional), as a signed Q4 field.
pub fn current_q4(field: &'static str, adc_counts: f64) -> Result<i16, LinkError> {
    signed_q(field, adc_counts, CURRENT_FRAC_BITS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped robot's gains (assets/robots/vca-delta.toml).
    fn shipped() -> ContinuousGains {
        ContinuousGains {
            kp: [0.7; 3],
            ki: [15.0; 3],
            kd: [0.005; 3],
            derivative_filter: 0.02,
        }
    }

    #[test]
    fn shipped_gains_at_one_kilohertz() {
        let f = FixedGains::from_continuous(&shipped(), 1000.0).unwrap();
        assert_eq!(f.kp_q8, [179; 3]); // 0.7·256 = 179.2
        assert_eq!(f.ki_q16, [983; 3]); // 15·0.001·65536 = 983.04
        assert_eq!(f.kd_q8, [1280; 3]); // 0.005/0.001·256 = 1280
        assert_eq!(f.derivative_alpha_q16, 3121); // 0.001/0.021·65536 = 3120.76
        let back = f.to_continuous(1000.0);
        for j in 0..3 {
            assert!((back.kp[j] - 0.7).abs() <= 0.5 / 256.0);
            assert!((back.ki[j] - 15.0).abs() <= 0.5 / 65536.0 * 1000.0);
            assert!((back.kd[j] - 0.005).abs() <= 0.5 / 256.0 / 1000.0);
        }
        assert!((back.derivative_filter - 0.02).abs() < 1e-5);
    }

    #[test]
    fn out_of_range_gains_are_refused_by_name() {
        let mut g = shipped();
        g.ki[1] = 2000.0; // ki·T = 2 at 1 kHz: beyond Q0.16
        assert!(matches!(
            FixedGains::from_continuous(&g, 1000.0),
            Err(LinkError::NotRepresentable { field: "ki·T", .. })
        ));
        g = shipped();
        g.kp[0] = -0.1;
        assert!(FixedGains::from_continuous(&g, 1000.0).is_err());
        g.kp[0] = f64::NAN;
        assert!(FixedGains::from_continuous(&g, 1000.0).is_err());
        assert!(FixedGains::from_continuous(&shipped(), 0.0).is_err());
    }

    #[test]
    fn alpha_limits() {
        assert_eq!(filter_alpha_q16("f", 0.0, 1000.0).unwrap(), 65535);
        assert_eq!(filter_alpha_q16("f", 0.003, 1000.0).unwrap(), 16384); // the 3 ms current filter
        assert!(filter_alpha_q16("f", -1.0, 1000.0).is_err());
    }

    #[test]
    fn currents_round_to_sixteenths() {
        assert_eq!(current_q4("i", 11.36).unwrap(), 182); // 0.3 A at 26.4 mA/count
        assert_eq!(current_q4("i", -0.03).unwrap(), 0);
        assert!(current_q4("i", 5000.0).is_err());
    }
}
