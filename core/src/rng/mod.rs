//! A small seeded random number generator for sensor noise: the same seed gives the same run, on
//! every platform, with no dependency. Not for cryptography.

mod ziggurat;

/// xoshiro256++ (Blackman and Vigna), seeded through SplitMix64.
#[derive(Debug, Clone)]
pub struct Rng {
    s: [u64; 4],
}

impl Rng {
    /// A generator whose whole sequence is fixed by `seed`.
    pub fn new(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self {
            s: [next(), next(), next(), next()],
        }
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        // The top 53 bits fill an f64 mantissa exactly.
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (mean 0, standard deviation 1), by the ziggurat method ([`ziggurat`]).
    pub fn normal(&mut self) -> f64 {
        ziggurat::normal(|| self.next_u64())
    }
}

#[cfg(test)]
mod tests {
    use super::Rng;

    #[test]
    fn same_seed_same_sequence() {
        let (mut a, mut b) = (Rng::new(7), Rng::new(7));
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
        assert_ne!(Rng::new(7).next_u64(), Rng::new(8).next_u64());
    }

    #[test]
    fn normal_has_unit_variance() {
        let mut rng = Rng::new(1);
        let n = 200_000;
        let samples: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let mean = samples.iter().sum::<f64>() / f64::from(n);
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / f64::from(n);
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        let u: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn normal_follows_the_gaussian_cdf_into_the_tails() {
        // Φ at whole σ (tables), the fourth moment, and the share beyond the ziggurat's R = 3.4426
        // (drawn from its tail: 2 (1 − Φ(R)) = 5.76e-4), each within about 5 standard errors.
        let mut rng = Rng::new(3);
        let n = 400_000;
        let samples: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
        let share = |f: &dyn Fn(f64) -> bool| {
            samples.iter().filter(|&&x| f(x)).count() as f64 / f64::from(n)
        };
        for (at, phi) in [
            (-3.0, 0.001_350),
            (-2.0, 0.022_750),
            (-1.0, 0.158_655),
            (0.0, 0.5),
            (1.0, 0.841_345),
            (2.0, 0.977_250),
            (3.0, 0.998_650),
        ] {
            let below = share(&|x| x < at);
            let se = (phi * (1.0 - phi) / f64::from(n)).sqrt();
            assert!(
                (below - phi).abs() < 5.0 * se,
                "P(x < {at}) = {below}, Φ = {phi}"
            );
        }
        let tail = share(&|x: f64| x.abs() > 3.442_619_855_899);
        assert!(
            (tail - 5.76e-4).abs() < 5.0 * (5.76e-4 / f64::from(n)).sqrt(),
            "{tail}"
        );
        let kurtosis = samples.iter().map(|x| x.powi(4)).sum::<f64>() / f64::from(n);
        assert!((kurtosis - 3.0).abs() < 0.06, "E[x⁴] = {kurtosis}");
        assert!(samples.iter().all(|x| x.is_finite()));
        let (mut a, mut b) = (Rng::new(9), Rng::new(9));
        assert!((0..1000).all(|_| a.normal().to_bits() == b.normal().to_bits()));
    }
}
