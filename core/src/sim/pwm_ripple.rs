//! The H-bridge's PWM seen by the current sensor: the coil current ripples around its mean at the
//! PWM frequency, and the ACS712 reading the ADC takes lands somewhere on that ripple.
//!
//! **The drive.** The firmware (`firmware/src/periph.c`) drives each bridge sign-magnitude: the two
//! direction pins (IN_A/IN_B) give the polarity, Timer4's fast PWM (TOP = 764, no prescaler:
//! 16 MHz / 765 = 20.92 kHz, [`FIRMWARE_PWM_FREQUENCY`]) gates the bridge, duty D = |pwm|/255. In
//! the off-time the coil is assumed shorted through the low sides (slow decay; the Hercules
//! driver's data sheet is not in the reference, and its brake-on-PWM-low is the usual wiring), so
//! the coil sees V_s for D·T and 0 for (1 − D)·T.
//!
//! **The ripple.** With L/R ≫ T = 1/f the current is nearly constant over a period, so the back-EMF
//! and R·i are constant too and the mean applied voltage D·V_s balances them. The on-time slope is
//! then (V_s − D V_s)/L for D·T and the off-time slope −D V_s/L for (1 − D)·T: a triangle of
//!
//!   Δi_pp = V_s · D (1 − D) / (L f)       (sign-magnitude; largest at D = ½: V_s / (4 L f)),
//!
//! rising during the on-time for positive PWM, falling for negative. Locked-antiphase drive (±V_s
//! with duty D', mean (2D' − 1) V_s) would give 2 V_s D'(1 − D')/(L f) = V_s (1 − d²)/(2 L f) at a net
//! duty d, four times more at d = 0 and largest exactly where the robot rests: a reason to drive
//! sign-magnitude. The exact RL ripple, (V_s/R)(1 − e^{−DT/τ})(1 − e^{−(1−D)T/τ})/(1 − e^{−T/τ}),
//! differs from the linear one by about (T/τ)²/12: 0.02 % for this coil (τ = L/R = 0.5 ms,
//! T = 48 µs), so the linear triangle is used. Shipped robot at D = ½: 12 V / (4 · 2 mH · 20.92 kHz)
//! = 72 mA peak to peak, under three ADC counts (26 mA each).
//!
//! **Where it matters: at the sensor.** The mean current (the torque) is the plant's exact coil
//! integration and is not touched here. The ripple goes through the ACS712's first-order bandwidth
//! (2 kHz with its 47 nF capacitor: about a tenth of the ripple passes) and is read where the ADC
//! samples it. This is the periodic steady state of that filter driven by the triangle, solved in
//! closed form per segment. The ADC runs free (its conversion-complete interrupt starts the next
//! channel, 104 µs a conversion) and is not triggered by Timer4, so its sample lands at a phase of
//! the PWM period that walks from sample to sample: the model takes the phase of channel j's
//! sample at time t as frac(f · (t − j · 104 µs)). At the 1 kHz tick that advances 0.915 periods a
//! tick, so the phase wanders through the whole period every dozen ticks, as on the bench.

use crate::kinematics::trig::fraction;
use crate::robot::RobotDescription;

/// Timer4's PWM frequency in the firmware: 16 MHz / (TOP + 1) with TOP = 3 · 255 − 1, Hz.
pub const FIRMWARE_PWM_FREQUENCY: f64 = 16.0e6 / 765.0;
/// One ADC conversion of the firmware's free-running ADC (13 clocks at 16 MHz / 128), s: how far
/// apart the three channels are sampled.
pub const ADC_CONVERSION: f64 = 13.0 * 128.0 / 16.0e6;

/// The PWM ripple of one robot's coils as its current sensors see it.
///
/// Everything but the phase depends only on |pwm|, so the filtered triangle's segments are worked
/// out once per duty in [`PwmRipple::new`] (`pwm_max + 1` entries): a reading then costs one `exp`,
/// where solving the period's steady state per sample cost three and a fifth of the control cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct PwmRipple {
    supply_voltage: f64,
    inductance: f64,
    frequency: f64,
    pwm_max: f64,
    /// The sensor's corner, rad/s.
    omega: f64,
    /// 1 / `frequency`, s.
    period: f64,
    /// The filtered triangle per |pwm| (index), `None` where there is no ripple.
    shapes: Vec<Option<Shape>>,
}

/// One duty's periodic steady state of the sensor's filter driven by the triangle, as
/// y(t) = `rise[0]` + a t + `rise[1]` e^{−ωt} for t < `t1` (rising at slope a), and
/// y(s) = `fall[0]` − b s + `fall[1]` e^{−ωs} for s = t − `t1` (falling at slope b).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Shape {
    t1: f64,
    a: f64,
    b: f64,
    rise: [f64; 2],
    fall: [f64; 2],
}

impl PwmRipple {
    /// The ripple of `robot`'s coils (its nominal inductance and supply; the ripple does not depend
    /// on R to first order) at `electronics.pwm_frequency`, through `sensors.current_bandwidth`.
    pub fn new(robot: &RobotDescription) -> Self {
        let mut ripple = Self {
            supply_voltage: robot.electronics.supply_voltage,
            inductance: robot.actuator.inductance,
            frequency: robot.electronics.pwm_frequency,
            pwm_max: f64::from(robot.electronics.pwm_max.max(1)),
            omega: std::f64::consts::TAU * robot.sensors.current_bandwidth,
            period: 1.0 / robot.electronics.pwm_frequency,
            shapes: Vec::new(),
        };
        let top = robot.electronics.pwm_max.max(1);
        ripple.shapes = (0..=top)
            .map(|pwm| ripple.shape(i16::try_from(pwm).unwrap_or(i16::MAX)))
            .collect();
        ripple
    }

    /// The duty of a PWM command, 0..=1.
    fn duty(&self, pwm: i16) -> f64 {
        (f64::from(pwm.unsigned_abs()) / self.pwm_max).min(1.0)
    }

    /// The coil current's peak-to-peak ripple at `pwm`, A: V_s D (1 − D) / (L f).
    pub fn peak_to_peak(&self, pwm: i16) -> f64 {
        let d = self.duty(pwm);
        let pp = self.supply_voltage * d * (1.0 - d) / (self.inductance * self.frequency);
        if pp.is_finite() { pp } else { 0.0 }
    }

    /// Solves the filter's periodic steady state for one duty.
    fn shape(&self, pwm: i16) -> Option<Shape> {
        let pp = self.peak_to_peak(pwm);
        let d = self.duty(pwm);
        if pp <= 0.0 || !(self.frequency > 0.0 && self.omega > 0.0) {
            return None;
        }
        let period = 1.0 / self.frequency;
        let (t1, t2) = (d * period, (1.0 - d) * period);
        let (a, b) = (pp / t1, pp / t2); // the rising and falling slopes, A/s
        let w = self.omega;
        let (e1, e2) = ((-w * t1).exp(), (-w * t2).exp());
        let half = 0.5 * pp;
        // Rising from y0 at −Δ/2: y(t) = r(t) − a/ω + (y0 + Δ/2 + a/ω) e^{−ωt}; falling from y1 at
        // +Δ/2: y(s) = r(s) + b/ω + (y1 − Δ/2 − b/ω) e^{−ωs}; y(T) = y0 closes the period.
        let y0 = (-half + b / w + e2 * (half - a / w + (half + a / w) * e1 - half - b / w))
            / (1.0 - e1 * e2);
        let y1 = half - a / w + (y0 + half + a / w) * e1;
        let shape = Shape {
            t1,
            a,
            b,
            rise: [-half - a / w, y0 + half + a / w],
            fall: [half + b / w, y1 - half - b / w],
        };
        [
            t1,
            a,
            b,
            shape.rise[0],
            shape.rise[1],
            shape.fall[0],
            shape.fall[1],
        ]
        .iter()
        .all(|v| v.is_finite())
        .then_some(shape)
    }

    /// The ripple as the sensor's output carries it, A (zero mean over a period), at `phase` of
    /// the PWM period (0 = the start of the on-time, where the coil current is at its lowest for
    /// positive PWM).
    pub fn sensed(&self, pwm: i16, phase: f64) -> f64 {
        let Some(Some(shape)) = self.shapes.get(usize::from(pwm.unsigned_abs())) else {
            return 0.0;
        };
        if !phase.is_finite() {
            return 0.0;
        }
        let Shape {
            t1,
            a,
            b,
            rise,
            fall,
        } = *shape;
        let w = self.omega;
        let t = fraction(phase) * self.period;
        let y = if t < t1 {
            rise[0] + a * t + rise[1] * exp_neg(w * t)
        } else {
            let s = t - t1;
            fall[0] - b * s + fall[1] * exp_neg(w * s)
        };
        // Negative PWM drives the coil the other way: the same triangle, falling in the on-time.
        if pwm < 0 { -y } else { y }
    }

    /// The phase of the PWM period at which channel `joint` is sampled at time `t`, 0..1.
    pub fn phase(&self, joint: usize, t: f64) -> f64 {
        fraction(self.frequency * (t - joint as f64 * ADC_CONVERSION))
    }
}

/// e^(−x) for the filter's decay over part of a PWM period: x = ω t ≤ ω T, 0.6 for the shipped
/// robots. Its Taylor series to x¹⁰ on [0, 1], within 10⁻⁷ of e^(−x) relative (the ripple term
/// it multiplies is at most a few tens of mA, so within 10⁻⁹ A, a millionth of an ADC count), in
/// Estrin's scheme: four multiply-add levels deep where libm's `exp`, read three times a cycle, was
/// a tenth of the whole closed loop. Beyond 1, or for a negative x, libm's.
fn exp_neg(x: f64) -> f64 {
    if !(0.0..=1.0).contains(&x) {
        return (-x).exp();
    }
    let c = &INVERSE_FACTORIALS;
    let y = -x;
    let (y2, y4) = (y * y, y * y * y * y);
    let y8 = y4 * y4;
    let low = (c[0] + c[1] * y) + y2 * (c[2] + c[3] * y);
    let mid = (c[4] + c[5] * y) + y2 * (c[6] + c[7] * y);
    let high = c[8] + c[9] * y + c[10] * y2;
    low + y4 * mid + y8 * high
}

/// 1/n! for n = 0..=10.
const INVERSE_FACTORIALS: [f64; 11] = {
    let mut c = [1.0; 11];
    let mut n = 1;
    while n < 11 {
        c[n] = c[n - 1] / n as f64;
        n += 1;
    }
    c
};

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> RobotDescription {
        RobotDescription::vca_delta()
    }

    /// The sensed ripple's extremes over a period, A.
    fn extremes(r: &PwmRipple, pwm: i16) -> (f64, f64) {
        (0..2000)
            .map(|k| r.sensed(pwm, f64::from(k) / 2000.0))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            })
    }

    #[test]
    fn exp_neg_is_libms_to_1e_7() {
        for k in 0..=10_000 {
            let x = f64::from(k) / 10_000.0;
            let (ours, libm) = (exp_neg(x), (-x).exp());
            assert!((ours / libm - 1.0).abs() < 1e-7, "{x}: {ours} vs {libm}");
        }
        assert_eq!(exp_neg(2.0), (-2.0_f64).exp());
        assert_eq!(exp_neg(-0.5), 0.5_f64.exp());
    }

    #[test]
    fn the_firmwares_timer_gives_the_default_frequency() {
        let r = shipped();
        assert!((r.electronics.pwm_frequency - FIRMWARE_PWM_FREQUENCY).abs() < 1e-3);
        assert!((FIRMWARE_PWM_FREQUENCY - 20_915.03).abs() < 0.01);
    }

    #[test]
    fn the_coil_ripple_is_vs_d_one_minus_d_over_l_f() {
        let r = PwmRipple::new(&shipped());
        // 12 V · ¼ / (2 mH · 20.92 kHz) = 71.7 mA at D = ½.
        let half = r.peak_to_peak(128);
        let d = 128.0 / 255.0;
        let formula = 12.0 * d * (1.0 - d) / (2e-3 * FIRMWARE_PWM_FREQUENCY);
        assert!(
            (half - formula).abs() < 1e-8 && (half - 0.0717).abs() < 1e-3,
            "{half}"
        );
        assert_eq!(r.peak_to_peak(0), 0.0);
        assert_eq!(r.peak_to_peak(255), 0.0);
        assert_eq!(r.peak_to_peak(-64), r.peak_to_peak(64));
    }

    #[test]
    fn an_unfiltered_sensor_sees_the_whole_triangle_and_the_2_khz_one_a_tenth() {
        let mut wide = shipped();
        wide.sensors.current_bandwidth = 1e9;
        let r = PwmRipple::new(&wide);
        for pwm in [30i16, 128, -128, 200] {
            let (lo, hi) = extremes(&r, pwm);
            let pp = r.peak_to_peak(pwm);
            assert!(
                (hi - lo - pp).abs() < 2e-3 * pp,
                "{pwm}: {} vs {pp}",
                hi - lo
            );
            assert!((hi + lo).abs() < 2e-3 * pp, "zero mean: {lo} {hi}");
        }
        // Positive PWM: lowest at the start of the on-time; negative: highest.
        assert!(r.sensed(128, 0.0) < 0.0 && r.sensed(-128, 0.0) > 0.0);

        // Through the ACS712's 2 kHz: the closed form against a brute-force integration of
        // y' = ω (r − y) over many periods.
        let r = PwmRipple::new(&shipped());
        let pwm = 128i16;
        let (pp, d, f) = (r.peak_to_peak(pwm), 128.0 / 255.0, FIRMWARE_PWM_FREQUENCY);
        let tri = |t: f64| {
            let x = (t * f).rem_euclid(1.0);
            if x < d {
                -pp / 2.0 + pp * x / d
            } else {
                pp / 2.0 - pp * (x - d) / (1.0 - d)
            }
        };
        let (steps, w) = (4000usize, std::f64::consts::TAU * 2000.0);
        let h = 1.0 / f / steps as f64;
        let mut y = 0.0;
        let mut worst = 0.0f64;
        for k in 0..(60 * steps) {
            let t = k as f64 * h;
            y += h * w * (tri(t + 0.5 * h) - y);
            if k >= 59 * steps {
                let phase = ((k + 1) % steps) as f64 / steps as f64;
                worst = worst.max((y - r.sensed(pwm, phase)).abs());
            }
        }
        let (lo, hi) = extremes(&r, pwm);
        assert!(worst < 0.01 * pp, "closed form vs integration: {worst}");
        let passed = (hi - lo) / pp;
        assert!((0.05..0.15).contains(&passed), "the sensor passes {passed}");
    }

    #[test]
    fn the_sampling_phase_walks_through_the_period_at_the_1_khz_tick() {
        let r = PwmRipple::new(&shipped());
        let phases: Vec<f64> = (0..24).map(|k| r.phase(0, f64::from(k) * 1e-3)).collect();
        let (lo, hi) = phases
            .iter()
            .fold((1.0f64, 0.0f64), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        assert!(lo < 0.1 && hi > 0.9, "{phases:?}");
        assert!((r.phase(1, 0.0) - r.phase(0, 0.0)).abs() > 0.0);
    }
}
