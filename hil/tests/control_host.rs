//! The firmware's joint loop (`firmware/src/control.c`, compiled for the host) against section 9
//! of docs/SERIAL.md, transcribed here independently in 64-bit integers (which also checks that
//! no intermediate leaves the int32 the C computes in): the same output and state, to the bit, at
//! every step of long random runs; and the behaviours the loop exists for.

use delta_core::rng::Rng;
use delta_hil::firmware_host::{CJoint, DC_FF_FULL, DcJoint, DcParams, DcSetpoint, ramp};

/// Section 9, step by step, in i64.
#[derive(Debug, Clone, Copy, Default)]
struct Reference {
    acc: i64,
    n_prev: i64,
    e_prev: i64,
    e_sum: i64,
    v: i64,
    i_f: i64,
    pid_started: bool,
    cur_started: bool,
    limiting: bool,
}

fn sat(x: i64, m: i64) -> i64 {
    x.clamp(-m, m)
}

fn fits_i32(x: i64) -> i64 {
    assert!(i32::try_from(x).is_ok(), "{x} leaves int32");
    x
}

impl Reference {
    fn current(&mut self, p: &DcParams, j: usize, adc: u16) -> bool {
        let i = (i64::from(adc.min(1023)) << 4) - i64::from(p.adc_zero_q4[j]);
        if self.cur_started {
            let product = fits_i32(i64::from(p.current_alpha_q16) * sat(i - self.i_f, 32767));
            self.i_f += fits_i32(product + 32768) >> 16;
        } else {
            self.i_f = i;
            self.cur_started = true;
        }
        self.i_f.abs() > i64::from(p.overcurrent_q4)
    }

    fn pid(&mut self, p: &DcParams, j: usize, n: i32, sp: &DcSetpoint, scale: u32) -> i16 {
        let n = i64::from(n);
        let e = sat(i64::from(sp.target) - n, 32767);
        let (dn, de) = if self.pid_started {
            (sat(n - self.n_prev, 127), sat(e - self.e_prev, 32767))
        } else {
            (0, 0)
        };
        let alpha = i64::from(p.derivative_alpha_q16);
        let v_new = self.v + (fits_i32(alpha * sat(dn * 256 - self.v, 32767) + 32768) >> 16);
        let dv = sat(v_new - self.v, 32767);
        let outside = e.abs() >= i64::from(p.dead_band);
        let inc = if p.as_printed != 0 {
            let e_sum = sat(self.e_sum + e, 32767);
            self.e_sum = e_sum;
            // Eq. 11 as printed: the terms themselves; eq. 12 holds the whole PWM.
            let pt = sat(fits_i32(i64::from(p.kp_q8[j]) * e), 262_143) * 256;
            let it = sat(fits_i32(i64::from(p.ki_q16[j]) * e_sum), 1 << 26);
            let dt = sat(fits_i32(i64::from(p.kd_q8[j]) * de), 262_143) * 256;
            if outside { fits_i32(pt + it + dt) } else { 0 }
        } else {
            // Eq. 12: the dead band pauses the integral only.
            let pt = sat(fits_i32(i64::from(p.kp_q8[j]) * de), 262_143) * 256;
            let dt = sat(fits_i32(i64::from(p.kd_q8[j]) * dv), 1 << 26);
            let it = if outside {
                sat(fits_i32(i64::from(p.ki_q16[j]) * e), 1 << 26)
            } else {
                0
            };
            fits_i32(pt + it - dt)
        };
        let dev = self.i_f - i64::from(sp.ie);
        let margin = i64::from(p.margin_q4);
        self.limiting = p.compliance != 0
            && sp.limit != 0
            && dev.abs() > margin
            && inc != 0
            && inc.signum() == dev.signum();
        if self.limiting {
            let excess = sat(dev - dev.signum() * margin, 32767);
            let back = sat(fits_i32(i64::from(p.limiter_gain_q12) * excess), 1 << 26);
            self.acc = fits_i32(self.acc - back);
        } else {
            self.acc = fits_i32(self.acc + inc);
        }
        // The feedforward applied: its soft-start share, Q16.
        let (pm, ff) = (i64::from(p.pwm_max), i64::from(sp.ff));
        let ffa = ff * i64::from(scale.min(65536));
        self.acc = fits_i32(self.acc.clamp((-pm << 16) - ffa, (pm << 16) - ffa));
        let pwm = sat(fits_i32(self.acc + ffa + 32768) >> 16, pm);
        self.e_prev = e;
        self.n_prev = n;
        self.v = v_new;
        self.pid_started = true;
        pwm as i16
    }

    fn matches(&self, c: &DcJoint) -> bool {
        self.acc == i64::from(c.acc)
            && self.v == i64::from(c.v)
            && self.e_sum == i64::from(c.e_sum)
            && self.i_f == i64::from(c.i_f)
            && (!self.pid_started
                || (self.e_prev == i64::from(c.e_prev) && self.n_prev == i64::from(c.n_prev)))
            && self.limiting == (c.flags & 0x04 != 0)
    }
}

/// The shipped robot's integers (SERIAL.md section 9).
fn shipped() -> DcParams {
    DcParams {
        pwm_max: 255,
        dead_band: 1,
        kp_q8: [179; 3],
        ki_q16: [983; 3],
        kd_q8: [1280; 3],
        derivative_alpha_q16: 3121,
        current_alpha_q16: 16384,
        limiter_gain_q12: 4595,
        margin_q4: 182,
        overcurrent_q4: 16368,
        adc_zero_q4: [8192; 3],
        compliance: 1,
        as_printed: 0,
    }
}

fn pick(rng: &mut Rng, lo: i64, hi: i64) -> i64 {
    lo + ((rng.uniform() * (hi - lo + 1) as f64) as i64).min(hi - lo)
}

fn random_params(rng: &mut Rng) -> DcParams {
    let u16r = |rng: &mut Rng, lo: i64, hi: i64| pick(rng, lo, hi) as u16;
    if rng.uniform() < 0.3 {
        return shipped();
    }
    DcParams {
        pwm_max: u16r(rng, 1, 255),
        dead_band: u16r(rng, 0, 4),
        kp_q8: [0; 3].map(|_: u16| u16r(rng, 0, 65535)),
        ki_q16: [0; 3].map(|_: u16| u16r(rng, 0, 65535)),
        kd_q8: [0; 3].map(|_: u16| u16r(rng, 0, 65535)),
        derivative_alpha_q16: u16r(rng, 0, 65535),
        current_alpha_q16: u16r(rng, 1, 65535),
        limiter_gain_q12: u16r(rng, 0, 65535),
        margin_q4: u16r(rng, 0, 2000),
        overcurrent_q4: u16r(rng, 1, 16368),
        adc_zero_q4: [0; 3].map(|_: u16| u16r(rng, 0, 16368)),
        compliance: u8::from(rng.uniform() < 0.8),
        as_printed: u8::from(rng.uniform() < 0.3),
    }
}

#[test]
fn control_c_is_section_9_to_the_bit_over_a_million_random_ticks() {
    let mut rng = Rng::new(2560);
    let mut ticks = 0u64;
    let mut seen = [0u64; 4]; // limiting, saturated, dead band, overflowing error
    for _run in 0..200 {
        let mut p = random_params(&mut rng);
        let mut c = [CJoint::new(); 3];
        let mut r = [Reference::default(); 3];
        let mut n = [0i32; 3];
        let mut sp = [DcSetpoint::default(); 3];
        let mut scale = DC_FF_FULL;
        for step in 0..5000 {
            if rng.uniform() < 0.002 {
                p = random_params(&mut rng);
            }
            scale = if rng.uniform() < 0.002 {
                0
            } else {
                ramp(scale, 328)
            };
            for j in 0..3 {
                // Encoder motion, now and then a jump (homing), rarely the extremes of int32.
                let u = rng.uniform();
                n[j] = if u < 0.001 {
                    if rng.uniform() < 0.5 {
                        i32::MIN
                    } else {
                        i32::MAX
                    }
                } else if u < 0.005 {
                    pick(&mut rng, -100_000, 100_000) as i32
                } else {
                    n[j].saturating_add(pick(&mut rng, -3, 3) as i32)
                };
                if step % 97 == 0 || rng.uniform() < 0.003 {
                    let pm = i64::from(p.pwm_max);
                    sp[j] = DcSetpoint {
                        target: if rng.uniform() < 0.01 {
                            pick(&mut rng, i64::from(i32::MIN), i64::from(i32::MAX)) as i32
                        } else {
                            n[j].saturating_add(pick(&mut rng, -400, 400) as i32)
                        },
                        ff: pick(&mut rng, -pm, pm) as i16,
                        ie: pick(&mut rng, -32767, 32767) as i16,
                        limit: u8::from(rng.uniform() < 0.7),
                    };
                }
                let adc = if rng.uniform() < 0.01 {
                    pick(&mut rng, 0, 65535) as u16
                } else {
                    pick(&mut rng, 380, 640) as u16
                };
                if rng.uniform() < 0.0005 {
                    c[j].reset();
                    r[j] = Reference::default();
                }
                if rng.uniform() < 0.0005 {
                    let pwm = pick(&mut rng, -255, 255) as i16;
                    c[j].adopt(pwm);
                    r[j] = Reference {
                        acc: i64::from(pwm) << 16,
                        i_f: r[j].i_f,
                        cur_started: r[j].cur_started,
                        ..Reference::default()
                    };
                }
                let jj = j as u8;
                assert_eq!(c[j].current(&p, jj, adc), r[j].current(&p, j, adc));
                let got = c[j].pid_scaled(&p, jj, n[j], &sp[j], scale);
                let want = r[j].pid(&p, j, n[j], &sp[j], scale);
                assert_eq!(
                    got, want,
                    "PWM of joint {j} at tick {ticks}: {p:?} {:?}",
                    sp[j]
                );
                assert!(
                    r[j].matches(&c[j].state),
                    "state at tick {ticks}: {:?}",
                    c[j].state
                );
                seen[0] += u64::from(r[j].limiting);
                seen[1] += u64::from(i64::from(want).abs() == i64::from(p.pwm_max));
                seen[2] += u64::from(
                    (i64::from(sp[j].target) - i64::from(n[j])).abs() < i64::from(p.dead_band),
                );
                seen[3] += u64::from((i64::from(sp[j].target) - i64::from(n[j])).abs() > 32767);
                ticks += 1;
            }
        }
    }
    assert!(ticks >= 1_000_000);
    assert!(
        seen.iter().all(|&s| s > 1000),
        "every path taken often: {seen:?}"
    );
}

fn hold(target: i32, ff: i16, ie: i16, limit: bool) -> DcSetpoint {
    DcSetpoint {
        target,
        ff,
        ie,
        limit: u8::from(limit),
    }
}

#[test]
fn a_varying_feedforward_reaches_the_coil_as_it_varies() {
    // The defect this loop was written against: with the feedforward absorbed into the
    // integrator ("bumpless"), a changing feedforward never reached the output.
    let p = DcParams {
        kp_q8: [0; 3],
        ki_q16: [0; 3],
        kd_q8: [0; 3],
        ..shipped()
    };
    let mut j = CJoint::new();
    for k in 0..200i16 {
        let ff = (k % 50) * 3 - 60;
        j.current(&p, 0, 512);
        assert_eq!(j.pid(&p, 0, 0, &hold(0, ff, 0, true)), ff);
    }
}

#[test]
fn the_dead_band_pauses_the_integral_while_p_and_d_act() {
    // The integral alone: an error inside the band (|e| < 2) leaves the output where it is, one
    // at the band's edge integrates.
    let p = DcParams {
        dead_band: 2,
        kp_q8: [0; 3],
        kd_q8: [0; 3],
        ki_q16: [6554; 3], // 0.1 PWM per count and tick
        ..shipped()
    };
    let mut j = CJoint::new();
    for _ in 0..100 {
        j.current(&p, 0, 512);
        assert_eq!(
            j.pid(&p, 0, 9, &hold(10, 40, 0, false)),
            40,
            "inside the band"
        );
    }
    let mut last = 0;
    for _ in 0..100 {
        j.current(&p, 0, 512);
        last = j.pid(&p, 0, 8, &hold(10, 40, 0, false));
    }
    assert_eq!(last, 60, "0.2 PWM per tick at 2 counts");
    // P: the error stepping into the band moves the output by kp times the step, and back out
    // by as much: no ratchet.
    let p = DcParams {
        dead_band: 2,
        ki_q16: [0; 3],
        kd_q8: [0; 3],
        kp_q8: [256; 3], // 1 PWM per count
        ..shipped()
    };
    let mut j = CJoint::new();
    j.current(&p, 0, 512);
    let first = j.pid(&p, 0, 0, &hold(3, 0, 0, false));
    for _ in 0..50 {
        j.current(&p, 0, 512);
        assert_eq!(
            j.pid(&p, 0, 2, &hold(3, 0, 0, false)),
            first - 2,
            "into the band"
        );
        j.current(&p, 0, 512);
        assert_eq!(j.pid(&p, 0, 0, &hold(3, 0, 0, false)), first, "and out");
    }
}

#[test]
fn after_a_reset_the_feedforward_ramps_in_over_200_ticks() {
    let p = DcParams {
        kp_q8: [0; 3],
        ki_q16: [0; 3],
        kd_q8: [0; 3],
        ..shipped()
    };
    let mut j = CJoint::new();
    let mut scale = 0;
    let mut out = Vec::new();
    for _ in 0..210 {
        j.current(&p, 0, 512);
        out.push(j.pid_scaled(&p, 0, 0, &hold(0, 100, 0, false), scale));
        scale = ramp(scale, 328);
    }
    assert_eq!(out[0], 0, "the first tick after a reset applies none");
    assert!(out.windows(2).all(|w| (0..=1).contains(&(w[1] - w[0]))));
    assert_eq!(out[100], 50, "half way: (100·328·100 + 2^15) >> 16");
    assert_eq!(out[199], 100);
    assert_eq!(scale, DC_FF_FULL);
}

#[test]
fn the_output_saturates_and_the_integrator_does_not_wind_up_beyond_it() {
    let p = shipped();
    let mut j = CJoint::new();
    for _ in 0..5000 {
        j.current(&p, 0, 512);
        assert!(j.pid(&p, 0, 0, &hold(300, 30, 0, false)) <= 255);
    }
    assert_eq!(j.state.acc, (255 - 30) << 16, "acc + ff pinned at pwm_max");
    // Nearly there (one count: outside the dead band), the output leaves saturation on the tick
    // the error changes: no wound-up integral to unwind.
    j.current(&p, 0, 512);
    let out = j.pid(&p, 0, 299, &hold(300, 30, 0, false));
    assert!(out < 100, "{out}");
}

#[test]
fn the_current_limit_pauses_the_pid_and_steps_the_pwm_back_only_while_it_pushes_outward() {
    let p = shipped();
    let mut j = CJoint::new();
    // 60 ADC counts above the zero (about 1.6 A), 0 expected: far outside the 182/16 band.
    for _ in 0..20 {
        j.current(&p, 0, 572);
    }
    let before = j.pid(&p, 0, 0, &hold(0, 0, 0, true));
    let acc = j.state.acc;
    j.current(&p, 0, 572);
    let pushing = j.pid(&p, 0, 0, &hold(100, 0, 0, true));
    assert!(
        j.limiting(),
        "the PID would push the current further out: paused"
    );
    assert!(j.state.acc < acc, "stepped back");
    assert!(pushing <= before);
    j.current(&p, 0, 572);
    j.pid(&p, 0, 0, &hold(-100, 0, 0, true));
    assert!(!j.limiting(), "the PID backs off: it runs");
    j.current(&p, 0, 572);
    j.pid(&p, 0, 0, &hold(100, 0, 0, false));
    assert!(!j.limiting(), "LIMIT clear: never paused");
}

#[test]
fn reset_clears_everything_and_adopt_keeps_only_the_current_filter() {
    let p = shipped();
    let mut j = CJoint::new();
    for _ in 0..50 {
        j.current(&p, 0, 600);
        j.pid(&p, 0, 5, &hold(50, 10, 0, false));
    }
    j.adopt(-20);
    assert_eq!(j.state.acc, -20 << 16);
    assert_ne!(j.state.i_f, 0, "the filter runs on");
    assert_eq!(j.state.flags & 0x01, 0, "no PID history");
    j.reset();
    assert_eq!(j.state, DcJoint::default());
    assert!(!j.current(&p, 0, 1023), "within the overcurrent threshold");
    assert_eq!(j.state.i_f, 16 * 1023 - 8192);
}
