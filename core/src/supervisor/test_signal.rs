//! A test signal on the coils, so that a stuck current sensor shows within a few cycles.
//!
//! **Why.** Holding a pose or running the 4 mm circle, a coil's current changes by about 1 A/s:
//! 1 mA a cycle, a twenty-sixth of one ADC count (26 mA), under the ACS712's noise (21 mV
//! peak to peak: σ ≈ 0.7 counts). A healthy sensor then reads the same count for runs of ten
//! cycles and more (the noise's median run is two, and a run of ten starts about once a second at
//! 1 kHz for Gaussian noise of the data sheet's size), so no test on the reading alone can tell a frozen sensor from a healthy one in ten
//! cycles without also tripping on healthy ones: the information is not in the signal (the
//! longest run of one count the monitor's tests measured on a healthy sensor in 3 s of the circle
//! was ten cycles).
//!
//! **What.** The supervisor adds a square wave of ±`amplitude` PWM steps, alternating every cycle
//! (half the loop rate: 500 Hz at 1 kHz), to each coil it drives with a non-zero duty. It is an
//! auxiliary (test) signal in the sense of active fault detection: known, zero-mean, and far above
//! the mechanism's bandwidth. With the coil's L/R inside a cycle the current follows it; the
//! amplitude is the smallest that moves the sensed current by [`SWING_COUNTS`] counts from one
//! cycle to the next, which a healthy sensor cannot fail to show three cycles in a row (the noise
//! would have to cancel a 6-count step each time: for Gaussian noise of the data sheet's size,
//! below 10⁻¹⁵). The plausibility monitor gets the
//! applied duty and so predicts the swing from the coil's electrics; a count standing still
//! through three swings is a stuck sensor ([`super::plausibility`]).
//!
//! **What it costs.** For the VCA robot, 9 PWM steps (3.5 % duty, ±0.11 A of steady current,
//! ±80 mA at the sensor). Its torque averages out over two cycles, far faster than the joints
//! move; the current limit's 3 ms filter passes about a seventh of it (for a first-order mean
//! updated once a 1 ms cycle, ±80 mA · 0.25/1.75 ≈ ±11 mA, against a 0.3 A margin); the coil's
//! heating grows by R·(80 mA)² ≈ 26 mW. The board's own loop (`--inner-loop board`) does not add it: there the
//! board checks its own sensors. Nor does impedance mode, where the coils' current is the force the
//! hand feels (a 500 Hz buzz is what a hand feels best), nor the calibration sweep
//! ([`Supervisor::without_test_signal`](super::Supervisor::without_test_signal)). A robot whose
//! coil cannot carry the swing within a cycle, or for which it would take more than a tenth of the
//! PWM range, gets none (amplitude 0), and its stuck
//! sensor is left to the monitor's slower checks.

use crate::driver::ActuatorCommand;
use crate::robot::RobotDescription;

/// The swing of the sensed current from one cycle to the next the signal aims for, ADC counts.
pub const SWING_COUNTS: f64 = 6.0;

/// The largest amplitude the signal may take, as a fraction of the PWM range.
const MAX_SHARE: f64 = 0.1;

/// The alternating square wave and where it is in its period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TestSignal {
    amplitude: i16,
    high: bool,
    /// What it added to each coil's duty last cycle.
    added: [i16; 3],
}

impl TestSignal {
    /// The signal for `robot` at control period `dt`: the smallest amplitude that swings the sensed
    /// current by [`SWING_COUNTS`] counts per cycle, or none (see the module's docs).
    pub fn for_robot(robot: &RobotDescription, dt: f64) -> Self {
        Self {
            amplitude: amplitude(robot, dt),
            high: false,
            added: [0; 3],
        }
    }

    /// No signal at all.
    pub const NONE: Self = Self {
        amplitude: 0,
        high: false,
        added: [0; 3],
    };

    /// Its amplitude, PWM steps.
    pub fn amplitude(&self) -> i16 {
        self.amplitude
    }

    /// `command` with this cycle's half of the square wave added to every coil driven with a
    /// non-zero duty (an unpowered coil stays unpowered), within ±`pwm_max`.
    pub fn apply(&mut self, command: ActuatorCommand, pwm_max: u16) -> ActuatorCommand {
        let pwm_max = i16::try_from(pwm_max).unwrap_or(i16::MAX);
        self.high = !self.high;
        let step = if self.high {
            self.amplitude
        } else {
            -self.amplitude
        };
        let mut out = command;
        for i in 0..3 {
            out.pwm[i] = if command.pwm[i] == 0 {
                0
            } else {
                command.pwm[i].saturating_add(step).clamp(-pwm_max, pwm_max)
            };
            self.added[i] = out.pwm[i].saturating_sub(command.pwm[i]);
        }
        out
    }

    /// Nothing added this cycle (the coils are off, or the board runs the loop).
    pub fn idle(&mut self) {
        self.added = [0; 3];
    }

    /// The duty `applied` was before the signal was added: what a controller taking over should
    /// start from.
    pub fn without(&self, applied: [i16; 3]) -> [i16; 3] {
        [0, 1, 2].map(|i| applied[i].saturating_sub(self.added[i]))
    }
}

/// The amplitude for `robot` at `dt`, PWM steps (0: none).
///
/// Alternating the coil's voltage by ±ΔV every cycle, the current settles into a swing between two
/// values (the coil's exact step response over each cycle, the same solution the monitor's
/// electrics check uses): i_high − i_low = 2 (ΔV/R) (1 − e^(−dt/τ)) / (1 + e^(−dt/τ)), τ = L/R.
/// ΔV = amplitude · V_s / pwm_max.
fn amplitude(robot: &RobotDescription, dt: f64) -> i16 {
    let a = &robot.actuator;
    let e = &robot.electronics;
    let pwm_max = f64::from(e.pwm_max);
    let decay = (-dt * a.resistance / a.inductance).exp();
    let gain = (1.0 - decay) / (1.0 + decay);
    let swing = SWING_COUNTS * robot.sensors.amps_per_count();
    let steps = (swing * a.resistance * pwm_max / (2.0 * gain * e.supply_voltage)).ceil();
    if steps.is_finite() && steps >= 1.0 && steps <= MAX_SHARE * pwm_max {
        steps as i16
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vca_robot_gets_nine_steps_and_the_wave_alternates() {
        let robot = RobotDescription::vca_delta();
        let mut s = TestSignal::for_robot(&robot, 1e-3);
        assert_eq!(s.amplitude(), 9);
        let c = ActuatorCommand {
            pwm: [100, 0, -255],
        };
        let a = s.apply(c, 255);
        assert_eq!(a.pwm, [109, 0, -246]);
        assert_eq!(s.without(a.pwm), c.pwm);
        let b = s.apply(c, 255);
        assert_eq!(b.pwm, [91, 0, -255]);
        assert_eq!(s.without(b.pwm), c.pwm);
    }

    #[test]
    fn a_coil_too_slow_for_the_swing_gets_none() {
        let mut robot = RobotDescription::vca_delta();
        robot.actuator.inductance = 1.0;
        assert_eq!(TestSignal::for_robot(&robot, 1e-3).amplitude(), 0);
    }
}
