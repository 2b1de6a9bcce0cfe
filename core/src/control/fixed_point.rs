//! The joint loop in the board's integers: `docs/SERIAL.md` section 9, the arithmetic the
//! firmware's `control.c` runs on the ATmega2560, transcribed operation for operation so that the
//! simulator ([`super::JointLoops`] runs on it), the board emulator and the board compute the same
//! PWM to the bit. A test in `delta-hil` runs this and the firmware's C side by side.
//!
//! Every quantity is an integer in the units of the board's `Config` and `Setpoint`: counts, raw
//! ADC counts, PWM, and fixed-point coefficients (`_qN`: value × 2^N). Every product is a u16 × i16,
//! every intermediate fits i32 (the saturations are where section 9 puts them), `>>` is an
//! arithmetic shift (floor), and rounding is floor(x + 1/2).

use crate::robot::{Control, PidForm, RobotDescription};

use super::Compliance;

/// The whole feedforward, Q16 (1.0): the soft start's share once its ramp is over.
pub const FF_FULL: u32 = 65536;
/// The board's feedforward ramp step per tick at 1 kHz: [`ramp_step`] of 1 ms.
pub const FF_RAMP_STEP_1KHZ: u16 = 328;
/// The current filter the limit decides on, s (its α is computed for each loop period).
pub const CURRENT_FILTER: f64 = 3e-3;
/// Share of the current's excess over the band the limiter removes per tick.
pub const LIMITER_GAIN: f64 = 0.5;
/// The ADC's full scale in 1/16 counts (1023 · 16): the range of every current field.
pub const ADC_FULL_SCALE_Q4: u16 = 16368;

/// Each PID term, and the limiter's step, is saturated at ±1024 PWM in Q16.
const TERM_MAX: i32 = 1 << 26;
/// kp·de is Q8 before it is shifted to Q16: ±1024 PWM.
const P_TERM_MAX_Q8: i32 = 262_143;
/// |dn| per tick.
const RATE_MAX: i16 = 127;

/// The loop's configuration (`dc_params` of control.h): what `Config` carries for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoopParams {
    /// Largest |PWM|, 1..=255.
    pub pwm_max: u16,
    /// Eq. 12: |error| below this many counts pauses the integral.
    pub dead_band: u16,
    /// kp·256, PWM/count.
    pub kp_q8: [u16; 3],
    /// ki·T·65536, PWM/count per tick.
    pub ki_q16: [u16; 3],
    /// kd/T·256, PWM per count/tick.
    pub kd_q8: [u16; 3],
    /// T/(T+τ_d)·65536: the encoder rate's filter.
    pub derivative_alpha_q16: u16,
    /// T/(T+τ_i)·65536: the current's filter (≥ 1).
    pub current_alpha_q16: u16,
    /// PWM stepped back per ADC count of excess current per tick, Q4.12.
    pub limiter_gain_q12: u16,
    /// Current band half-width, 1/16 ADC counts.
    pub margin_q4: u16,
    /// |Filtered current| above this is an overcurrent, 1/16 ADC counts.
    pub overcurrent_q4: u16,
    /// Each sensor's zero-current reading, 1/16 ADC counts (the calibrated ACS712 offset).
    pub adc_zero_q4: [u16; 3],
    /// The current limit may act at all.
    pub compliance: bool,
    /// Eq. 11 as printed (`Config` flag `AS_PRINTED`) instead of the velocity form.
    pub as_printed: bool,
}

/// `value` × 2^`bits`, rounded, held to a u16 field (what cannot be held is held at its edge).
fn q_u16(value: f64, bits: u32) -> u16 {
    let raw = (value * f64::from(1u32 << bits)).round();
    if raw.is_nan() {
        0
    } else {
        raw.clamp(0.0, 65535.0) as u16
    }
}

/// α = T/(T+τ) of a first-order filter, Q0.16, held to 65535 (τ = 0: no filtering).
fn alpha_q16(time_constant: f64, period: f64) -> u16 {
    if time_constant.is_finite() && time_constant >= 0.0 {
        q_u16(period / (period + time_constant), 16)
    } else {
        0
    }
}

impl LoopParams {
    /// The integers for `control` and `compliance` on `robot` at a loop period of `period` s.
    ///
    /// Currents are converted with the nominal sensitivity, as the drivers convert their readings
    /// ([`crate::robot::Sensors::amps_per_count`]). A gain beyond its field (kp ≥ 256 PWM/count,
    /// ki·T ≥ 1, kd/T ≥ 256) is held at the field's largest value: the board could not run it
    /// either (`delta_core::limits` keeps commands within the fields at 1 kHz). The sensors' zero is
    /// the nominal Vcc/2 (`adc_zero_q4` = 8192): [`super::JointLoops`] works from currents, not raw
    /// readings, and a PC sends its calibrated zero.
    pub fn new(
        robot: &RobotDescription,
        control: &Control,
        compliance: Compliance,
        period: f64,
    ) -> Self {
        let e = &robot.electronics;
        let pwm_per_amp = robot.actuator.resistance / (e.supply_voltage / f64::from(e.pwm_max));
        let amps_per_count = robot.sensors.amps_per_count();
        let t = period;
        Self {
            pwm_max: e.pwm_max.clamp(1, 255),
            dead_band: u16::try_from(control.dead_band).unwrap_or(u16::MAX),
            kp_q8: control.kp.map(|k| q_u16(k, 8)),
            ki_q16: control.ki.map(|k| q_u16(k * t, 16)),
            kd_q8: control.kd.map(|k| q_u16(k / t, 8)),
            derivative_alpha_q16: alpha_q16(control.derivative_filter, t),
            current_alpha_q16: alpha_q16(CURRENT_FILTER, t).max(1),
            limiter_gain_q12: q_u16(LIMITER_GAIN * amps_per_count * pwm_per_amp, 12),
            margin_q4: q_u16(compliance.margin / amps_per_count, 4).min(ADC_FULL_SCALE_Q4),
            overcurrent_q4: ADC_FULL_SCALE_Q4,
            adc_zero_q4: [512 * 16; 3],
            compliance: compliance.enabled,
            as_printed: control.pid_form == PidForm::AsPrinted,
        }
    }
}

/// One tick's setpoint for one joint (`dc_setpoint`): what a `Setpoint` carries for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JointSetpoint {
    /// Target count.
    pub target: i32,
    /// Feedforward PWM, |·| ≤ pwm_max.
    pub ff: i16,
    /// Expected current, 1/16 ADC counts from the zero.
    pub ie: i16,
    /// The current limit may act on this setpoint.
    pub limit: bool,
}

/// One joint's loop state (`dc_joint`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JointState {
    /// The PID's output without the feedforward, PWM in Q16.
    pub acc: i32,
    /// Last tick's count.
    pub n_prev: i32,
    /// Last tick's error, counts.
    pub e_prev: i16,
    /// Eq. 11's ε_s = Σ e, counts, saturated at ±32767: kept by the as-printed form only (the
    /// velocity form leaves it as it is, so the firmware's usual tick pays nothing for it).
    pub e_sum: i16,
    /// Filtered encoder rate, counts/tick in Q8.
    pub v: i16,
    /// Filtered current, 1/16 ADC counts from the zero.
    pub i_f: i16,
    /// The PID has run since its reset (e_prev, n_prev valid).
    pub pid_started: bool,
    /// The current filter has a sample since its reset.
    pub current_started: bool,
    /// The current limit paused the PID on the last tick.
    pub limiting: bool,
}

fn sat16(x: i32) -> i16 {
    x.clamp(-32767, 32767) as i16
}

fn sat32(x: i32, m: i32) -> i32 {
    x.clamp(-m, m)
}

/// a − b saturated to ±32767, exactly (the difference may not fit i32).
fn diff_sat16(a: i32, b: i32) -> i16 {
    (i64::from(a) - i64::from(b)).clamp(-32767, 32767) as i16
}

fn mul_us(k: u16, x: i16) -> i32 {
    i32::from(k) * i32::from(x)
}

/// (α·x + 1/2) >> 16.
fn scale_q16(alpha: u16, x: i16) -> i16 {
    ((mul_us(alpha, x) + 32768) >> 16) as i16
}

impl JointState {
    /// Everything cleared: the next tick is a first tick (`dc_reset`).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The PID's history cleared (its current filter runs on) and its output started from `pwm`
    /// (`dc_adopt`, with no feedforward in force).
    pub fn adopt(&mut self, pwm: i16) {
        *self = Self {
            acc: i32::from(pwm) * 65536,
            i_f: self.i_f,
            current_started: self.current_started,
            ..Self::default()
        };
    }

    /// Section 9 step 1 from a raw ADC reading (clamped to 0..=1023); true on an overcurrent
    /// (`dc_current`).
    pub fn current(&mut self, p: &LoopParams, joint: usize, adc: u16) -> bool {
        let i = (adc.min(1023) << 4) as i16 - p.adc_zero_q4[joint].min(ADC_FULL_SCALE_Q4) as i16;
        self.current_q4(p, i)
    }

    /// Step 1 from a current already in 1/16 ADC counts from the zero (within ±16368).
    pub fn current_q4(&mut self, p: &LoopParams, i: i16) -> bool {
        let i = i.clamp(-(ADC_FULL_SCALE_Q4 as i16), ADC_FULL_SCALE_Q4 as i16);
        if self.current_started {
            // sat(i − i_f) cannot act: both are within ±16368.
            let d = (i32::from(i) - i32::from(self.i_f)) as i16;
            self.i_f += scale_q16(p.current_alpha_q16, d);
        } else {
            self.i_f = i;
            self.current_started = true;
        }
        self.i_f.unsigned_abs() > p.overcurrent_q4
    }

    /// Steps 2-7: one PID tick towards `sp` at count `n`, with the share `ff_scale` (Q16, at most
    /// [`FF_FULL`]) of the feedforward applied; the PWM (`dc_pid`).
    pub fn pid(
        &mut self,
        p: &LoopParams,
        joint: usize,
        n: i32,
        sp: &JointSetpoint,
        ff_scale: u32,
    ) -> i16 {
        // Step 2: error, the measured rate through its filter, and their changes.
        let e = diff_sat16(sp.target, n);
        let (dn, de) = if self.pid_started {
            (
                diff_sat16(n, self.n_prev).clamp(-RATE_MAX, RATE_MAX),
                sat16(i32::from(e) - i32::from(self.e_prev)),
            )
        } else {
            (0, 0)
        };
        let v = self.v;
        let v_new = v + scale_q16(
            p.derivative_alpha_q16,
            sat16(i32::from(dn) * 256 - i32::from(v)),
        );
        let dv = (i32::from(v_new) - i32::from(v)) as i16;

        // Step 3: eq. 11's increment; eq. 12's dead band pauses the integral only. As printed,
        // the increment is the terms themselves, K_p e + K_i Σe + K_d Δe, and the band holds the
        // whole PWM.
        let inc = if p.as_printed {
            let e_sum = sat16(i32::from(self.e_sum) + i32::from(e));
            self.e_sum = e_sum;
            if e.unsigned_abs() >= p.dead_band {
                sat32(mul_us(p.kp_q8[joint], e), P_TERM_MAX_Q8) * 256
                    + sat32(mul_us(p.ki_q16[joint], e_sum), TERM_MAX)
                    + sat32(mul_us(p.kd_q8[joint], de), P_TERM_MAX_Q8) * 256
            } else {
                0
            }
        } else {
            let mut inc = sat32(mul_us(p.kp_q8[joint], de), P_TERM_MAX_Q8) * 256
                - sat32(mul_us(p.kd_q8[joint], dv), TERM_MAX);
            if e.unsigned_abs() >= p.dead_band {
                inc += sat32(mul_us(p.ki_q16[joint], e), TERM_MAX);
            }
            inc
        };

        // Step 4: the current limit.
        let dev = i32::from(self.i_f) - i32::from(sp.ie);
        let margin = i32::from(p.margin_q4);
        let back = if p.compliance && sp.limit && inc != 0 {
            if dev > margin && inc > 0 {
                Some(dev - margin)
            } else if dev < -margin && inc < 0 {
                Some(dev + margin)
            } else {
                None
            }
        } else {
            None
        };
        self.limiting = back.is_some();
        match back {
            Some(excess) => {
                self.acc -= sat32(mul_us(p.limiter_gain_q12, sat16(excess)), TERM_MAX);
            }
            None => self.acc += inc,
        }

        // Step 5: anti-windup around the feedforward applied.
        let ffa = if ff_scale >= FF_FULL {
            i32::from(sp.ff) * 65536
        } else {
            mul_us(ff_scale as u16, sp.ff)
        };
        let pwm_max = p.pwm_max as i16;
        let full = i32::from(pwm_max) * 65536;
        self.acc = self.acc.clamp(-full - ffa, full - ffa);

        // Step 6: the output; the feedforward is added.
        let pwm = ((self.acc + ffa + 32768) >> 16) as i16;

        // Step 7.
        self.e_prev = e;
        self.n_prev = n;
        self.v = v_new;
        self.pid_started = true;
        pwm.clamp(-pwm_max, pwm_max)
    }
}

/// The soft start's next share of the feedforward: `ff_scale + step`, at most [`FF_FULL`].
pub fn ramp(ff_scale: u32, step: u16) -> u32 {
    (ff_scale + u32::from(step)).min(FF_FULL)
}

/// The ramp's step per tick of `period` s for a ramp of `ramp_time` s: round(65536 · T / ramp),
/// at least 1 (328 for 1 ms and 0.2 s, so the ramp takes 200 ticks).
pub fn ramp_step(period: f64, ramp_time: f64) -> u16 {
    if !(period.is_finite() && period > 0.0 && ramp_time > 0.0) {
        return u16::MAX;
    }
    q_u16(period / ramp_time, 16).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> LoopParams {
        let robot = RobotDescription::vca_delta();
        let compliance = Compliance {
            enabled: true,
            margin: robot.control.compliance_margin,
        };
        LoopParams::new(&robot, &robot.control, compliance, 1e-3)
    }

    #[test]
    fn the_shipped_robot_at_one_kilohertz() {
        let p = shipped();
        assert_eq!(p.kp_q8, [179; 3]);
        assert_eq!(p.ki_q16, [983; 3]);
        assert_eq!(p.kd_q8, [1280; 3]);
        assert_eq!(p.derivative_alpha_q16, 3121);
        assert_eq!(p.current_alpha_q16, 16384);
        assert_eq!(p.dead_band, 2);
        // The limiter's gain and the margin of SERIAL.md's golden config frame.
        assert_eq!((p.limiter_gain_q12, p.margin_q4), (4595, 182));
        assert_eq!(ramp_step(1e-3, 0.2), FF_RAMP_STEP_1KHZ);
    }

    #[test]
    fn gains_beyond_their_fields_are_held_at_the_edge() {
        let robot = RobotDescription::vca_delta();
        let mut control = robot.control;
        control.ki = [5000.0; 3];
        control.kd = [-1.0, f64::NAN, 5.0];
        let p = LoopParams::new(&robot, &control, Compliance::default(), 1e-3);
        assert_eq!(p.ki_q16, [65535; 3]);
        assert_eq!(p.kd_q8, [0, 0, 65535]);
    }

    #[test]
    fn the_ramp_reaches_the_whole_feedforward_in_200_ticks() {
        let mut s = 0;
        for _ in 0..199 {
            s = ramp(s, FF_RAMP_STEP_1KHZ);
        }
        assert!(s < FF_FULL);
        assert_eq!(ramp(s, FF_RAMP_STEP_1KHZ), FF_FULL);
    }

    #[test]
    fn a_held_error_integrates_and_the_output_holds_the_feedforward() {
        let p = shipped();
        let mut j = JointState::default();
        let sp = JointSetpoint {
            target: 10,
            ff: 40,
            ie: 0,
            limit: false,
        };
        j.current(&p, 0, 512);
        assert_eq!(j.pid(&p, 0, 0, &sp, FF_FULL), 40);
        let mut last = 40;
        for _ in 0..300 {
            j.current(&p, 0, 512);
            last = j.pid(&p, 0, 0, &sp, FF_FULL);
        }
        assert!(last > 40, "{last}");
    }

    /// The board's defaults (`Config::default`: no gains, α = 1, no compliance) with `f` applied.
    fn board(f: impl FnOnce(&mut LoopParams)) -> LoopParams {
        let mut p = crate::link::Config::default().loop_params();
        f(&mut p);
        p
    }

    fn hold(target: i32, ff: i16) -> JointSetpoint {
        JointSetpoint {
            target,
            ff,
            ..JointSetpoint::default()
        }
    }

    /// One tick as `board_tick` runs it in `JointPid`: the PID at this share, then the ramp.
    fn tick(j: &mut JointState, p: &LoopParams, s: &mut u32, n: i32, sp: &JointSetpoint) -> i16 {
        let pwm = j.pid(p, 0, n, sp, *s);
        *s = ramp(*s, FF_RAMP_STEP_1KHZ);
        pwm
    }

    #[test]
    fn the_feedforward_ramps_in_over_200_ticks_and_then_passes_changes_through() {
        let p = board(|_| {});
        let (mut j, mut s) = (JointState::default(), 0);
        j.adopt(0);
        let out: Vec<i16> = (0..210)
            .map(|_| tick(&mut j, &p, &mut s, 0, &hold(0, 100)))
            .collect();
        assert_eq!(out[0], 0, "the first tick applies none");
        assert_eq!(out[100], 50);
        assert!(out.windows(2).all(|w| (w[1] - w[0]).abs() <= 1));
        assert_eq!(out[200], 100);
        let pwm = tick(&mut j, &p, &mut s, 0, &hold(0, 40));
        assert_eq!(pwm, 40, "added, not absorbed");
    }

    #[test]
    fn the_dead_band_pauses_the_integral_only_and_p_does_not_ratchet() {
        let p = board(|p| {
            p.kp_q8 = [256; 3]; // kp = 1 PWM/count
            p.ki_q16 = [6554; 3]; // 0.1 PWM/count/tick
            p.dead_band = 2;
        });
        let (mut j, mut s) = (JointState::default(), 0);
        j.adopt(0);
        let first = tick(&mut j, &p, &mut s, 0, &hold(1, 0));
        assert_eq!(first, 0, "inside the band, no P change on the first tick");
        for _ in 0..100 {
            let back = tick(&mut j, &p, &mut s, 1, &hold(1, 0));
            assert_eq!(back, -1, "e 1 → 0: P steps back");
            let forth = tick(&mut j, &p, &mut s, 0, &hold(1, 0));
            assert_eq!(forth, 0, "and forth, no ratchet");
        }
        // Outside the band the integral acts: 0.2 PWM a tick at e = 2 (on top of P's +1).
        let out: Vec<i16> = (0..10)
            .map(|_| tick(&mut j, &p, &mut s, 0, &hold(2, 0)))
            .collect();
        assert_eq!(out[0], 1);
        assert_eq!(out[9], 3);
    }

    #[test]
    fn as_printed_the_p_term_integrates_and_the_band_holds_everything() {
        let p = board(|p| {
            p.kp_q8 = [256; 3]; // kp = 1 PWM/count
            p.ki_q16 = [6554; 3]; // 0.1 PWM/count/tick
            p.dead_band = 2;
            p.as_printed = true;
        });
        let (mut j, mut s) = (JointState::default(), FF_FULL);
        j.adopt(0);
        // A held error of 3 counts: each tick adds kp·3 plus ki·Σe (0.3, 0.6, 0.9 ...).
        let out: Vec<i16> = (0..4)
            .map(|_| tick(&mut j, &p, &mut s, 0, &hold(3, 0)))
            .collect();
        assert_eq!(out, [3, 7, 11, 15]);
        assert_eq!(j.e_sum, 12);
        // Inside the band the PWM is held outright, and the sum still counts.
        assert_eq!(tick(&mut j, &p, &mut s, 2, &hold(3, 0)), 15);
        assert_eq!(j.e_sum, 13);
    }

    #[test]
    fn the_anti_windup_holds_the_sum_and_the_limit_steps_back() {
        let p = board(|p| {
            p.kp_q8 = [50 * 256; 3];
            p.compliance = true;
            p.margin_q4 = 16;
            p.limiter_gain_q12 = 4096;
        });
        let (mut j, mut s) = (JointState::default(), 0);
        j.adopt(0);
        for _ in 0..200 {
            tick(&mut j, &p, &mut s, 0, &hold(0, 85));
        }
        for e in 1..10 {
            let pwm = tick(&mut j, &p, &mut s, -e, &hold(0, 85));
            assert_eq!(pwm, 255.min(85 + 50 * e as i16));
        }
        let off = tick(&mut j, &p, &mut s, -8, &hold(0, 85));
        assert_eq!(off, 205, "off the limit at once");
        // 3 counts of current above the expected, the PID pushing up: paused, stepped back.
        j.current(&p, 0, 515);
        let sp = JointSetpoint {
            limit: true,
            ..hold(0, 85)
        };
        let before = tick(&mut j, &p, &mut s, -8, &sp);
        let after = tick(&mut j, &p, &mut s, -9, &sp);
        assert!(j.limiting);
        assert!(after < before, "{before} → {after}");
    }
}
