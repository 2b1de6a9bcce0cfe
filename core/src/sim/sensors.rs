//! The bench's sensors: quadrature encoders counting whole counts, and ACS712 Hall current sensors
//! read by a 10-bit ADC, each with the imperfections its data sheet gives, and noise from a seeded
//! generator.

use super::pwm_ripple::PwmRipple;
use crate::rng::Rng;
use crate::robot::RobotDescription;

/// One quadrature encoder on an actuator shaft. Incremental: it counts from zero at power-on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoder {
    counts_per_radian: f64,
    /// The true angle at power-on, where it counts from.
    zero: f64,
    /// The angle the firmware takes the power-on position to be: the true one less the joint's
    /// encoder zero error (`plant.encoder_zero`).
    assumed_zero: f64,
}

impl Encoder {
    /// The encoder of joint `leg`, reading zero at true angle `zero` (the joint's angle at
    /// power-on). The angles it reports are off by the joint's `plant.encoder_zero`: the firmware
    /// believes the power-on position to be the nominal one.
    pub fn new(robot: &RobotDescription, leg: usize, zero: f64) -> Self {
        let error = robot.plant.encoder_zero.get(leg).copied().unwrap_or(0.0);
        Self {
            counts_per_radian: robot.sensors.counts_per_radian(),
            zero,
            assumed_zero: zero - error,
        }
    }

    /// The count at true angle `theta`. The power-on angle sits in the middle of count 0's window
    /// (any position within it reads 0, and the middle is the unbiased choice), and each further
    /// edge adds or removes one count.
    pub fn count(&self, theta: f64) -> i32 {
        let position = (theta - self.zero) * self.counts_per_radian + 0.5;
        // ⌊position⌋ from the saturating cast's truncation (NaN gives 0, as before): `floor` is a
        // library call on baseline x86-64, three a cycle. A joint stays within its stroke plus
        // stop penetration, a few hundred counts.
        let whole = position as i32;
        if f64::from(whole) > position {
            whole.saturating_sub(1)
        } else {
            whole
        }
    }

    /// The angle the firmware computes from a count.
    pub fn angle(&self, count: i32) -> f64 {
        self.assumed_zero + f64::from(count) / self.counts_per_radian
    }
}

/// One ACS712 current sensor and its ADC channel.
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentSensor {
    /// Actual sensitivity, V/A: nominal × (1 + gain error).
    sensitivity: f64,
    /// Output at zero current, V.
    zero_volts: f64,
    /// Noise standard deviation, V.
    sigma: f64,
    /// ADC full-scale count + 1 (1024 for 10 bits).
    adc_steps: f64,
    adc_reference: f64,
    /// Volts per ampere the firmware assumes.
    nominal_sensitivity: f64,
    /// The firmware's zero-current reading, counts, calibrated at power-on.
    zero_counts: f64,
    /// The coil's PWM ripple as this sensor sees it, and which ADC channel it is.
    ripple: PwmRipple,
    channel: usize,
}

/// ADC samples averaged at power-on, coils off, to calibrate each sensor's offset.
const CALIBRATION_SAMPLES: u32 = 256;

impl CurrentSensor {
    /// The sensor of actuator `leg`, with that unit's gain error and offset from `[plant]`, its
    /// offset calibrated with `rng` (as the firmware does at power-on with the coils off). With
    /// `noise` false the output is noiseless.
    pub fn new(robot: &RobotDescription, leg: usize, noise: bool, rng: &mut Rng) -> Self {
        let s = &robot.sensors;
        let p = &robot.plant;
        let gain_error = p.current_gain_error.get(leg).copied().unwrap_or(0.0);
        let offset = p.current_offset.get(leg).copied().unwrap_or(0.0);
        let mut sensor = Self {
            sensitivity: s.current_sensitivity * (1.0 + gain_error),
            zero_volts: 0.5 * s.adc_reference + offset,
            // Peak-to-peak noise of a Gaussian, read off a scope, spans about ±3σ.
            sigma: if noise { s.current_noise_pp / 6.0 } else { 0.0 },
            adc_steps: f64::from(1u32 << s.adc_bits),
            adc_reference: s.adc_reference,
            nominal_sensitivity: s.current_sensitivity,
            zero_counts: 0.0,
            ripple: PwmRipple::new(robot),
            channel: leg,
        };
        let sum: f64 = (0..CALIBRATION_SAMPLES)
            .map(|_| f64::from(sensor.sample(0.0, rng)))
            .sum();
        sensor.zero_counts = sum / f64::from(CALIBRATION_SAMPLES);
        sensor
    }

    /// The sensor's analog output for a (band-limited) current `amps`, V, noise included.
    pub fn output(&self, amps: f64, rng: &mut Rng) -> f64 {
        let noise = if self.sigma > 0.0 {
            self.sigma * rng.normal()
        } else {
            0.0
        };
        self.zero_volts + self.sensitivity * amps + noise
    }

    /// One ADC conversion of the output: ⌊V·2ⁿ/V_ref⌋, clamped to the converter's range.
    pub fn sample(&self, amps: f64, rng: &mut Rng) -> u16 {
        let counts = self.output(amps, rng) * self.adc_steps / self.adc_reference;
        // Clamped first, the cast's truncation is the floor (and NaN reads 0, as before).
        counts.clamp(0.0, self.adc_steps - 1.0) as u16
    }

    /// One ADC conversion at time `t` while the bridge drives `pwm`: the band-limited mean current
    /// `amps` plus the PWM ripple the sensor passes, at the phase of the period the ADC lands on.
    pub fn sample_driven(&self, amps: f64, pwm: i16, t: f64, rng: &mut Rng) -> u16 {
        let ripple = self.ripple.sensed(pwm, self.ripple.phase(self.channel, t));
        self.sample(amps + ripple, rng)
    }

    /// The current the firmware computes from a reading, A.
    pub fn current(&self, counts: u16) -> f64 {
        (f64::from(counts) - self.zero_counts) * (self.adc_reference / self.adc_steps)
            / self.nominal_sensitivity
    }

    /// Amperes per ADC count as the firmware converts them.
    pub fn amps_per_count(&self) -> f64 {
        self.adc_reference / self.adc_steps / self.nominal_sensitivity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot() -> RobotDescription {
        RobotDescription::vca_delta()
    }

    #[test]
    fn encoders_count_whole_counts_of_8000_per_turn() {
        let e = Encoder::new(&robot().ideal(), 0, 0.0);
        let per_count = std::f64::consts::TAU / 8000.0;
        assert_eq!(e.count(0.0), 0);
        assert_eq!(e.count(0.49 * per_count), 0);
        assert_eq!(e.count(0.51 * per_count), 1);
        assert_eq!(e.count(-0.51 * per_count), -1);
        assert_eq!(e.count(10.0 * per_count), 10);
        assert!((e.angle(10) - 10.0 * per_count).abs() < 1e-15);
        let mut x1 = robot().ideal();
        x1.sensors.encoder_decoding = 1;
        assert_eq!(
            Encoder::new(&x1, 0, 0.0).count(10.0 * per_count),
            3,
            "×1 decoding: 2000 per turn"
        );
    }

    #[test]
    fn an_encoder_zero_error_shifts_every_reported_angle() {
        let r = robot();
        let error = r.plant.encoder_zero[1];
        assert!(error != 0.0, "the shipped robot has one");
        let e = Encoder::new(&r, 1, 0.1);
        assert_eq!(e.count(0.1), 0);
        assert!((e.angle(0) - (0.1 - error)).abs() < 1e-15);
        assert!((e.angle(7) - e.angle(0) - 7.0 / r.sensors.counts_per_radian()).abs() < 1e-15);
    }

    #[test]
    fn offset_and_noise_are_what_the_description_says() {
        let r = robot();
        let mut rng = Rng::new(42);
        let sensor = CurrentSensor::new(&r, 2, true, &mut rng);
        let n = 100_000;
        let volts: Vec<f64> = (0..n).map(|_| sensor.output(0.0, &mut rng)).collect();
        let mean = volts.iter().sum::<f64>() / f64::from(n);
        let sd = (volts.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / f64::from(n)).sqrt();
        assert!(
            (mean - 2.5 - r.plant.current_offset[2]).abs() < 1e-4,
            "offset {mean}"
        );
        assert!(
            (6.0 * sd - r.sensors.current_noise_pp).abs() < 0.02 * r.sensors.current_noise_pp,
            "p-p {}",
            6.0 * sd
        );

        // Through the ADC: whole counts, 4.9 mV each, the same offset and noise once quantisation
        // (a uniform error of one count, variance 1/12) is taken out.
        let lsb = 5.0 / 1024.0;
        let counts: Vec<f64> = (0..n)
            .map(|_| f64::from(sensor.sample(0.0, &mut rng)))
            .collect();
        let mean = counts.iter().sum::<f64>() / f64::from(n);
        let var = counts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / f64::from(n);
        let sd = (var - 1.0 / 12.0).max(0.0).sqrt() * lsb;
        assert!(
            ((mean + 0.5) * lsb - 2.5 - r.plant.current_offset[2]).abs() < 0.5e-3,
            "ADC offset"
        );
        assert!(
            (6.0 * sd - r.sensors.current_noise_pp).abs() < 0.1 * r.sensors.current_noise_pp,
            "ADC p-p {}",
            6.0 * sd
        );
    }

    #[test]
    fn readings_convert_back_with_the_gain_error_and_the_calibrated_offset() {
        let r = robot();
        let mut rng = Rng::new(1);
        let sensor = CurrentSensor::new(&r, 1, false, &mut rng);
        assert!(
            (sensor.amps_per_count() - 0.0264).abs() < 1e-4,
            "about 26 mA per count"
        );
        for amps in [-2.0, -0.3, 0.0, 0.7, 1.2, 3.0] {
            let read = sensor.current(sensor.sample(amps, &mut rng));
            let expected = amps * (1.0 + r.plant.current_gain_error[1]);
            assert!(
                (read - expected).abs() <= sensor.amps_per_count(),
                "{amps} A read as {read} A"
            );
        }
        // Beyond the ADC's range the reading saturates.
        assert_eq!(sensor.sample(100.0, &mut rng), 1023);
        assert_eq!(sensor.sample(-100.0, &mut rng), 0);
    }

    #[test]
    fn same_seed_same_noise() {
        let r = robot();
        let (mut a, mut b) = (Rng::new(9), Rng::new(9));
        let (sa, sb) = (
            CurrentSensor::new(&r, 0, true, &mut a),
            CurrentSensor::new(&r, 0, true, &mut b),
        );
        for _ in 0..1000 {
            assert_eq!(sa.sample(1.0, &mut a), sb.sample(1.0, &mut b));
        }
    }
}
