//! The robot's units as the board counts them, and the conversions both ways: angles to encoder
//! counts, amperes to ADC counts (Q4), holding currents to feedforward PWM, the robot description's
//! gains and limits to a `Config`, a joint demand to a `Setpoint`, a `Telemetry` to a
//! [`Measurement`]. `docs/SERIAL.md` section 9, "Converting on the PC", gives the formulas.
//!
//! Counts are absolute: count = round(θ · counts/rad), so the stop at θ1 = `joint_range[0]` is
//! count `round(joint_range[0] · counts/rad)` (0 for the shipped robot), and `SetEncoders` at
//! homing writes that count.

use crate::control::{FEEDFORWARD_RAMP, JointTargets};
use crate::driver::{BoardLoop, LoopSettings, Measurement};
use crate::link::fixed::{current_q4, filter_alpha_q16, unsigned_q};
use crate::link::{
    Config, ConfigFlags, ContinuousGains, FixedGains, LinkError, Mode, Setpoint, SetpointFlags,
    StatusBits, Telemetry,
};
use crate::robot::{PidForm, RobotDescription};

/// The current filter the board's limit decides on, s (the server's joint loop uses the same).
pub const CURRENT_FILTER: f64 = 0.003;
/// Share of the excess current the board's limiter removes per tick (as the server's loop).
pub const LIMITER_GAIN: f64 = 0.5;
/// The largest offset of an ACS712's zero-current output from Vcc/2, V (data sheet: ±40 mV).
pub const SENSOR_OFFSET_MAX: f64 = 0.040;

/// The session's part of a `Config`, beside the loop settings: what the board is to do and how
/// it reports, as the session stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigTerms {
    /// The board's mode.
    pub mode: Mode,
    /// Telemetry every `divisor` ticks.
    pub divisor: u16,
    /// The current sensors' calibrated zeros, ADC counts (Q4).
    pub adc_zero_q4: [u16; 3],
    /// The board's overcurrent fault, A.
    pub overcurrent: f64,
    /// The board's watchdog, ms (10..=1000).
    pub watchdog_ms: u16,
}

/// Conversions for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Units {
    /// Encoder counts per radian.
    pub counts_per_radian: f64,
    /// Amperes per ADC count: the reference over the steps over the nominal sensitivity, as
    /// section 9 converts (a unit's own gain error is the plant's, `[plant]`, which the PC does not
    /// know).
    pub amps_per_count: f64,
    /// PWM per ampere of holding current: R / (V_supply / pwm_max).
    pub pwm_per_amp: f64,
    /// Largest |PWM|.
    pub pwm_max: u16,
    /// The ADC's zero-current reading of an ideal sensor, counts (Vcc/2: 512 of 1024).
    pub adc_mid: f64,
    /// The largest sensor offset accepted at calibration, ADC counts.
    pub offset_max_counts: f64,
    /// The stroke, counts: `[lower stop, upper stop]`.
    pub stroke: [i32; 2],
    /// The driver's current clamp, A (the board's overcurrent fault).
    pub current_clamp: f64,
}

impl Units {
    /// Of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let s = &robot.sensors;
        let e = &robot.electronics;
        let steps = f64::from(1u32 << s.adc_bits);
        let volts_per_count = s.adc_reference / steps;
        let counts_per_radian = s.counts_per_radian();
        let count = |theta: f64| (theta * counts_per_radian).round() as i32;
        Self {
            counts_per_radian,
            amps_per_count: volts_per_count / s.current_sensitivity,
            pwm_per_amp: robot.actuator.resistance / (e.supply_voltage / f64::from(e.pwm_max)),
            pwm_max: e.pwm_max,
            adc_mid: steps / 2.0,
            offset_max_counts: SENSOR_OFFSET_MAX / volts_per_count,
            stroke: robot.geometry.joint_range.map(count),
            current_clamp: e.current_clamp,
        }
    }

    /// The count at angle `theta`, rad.
    pub fn count(&self, theta: f64) -> i32 {
        let c = (theta * self.counts_per_radian).round();
        if c.is_finite() {
            c.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
        } else {
            0
        }
    }

    /// The angle at `count`, rad.
    pub fn angle(&self, count: i32) -> f64 {
        f64::from(count) / self.counts_per_radian
    }

    /// A current, A, in 1/16 ADC counts from the zero (saturated at the field's range).
    pub fn current_q4(&self, amps: f64) -> i16 {
        let counts = amps / self.amps_per_count;
        current_q4("expected_current", counts).unwrap_or(if counts > 0.0 {
            i16::MAX
        } else if counts < 0.0 {
            i16::MIN
        } else {
            0
        })
    }

    /// A current limit, A, as an unsigned Q4 field within the ADC's full scale.
    fn limit_q4(&self, amps: f64) -> u16 {
        let q = (amps / self.amps_per_count * 16.0).round();
        if q.is_finite() {
            q.clamp(1.0, f64::from(crate::link::config::ADC_FULL_SCALE_Q4)) as u16
        } else {
            crate::link::config::ADC_FULL_SCALE_Q4
        }
    }

    /// The PWM for a holding current, A (clamped to ±pwm_max).
    pub fn feedforward_pwm(&self, amps: f64) -> i16 {
        let max = f64::from(self.pwm_max);
        let pwm = (amps * self.pwm_per_amp).round();
        if pwm.is_finite() {
            pwm.clamp(-max, max) as i16
        } else {
            0
        }
    }

    /// The board's configuration: `settings` (gains, dead band, the current limit) at the
    /// board's `loop_hz`, with the session's `terms` (mode, telemetry divisor, the sensors'
    /// calibrated zeros, the overcurrent fault, the watchdog), target counts within the stroke,
    /// validated whole. A field that cannot hold its value is an error naming it.
    pub fn config(
        &self,
        settings: &LoopSettings,
        loop_hz: f64,
        terms: &ConfigTerms,
    ) -> Result<Config, LinkError> {
        let ConfigTerms {
            mode,
            divisor,
            adc_zero_q4,
            overcurrent,
            watchdog_ms,
        } = *terms;
        let c = &settings.control;
        let gains = FixedGains::from_continuous(
            &ContinuousGains {
                kp: c.kp,
                ki: c.ki,
                kd: c.kd,
                derivative_filter: c.derivative_filter,
            },
            loop_hz,
        )?;
        let limiter = LIMITER_GAIN * self.amps_per_count * self.pwm_per_amp;
        let mut config = Config {
            mode,
            flags: if settings.compliance.enabled {
                ConfigFlags::COMPLIANCE
            } else {
                ConfigFlags::EMPTY
            } | if c.pid_form == PidForm::AsPrinted {
                ConfigFlags::AS_PRINTED
            } else {
                ConfigFlags::EMPTY
            },
            telemetry_divisor: divisor,
            watchdog_ms,
            pwm_max: self.pwm_max,
            dead_band: u16::try_from(c.dead_band).unwrap_or(u16::MAX),
            current_alpha_q16: filter_alpha_q16("current_filter", CURRENT_FILTER, loop_hz)?,
            limiter_gain_q12: unsigned_q("limiter_gain", limiter, 12)?,
            margin_q4: unsigned_q(
                "compliance margin",
                settings.compliance.margin / self.amps_per_count,
                4,
            )?,
            overcurrent_q4: self.limit_q4(overcurrent),
            adc_zero_q4,
            count_min: [self.stroke[0]; 3],
            count_max: [self.stroke[1]; 3],
            ..Config::default()
        };
        gains.apply_to(&mut config);
        config.validate()?;
        Ok(config)
    }

    /// The `Setpoint` for a joint demand: targets as counts within the stroke, the feedforward
    /// (scaled by `ff_scale`, the ramp after arming; zero with the feedforward off) as PWM, the
    /// expected current from the calibrated zero.
    pub fn setpoint(&self, demand: &JointTargets, feedforward: bool, ff_scale: f64) -> Setpoint {
        Setpoint {
            target: demand
                .theta
                .map(|t| self.count(t).clamp(self.stroke[0], self.stroke[1])),
            feedforward_pwm: demand.feedforward_current.map(|i| {
                if feedforward {
                    self.feedforward_pwm(i * ff_scale)
                } else {
                    0
                }
            }),
            expected_current_q4: demand.expected_current.map(|i| self.current_q4(i)),
            flags: if demand.limit {
                SetpointFlags::LIMIT
            } else {
                SetpointFlags::EMPTY
            },
        }
    }

    /// The measurement a telemetry frame holds, currents from `adc_zero_q4`.
    pub fn measurement(&self, t: &Telemetry, adc_zero_q4: [u16; 3]) -> Measurement {
        let status = t.status;
        Measurement {
            theta: t.counts.map(|c| self.angle(c)),
            current: [0, 1, 2].map(|j| {
                (f64::from(t.adc[j]) - f64::from(adc_zero_q4[j]) / 16.0) * self.amps_per_count
            }),
            encoder_counts: t.counts,
            current_counts: t.adc,
            force: None,
            board_loop: Some(BoardLoop {
                pwm: t.pwm,
                limiting: [0, 1, 2].map(|j| status.contains(StatusBits::limit(j))),
                saturated: [0, 1, 2].map(|j| status.contains(StatusBits::saturated(j))),
                board_time_us: t.board_time_us,
            }),
        }
    }
}

/// How far the feedforward has ramped in after arming, 0 to 1: the coils restart from zero and the
/// holding current comes in over [`FEEDFORWARD_RAMP`], as the server's own loop does after a reset.
pub fn ramp(since_armed_us: u64) -> f64 {
    (since_armed_us as f64 * 1e-6 / FEEDFORWARD_RAMP).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Compliance;

    fn shipped() -> (Units, LoopSettings) {
        let robot = RobotDescription::vca_delta();
        let settings = LoopSettings {
            control: robot.control,
            compliance: Compliance {
                enabled: true,
                margin: robot.control.compliance_margin,
            },
        };
        (Units::new(&robot), settings)
    }

    fn terms(mode: Mode) -> ConfigTerms {
        ConfigTerms {
            mode,
            divisor: 2,
            adc_zero_q4: [8192; 3],
            overcurrent: 6.0,
            // Not the default (50): the Config must carry the terms' watchdog, not its own.
            watchdog_ms: 120,
        }
    }

    #[test]
    fn the_shipped_robot_converts_as_section_9_says() {
        let (u, settings) = shipped();
        assert_eq!(u.stroke, [0, 333]);
        assert!((u.offset_max_counts - 8.192).abs() < 1e-9);
        let c = u
            .config(&settings, 1000.0, &terms(Mode::JointPid))
            .expect("config");
        assert_eq!(
            (c.kp_q8, c.ki_q16, c.kd_q8),
            ([179; 3], [983; 3], [1280; 3])
        );
        assert_eq!(c.derivative_alpha_q16, 3121);
        assert_eq!(c.current_alpha_q16, 16384);
        assert_eq!(c.flags, ConfigFlags::COMPLIANCE);
        assert_eq!((c.count_min, c.count_max), ([0; 3], [333; 3]));
        assert_eq!(c.dead_band, 2);
        assert_eq!(c.telemetry_divisor, 2);
        assert_eq!(c.watchdog_ms, 120);
        // Section 9's worked figures: the nominal sensitivity (the unit's gain error is the
        // plant's, which the PC does not know).
        assert!((u.amps_per_count - 5.0 / 1024.0 / 0.185).abs() < 1e-12);
    }

    #[test]
    fn a_gain_the_board_cannot_hold_is_named() {
        let (u, mut settings) = shipped();
        settings.control.kd = [0.3; 3];
        let e = u
            .config(&settings, 1000.0, &terms(Mode::JointPid))
            .expect_err("kd 0.3 is beyond Q8.8 kd/T");
        assert!(e.to_string().contains("kd"), "{e}");
    }

    #[test]
    fn a_watchdog_out_of_the_boards_range_is_named() {
        let (u, settings) = shipped();
        for watchdog_ms in [9, 1001] {
            let e = u
                .config(
                    &settings,
                    1000.0,
                    &ConfigTerms {
                        watchdog_ms,
                        ..terms(Mode::Idle)
                    },
                )
                .expect_err("outside 10..=1000 ms");
            assert!(e.to_string().contains("watchdog_ms"), "{watchdog_ms}: {e}");
        }
    }

    #[test]
    fn setpoints_and_telemetry_convert_both_ways() {
        let (u, _) = shipped();
        let demand = JointTargets {
            theta: [0.1, -0.5, 1.0],
            expected_current: [0.5, -0.5, 100.0],
            feedforward_current: [1.0, -1.0, 10.0],
            limit: true,
        };
        let sp = u.setpoint(&demand, true, 1.0);
        assert_eq!(sp.target, [u.count(0.1), 0, 333], "within the stroke");
        assert_eq!(sp.feedforward_pwm, [85, -85, 255]);
        assert_eq!(
            sp.expected_current_q4[2],
            i16::MAX,
            "saturated, not wrapped"
        );
        assert_eq!(sp.flags, SetpointFlags::LIMIT);
        assert_eq!(u.setpoint(&demand, false, 1.0).feedforward_pwm, [0; 3]);
        assert_eq!(u.setpoint(&demand, true, 0.5).feedforward_pwm[0], 43);
        let t = Telemetry {
            counts: [100, 0, -3],
            adc: [520, 512, 500],
            pwm: [10, 0, -255],
            status: StatusBits::LIMIT_0 | StatusBits::SATURATED_2,
            ..Telemetry::default()
        };
        let m = u.measurement(&t, [8192, 8192, 8000]);
        assert!((m.theta[0] - 100.0 / u.counts_per_radian).abs() < 1e-12);
        assert!((m.current[0] - 8.0 * u.amps_per_count).abs() < 1e-12);
        assert!(
            (m.current[2] - 0.0).abs() < 1e-12,
            "from the calibrated zero"
        );
        let board = m.board_loop.expect("board loop");
        assert_eq!(board.limiting, [true, false, false]);
        assert_eq!(board.saturated, [false, false, true]);
        assert_eq!(board.pwm, [10, 0, -255]);
        assert_eq!(ramp(0), 0.0);
        assert!((ramp(100_000) - 0.5).abs() < 1e-12);
        assert_eq!(ramp(1_000_000), 1.0);
    }
}
