//! Standard normal samples by the ziggurat method (Marsaglia and Tsang 2000, in Doornik's form,
//! "An Improved Ziggurat Method to Generate Normal Random Samples", 2005: 128 layers, the tail
//! beyond R by Marsaglia's exponential rejection). 98.8% of samples cost one 64-bit draw, a table
//! look-up, a multiply and a compare; the rest a wedge test (two exp) or the tail (two ln). Box-Muller
//! paid a logarithm, a square root and a sine and cosine for every two, which was a tenth of the
//! simulator's control cycle (three current sensors a cycle).

use std::sync::OnceLock;

/// Layers.
const LAYERS: usize = 128;
/// Where the tail begins: the base layer's right edge.
const R: f64 = 3.442_619_855_899;
/// Each layer's area (under e^(−x²/2), unnormalised).
const V: f64 = 9.912_563_035_262_17e-3;

/// The layers' right edges x_i (x_0 the base layer's equivalent width V / f(R), x_1 = R, x_128 =
/// 0) and the ratios x_(i+1) / x_i: a uniform u in (−1, 1) with |u| < ratio_i lies under the
/// curve for certain.
struct Tables {
    x: [f64; LAYERS + 1],
    ratio: [f64; LAYERS],
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        let mut f = (-0.5 * R * R).exp();
        x[0] = V / f;
        x[1] = R;
        for i in 2..LAYERS {
            x[i] = (-2.0 * (V / x[i - 1] + f).ln()).sqrt();
            f = (-0.5 * x[i] * x[i]).exp();
        }
        let mut ratio = [0.0; LAYERS];
        for i in 0..LAYERS {
            ratio[i] = x[i + 1] / x[i];
        }
        Tables { x, ratio }
    })
}

/// One standard normal sample from the 64-bit draws of `next` (uniforms from the top 53 bits;
/// the layer from the low 7, which the uniform does not use).
pub(super) fn normal(mut next: impl FnMut() -> u64) -> f64 {
    let t = tables();
    let uniform = |bits: u64| (bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
    loop {
        let bits = next();
        let u = 2.0 * uniform(bits) - 1.0;
        let i = (bits & 0x7f) as usize;
        if u.abs() < t.ratio[i] {
            return u * t.x[i];
        }
        if i == 0 {
            // The tail beyond R: x = R + E₁/R accepted with probability e^(−E₁²/(2R²)).
            loop {
                let e1 = -(1.0 - uniform(next())).ln() / R;
                let e2 = -(1.0 - uniform(next())).ln();
                if 2.0 * e2 >= e1 * e1 {
                    return if u < 0.0 { -(R + e1) } else { R + e1 };
                }
            }
        }
        // The wedge between layer i's rectangle and the curve.
        let x = u * t.x[i];
        let f0 = (-0.5 * (t.x[i] * t.x[i] - x * x)).exp();
        let f1 = (-0.5 * (t.x[i + 1] * t.x[i + 1] - x * x)).exp();
        if f1 + uniform(next()) * (f0 - f1) < 1.0 {
            return x;
        }
    }
}
