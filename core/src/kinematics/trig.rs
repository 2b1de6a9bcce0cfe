//! sin and cos for the joint angles, without the general argument reduction of the C library.
//!
//! The simulator and the supervisor evaluate sin θ1 and cos θ1 of every leg several times a control
//! cycle (the elbows, their rates, the springs), and `sin_cos` from libm costs more than the rest of
//! an elbow's arithmetic: it must reduce any argument modulo π/2 first. The joint angles live in a
//! 15° stroke, so for |x| ≤ π/4 the polynomial kernels alone suffice. They are the fdlibm kernels
//! (`__kernel_sin`, `__kernel_cos`, Sun Microsystems, freely redistributable), accurate to within an
//! ulp on that interval; anything larger goes to the standard library.

// The kernels' coefficients as fdlibm prints them: more digits than an f64 holds, each rounding to the
// f64 fdlibm uses (its comments give the bits), so a reader can check them against the source.
#![allow(clippy::excessive_precision)]

use std::f64::consts::FRAC_PI_4;

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x, cos x), as [`f64::sin_cos`] to within an ulp.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // The comparison is false for NaN, which then takes the library's path.
    if x.abs() <= FRAC_PI_4 {
        let z = x * x;
        let w = z * z;
        let sin_tail = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let sin = x + z * x * (S1 + z * sin_tail);
        let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let one_minus = 1.0 - hz;
        let cos = one_minus + (((1.0 - one_minus) - hz) + z * r);
        (sin, cos)
    } else {
        x.sin_cos()
    }
}

const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-1,
    -1.999_999_999_987_648_324_76e-1,
    1.428_571_427_250_346_637_11e-1,
    -1.111_111_040_546_235_578_80e-1,
    9.090_887_133_436_506_561_96e-2,
    -7.691_876_205_044_829_994_95e-2,
    6.661_073_137_387_531_206_69e-2,
    -5.833_570_133_790_573_486_45e-2,
    4.976_877_994_615_932_360_17e-2,
    -3.653_157_274_421_691_552_70e-2,
    1.628_582_011_536_578_236_23e-2,
];

/// atan2(y, x), as [`f64::atan2`] to within a few ulps. A joint angle is the angle of a vector a
/// few degrees from +x: there (x > 0, |y| < 7/16 x) fdlibm's `atan` polynomial alone suffices, on
/// the quotient y/x; anything else goes to the standard library.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    // False for NaN, which then takes the library's path.
    if x > 0.0 && y.abs() < 0.4375 * x {
        let t = y / x;
        let z = t * t;
        let w = z * z;
        let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
        let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
        t - t * (s1 + s2)
    } else {
        y.atan2(x)
    }
}

/// x − ⌊x⌋, the part of a count of turns or periods that is not whole: through the integer cast,
/// where `rem_euclid`'s `fmod` loops over the quotient's bits (a simulated hour is 75 million PWM
/// periods) and `floor` is a libm call on baseline x86-64. 0 for what is not finite, and for
/// |x| ≥ 9·10¹⁸ (whole already: every f64 beyond 2⁵³ is).
#[inline]
pub fn fraction(x: f64) -> f64 {
    if !x.is_finite() || x.abs() >= 9.0e18 {
        return 0.0;
    }
    let f = x - (x as i64) as f64;
    if f < 0.0 { f + 1.0 } else { f }
}

/// (sin 2πt, cos 2πt) for t in [0, 1), as [`f64::sin_cos`] of 2πt to within an ulp or two: the
/// reduction to a quarter turn is exact in t (4t and its nearest whole number are exact), so only
/// the kernels remain. For the circle trajectory's phase, counted in turns.
#[inline]
pub fn sin_cos_turn(t: f64) -> (f64, f64) {
    let quarters = 4.0 * t;
    let q = quarters.round();
    if !(0.0..=4.0).contains(&q) {
        return (std::f64::consts::TAU * t).sin_cos();
    }
    let (s, c) = sin_cos((quarters - q) * std::f64::consts::FRAC_PI_2);
    // q is 0 to 4: a whole number of quarter turns.
    match q as u8 {
        1 => (c, -s),
        2 => (-s, -c),
        3 => (-c, s),
        _ => (s, c),
    }
}

#[cfg(test)]
mod tests {
    use super::{fraction, sin_cos, sin_cos_turn};

    #[test]
    fn fraction_is_x_less_its_floor() {
        for x in [0.0, 0.25, 1.0, 2.75, -0.25, -3.5, 4.5e15 + 0.5, 1e17, -1e17] {
            assert_eq!(fraction(x), x - x.floor(), "{x}");
        }
        assert_eq!(fraction(f64::NAN), 0.0);
        assert_eq!(fraction(f64::INFINITY), 0.0);
        assert_eq!(fraction(1e300), 0.0);
    }

    #[test]
    fn atan2_agrees_with_the_library() {
        let mut a = -1.2f64;
        while a < 1.2 {
            for r in [1e-3, 0.09, 1.0, 250.0] {
                let (y, x) = (r * a.sin(), r * a.cos());
                let (mine, lib) = (super::atan2(y, x), y.atan2(x));
                assert!(
                    (mine - lib).abs() <= 4.0 * f64::EPSILON * lib.abs().max(1e-300),
                    "atan2({y}, {x}): {mine} vs {lib}"
                );
            }
            a += 1.0 / 1021.0;
        }
        assert_eq!(super::atan2(0.0, 1.0), 0.0);
        assert!(super::atan2(f64::NAN, 1.0).is_nan());
        assert_eq!(super::atan2(1.0, -1.0), 1.0f64.atan2(-1.0));
    }

    #[test]
    fn a_turn_agrees_with_the_library() {
        let mut t = 0.0;
        while t < 1.0 {
            let (s, c) = sin_cos_turn(t);
            let (s0, c0) = (std::f64::consts::TAU * t).sin_cos();
            assert!(
                (s - s0).abs() <= 4.0 * f64::EPSILON,
                "sin at {t}: {s} vs {s0}"
            );
            assert!(
                (c - c0).abs() <= 4.0 * f64::EPSILON,
                "cos at {t}: {c} vs {c0}"
            );
            t += 1.0 / 4099.0;
        }
    }

    #[test]
    fn agrees_with_the_library_to_an_ulp_or_two() {
        let ulp = |v: f64| (v.abs() * f64::EPSILON).max(f64::MIN_POSITIVE);
        let mut x = -1.0;
        while x <= 1.0 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() <= 2.0 * ulp(s0), "sin {x}: {s} vs {s0}");
            assert!((c - c0).abs() <= 2.0 * ulp(c0), "cos {x}: {c} vs {c0}");
            x += 1.0 / 4096.0 + 1e-9;
        }
        for x in [0.0, -0.0, 1e-300, 3.0, -7.5, 1e6] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() <= 2.0 * ulp(s0) && (c - c0).abs() <= 2.0 * ulp(c0));
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }
}
