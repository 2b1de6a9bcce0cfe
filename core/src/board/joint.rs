//! The board's joint loop in integers: `docs/SERIAL.md` section 9 as corrected with delta-core's
//! joint loop (`control::incremental_pid`): the feedforward is added to the PID's output, not
//! absorbed; eq. 12's dead band pauses only the integral term; after a reset, and on entering
//! `JointPid`, the feedforward ramps in over [`RAMP_TICKS`].
//!
//! **A private transcription, to be replaced.** The firmware helper is giving delta-core's
//! `JointLoops` this very fixed-point arithmetic (issue 11, phase 2); when that lands, the board
//! model calls it instead and this file goes, so that simulator, emulator and firmware share one
//! implementation. Until then it follows `firmware/src/control.c` line by line except where the
//! correction above says otherwise, and every product is a u16 × i16 that fits an i32 as there.
//!
//! The ramp's integer form (the firmware has none yet): a tick counter k = 0..=200 after a reset or
//! an entry, advanced at the end of each PID tick (the first tick applies none, as delta-core's
//! `feedforward_scale` updated at the end of its cycle), the applied feedforward in Q16
//! `ff · ((k·65536 + 100) / 200)`, exactly `ff << 16` once k = 200.

use crate::link::{Config, ConfigFlags, Setpoint, SetpointFlags};

/// Ticks over which the feedforward ramps in after a reset: `FEEDFORWARD_RAMP` (0.2 s) at 1 kHz.
pub const RAMP_TICKS: u16 = 200;

const SAT16: i32 = 32_767;
/// Each PID term, and the limiter's step back, saturates at ±1024 PWM in Q16.
const TERM_MAX: i32 = 1 << 26;
/// `kp·de` is Q8 before its shift to Q16: ±1024 PWM is 262 144 in Q8.
const P_TERM_MAX_Q8: i32 = 262_143;
/// The encoder rate's clamp, counts per tick.
const RATE_MAX: i32 = 127;

fn sat(x: i32, m: i32) -> i32 {
    x.clamp(-m, m)
}

/// a − b saturated to ±32767, exact where the 32-bit difference would overflow.
fn diff_sat16(a: i32, b: i32) -> i32 {
    (i64::from(a) - i64::from(b)).clamp(-i64::from(SAT16), i64::from(SAT16)) as i32
}

/// (alpha·x + ½) >> 16: a Q0.16 coefficient times a value, rounded to the value's unit.
fn scale_q16(alpha: u16, x: i32) -> i32 {
    (i32::from(alpha) * x + 32_768) >> 16
}

/// One joint's state (`dc_joint` of `control.h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
struct Joint {
    /// The PID's output without the feedforward, PWM in Q16.
    acc: i32,
    n_prev: i32,
    e_prev: i32,
    /// Filtered encoder rate, counts/tick in Q8.
    v: i32,
    /// Filtered current, ADC/16 from the zero.
    i_f: i32,
    pid_started: bool,
    current_started: bool,
    limiting: bool,
}

/// The three joint loops and their feedforward ramp.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub(crate) struct FixedLoops {
    joints: [Joint; 3],
    /// Ticks since the last reset or entry, up to [`RAMP_TICKS`].
    ramp: u16,
}

impl FixedLoops {
    /// Starts the PID of joint `j` from `pwm`, the PWM applied now, forgetting its history; the
    /// current filter runs on (`dc_adopt`).
    pub(crate) fn adopt_joint(&mut self, j: usize, pwm: i16) {
        let joint = &mut self.joints[j];
        *joint = Joint {
            acc: i32::from(pwm) << 16,
            i_f: joint.i_f,
            current_started: joint.current_started,
            ..Joint::default()
        };
    }

    /// Entering `JointPid`: every joint adopts the PWM applied now, and the feedforward ramps in
    /// from zero.
    pub(crate) fn enter(&mut self, pwm: [i16; 3]) {
        for j in 0..3 {
            self.adopt_joint(j, pwm[j]);
        }
        self.ramp = 0;
    }

    /// Whether the current limit paused each joint's PID on the last tick.
    pub(crate) fn limiting(&self) -> [bool; 3] {
        self.joints.map(|j| j.limiting)
    }

    /// Section 9 step 1 for the three joints: the ADC samples into the current filters. Bit j of
    /// the result: joint j's filtered current is beyond `overcurrent_q4`.
    pub(crate) fn current(&mut self, c: &Config, adc: [u16; 3]) -> u8 {
        let mut over = 0;
        for (j, joint) in self.joints.iter_mut().enumerate() {
            let i = (i32::from(adc[j].min(1023)) << 4) - i32::from(c.adc_zero_q4[j]);
            if joint.current_started {
                // |i − i_f| ≤ 2·16368: no saturation needed.
                joint.i_f += scale_q16(c.current_alpha_q16, i - joint.i_f);
            } else {
                joint.i_f = i;
                joint.current_started = true;
            }
            if joint.i_f.unsigned_abs() > u32::from(c.overcurrent_q4) {
                over |= 1 << j;
            }
        }
        over
    }

    /// Section 9 steps 2-7 for the three joints: the PWM towards `sp` at counts `n`, with the
    /// filtered currents of the last [`FixedLoops::current`].
    pub(crate) fn pid(&mut self, c: &Config, n: [i32; 3], sp: &Setpoint) -> [i16; 3] {
        let pwm_max = i32::from(c.pwm_max);
        let compliance = c.flags.contains(ConfigFlags::COMPLIANCE);
        let limit = sp.flags.contains(SetpointFlags::LIMIT);
        let ramp_q16 = (i32::from(self.ramp) * 65_536 + 100) / i32::from(RAMP_TICKS);
        let mut pwm = [0i16; 3];
        for (j, s) in self.joints.iter_mut().enumerate() {
            // Step 2: the error, the measured rate through its filter, and their changes.
            let e = diff_sat16(sp.target[j], n[j]);
            let (mut dn, mut de) = (0, 0);
            if s.pid_started {
                dn = diff_sat16(n[j], s.n_prev).clamp(-RATE_MAX, RATE_MAX);
                de = sat(e - s.e_prev, SAT16);
            }
            let v_new = s.v + scale_q16(c.derivative_alpha_q16, sat(dn * 256 - s.v, SAT16));
            let dv = v_new - s.v;

            // Step 3: eq. 11's increment; eq. 12's dead band holds the integral term only.
            let p = sat(i32::from(c.kp_q8[j]) * de, P_TERM_MAX_Q8) * 256;
            let i = if e.unsigned_abs() >= u32::from(c.dead_band) {
                sat(i32::from(c.ki_q16[j]) * e, TERM_MAX)
            } else {
                0
            };
            let d = sat(i32::from(c.kd_q8[j]) * dv, TERM_MAX);
            let inc = p + i - d;

            // Step 4: the current limit pauses the PID while the current is outside expected ±
            // margin and the PID would push it further out, and steps the PWM back instead.
            let dev = s.i_f - i32::from(sp.expected_current_q4[j]);
            let margin = i32::from(c.margin_q4);
            let gain = i32::from(c.limiter_gain_q12);
            s.limiting = false;
            if compliance && limit && inc != 0 {
                if dev > margin && inc > 0 {
                    s.limiting = true;
                    s.acc -= sat(gain * sat(dev - margin, SAT16), TERM_MAX);
                } else if dev < -margin && inc < 0 {
                    s.limiting = true;
                    s.acc -= sat(gain * sat(dev + margin, SAT16), TERM_MAX);
                }
            }
            if !s.limiting {
                s.acc += inc;
            }

            // Step 5: anti-windup on the sum with the (ramped) feedforward.
            let ff = i32::from(sp.feedforward_pwm[j]) * ramp_q16;
            s.acc = s.acc.clamp((-pwm_max << 16) - ff, (pwm_max << 16) - ff);

            // Step 6: the output, rounded to whole PWM; the feedforward is added, not absorbed.
            pwm[j] = ((s.acc + ff + 32_768) >> 16).clamp(-pwm_max, pwm_max) as i16;

            // Step 7.
            s.e_prev = e;
            s.n_prev = n[j];
            s.v = v_new;
            s.pid_started = true;
        }
        self.ramp = (self.ramp + 1).min(RAMP_TICKS);
        pwm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> Config {
        Config {
            kp_q8: [256; 3], // kp = 1 PWM/count
            dead_band: 2,
            ..Config::default()
        }
    }

    fn hold(target: i32, ff: i16) -> Setpoint {
        Setpoint {
            target: [target; 3],
            feedforward_pwm: [ff; 3],
            ..Setpoint::default()
        }
    }

    #[test]
    fn the_feedforward_ramps_in_over_200_ticks_and_then_passes_changes_through() {
        let c = Config::default();
        let mut l = FixedLoops::default();
        l.enter([0; 3]);
        let out: Vec<i16> = (0..210)
            .map(|_| l.pid(&c, [0; 3], &hold(0, 100))[0])
            .collect();
        assert_eq!(out[0], 0, "the first tick applies none");
        assert_eq!(out[100], 50);
        assert!(out.windows(2).all(|w| (w[1] - w[0]).abs() <= 1));
        assert_eq!(out[200], 100);
        assert_eq!(
            l.pid(&c, [0; 3], &hold(0, 40))[0],
            40,
            "added, not absorbed"
        );
    }

    #[test]
    fn the_dead_band_pauses_the_integral_only_and_p_does_not_ratchet() {
        let c = Config {
            ki_q16: [6554; 3], // 0.1 PWM/count/tick
            ..config()
        };
        let mut l = FixedLoops::default();
        l.enter([0; 3]);
        let first = l.pid(&c, [0; 3], &hold(1, 0))[0];
        assert_eq!(first, 0, "inside the band, no P change on the first tick");
        for _ in 0..100 {
            assert_eq!(
                l.pid(&c, [1; 3], &hold(1, 0))[0],
                -1,
                "e 1 → 0: P steps back"
            );
            assert_eq!(
                l.pid(&c, [0; 3], &hold(1, 0))[0],
                0,
                "and forth, no ratchet"
            );
        }
        // Outside the band the integral acts: 0.2 PWM a tick at e = 2 (on top of P's +1).
        let out: Vec<i16> = (0..10).map(|_| l.pid(&c, [0; 3], &hold(2, 0))[0]).collect();
        assert_eq!(out[0], 1);
        assert_eq!(out[9], 3);
    }

    #[test]
    fn the_anti_windup_holds_the_sum_and_the_limit_steps_back() {
        let c = Config {
            kp_q8: [50 * 256; 3],
            flags: ConfigFlags::COMPLIANCE,
            margin_q4: 16,
            limiter_gain_q12: 4096,
            ..Config::default()
        };
        let mut l = FixedLoops::default();
        l.enter([0; 3]);
        for _ in 0..RAMP_TICKS {
            l.pid(&c, [0; 3], &hold(0, 85));
        }
        for e in 1..10 {
            assert_eq!(
                l.pid(&c, [-e; 3], &hold(0, 85))[0],
                255.min(85 + 50 * e as i16)
            );
        }
        assert_eq!(
            l.pid(&c, [-8; 3], &hold(0, 85))[0],
            205,
            "off the limit at once"
        );
        // 3 counts of current above the expected, the PID pushing up: paused, stepped back.
        l.current(&c, [515; 3]);
        let sp = Setpoint {
            flags: SetpointFlags::LIMIT,
            ..hold(0, 85)
        };
        let before = l.pid(&c, [-8; 3], &sp)[0];
        let after = l.pid(&c, [-9; 3], &sp)[0];
        assert!(l.limiting()[0]);
        assert!(after < before, "{before} → {after}");
    }
}
