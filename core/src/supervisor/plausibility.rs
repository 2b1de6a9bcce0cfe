//! The plausibility monitor: every cycle, does what the sensors say agree with what the models say
//! the robot can do? Pure: the measurement, the PWM the coils were driven with over the cycle just
//! ended, the static model's current and the joint targets in, a [`Finding`] (or none) out. The
//! supervisor latches a finding as a fault (zero current). docs/FAULTS.md derives each threshold.
//!
//! - **Encoder step** (impossible motion; [`encoder`]): a count's change from one cycle to the next
//!   may differ from the previous change by no more than the acceleration the driver's current
//!   clamp can give the lightest joint allows, plus margin ([`Thresholds::jump_counts`]).
//! - **Encoder frozen while driven** ([`encoder`]): the joint's target has moved
//!   [`Thresholds::stuck_counts`] counts since the count last changed, and the joint is not on an
//!   end stop (check 2b, at a turning point: the target has left the still count
//!   [`Thresholds::lag_counts`] behind).
//! - **Coil electrics** (VCA paper's actuator, force-feedback paper eq. 2: V = R i + L di/dt + K_b ω):
//!   over one cycle of constant duty d the current goes exactly to
//!   i = i_ss + (i₀ − i_ss) e^(−R dt/L), i_ss = (d·V_s − K_b ω)/R (zero duty disables the bridge:
//!   i_ss = 0), clamped at the driver's limit. A measured current more than
//!   [`Thresholds::current_abs`] + [`Thresholds::current_rel`]·|i_ss| off for
//!   [`Thresholds::confirm`] cycles is a fault (coil open, bridge saturated, sensor stuck); the
//!   residual's mean over [`Thresholds::mean_window`] beyond [`Thresholds::current_mean`] (a
//!   drift or a stuck reading the motion moves away from).
//! - **Static balance** (VCA paper eqs. 4-10, i = τ/M; [`balance`]): at rest, one joint's measured
//!   current off the static model's by about its spring's share for [`Thresholds::spring_time`]
//!   while the other two agree with it (check 7), or, with the current limit on, one joint pinned
//!   on the stop its lost spring's torque points at, its current held below the model by the
//!   limit (check 7b): a torque along that joint alone, which is what a broken spring looks like
//!   (and a push along J⁻ᵀ e_j, which it cannot be told from).

mod balance;
mod encoder;

use crate::driver::Measurement;
use crate::robot::RobotDescription;

use super::FaultKind;

/// The monitor's thresholds (docs/FAULTS.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Largest plausible change of a count's per-cycle change at the nominal period, counts
    /// (`encoder::jump_bound` gives it for any other cycle's length).
    pub jump_counts: i32,
    /// The fastest the driver's current clamp can accelerate the lightest joint, counts/s².
    pub accel_counts: f64,
    /// Target travel with the count standing still that marks the encoder frozen, counts.
    pub stuck_counts: f64,
    /// Counts from an end stop within which a still count is no sign of a frozen encoder.
    pub stop_counts: f64,
    /// A count still this long, s, while its PID runs unpaused...
    pub lag_time: f64,
    /// ... and its target is this many counts from it, having moved this many since the count
    /// last changed: the encoder is stuck wherever the joint was going (check 2b, for a joint
    /// that froze at its turning point, which check 2 cannot see).
    pub lag_counts: f64,
    /// A joint counting at least once in this long is moving, s.
    pub moving_interval: f64,
    /// Current residual allowed whatever the current, A.
    pub current_abs: f64,
    /// ... plus this fraction of the steady current (R and K_b tolerances, ripple).
    pub current_rel: f64,
    /// Cycles in a row a residual must exceed its bound.
    pub confirm: u32,
    /// The residual's running mean may not exceed this, A.
    pub current_mean: f64,
    /// Time constant of that mean, s.
    pub mean_window: f64,
    /// Time constant of the residual's slow mean (the model's own error), s.
    pub bias_window: f64,
    /// A current sensor reading the same count this many cycles in a row...
    pub frozen_cycles: u32,
    /// ... while the electrics put the current this far from it on average (its slow mean taken
    /// out) is stuck, A.
    pub frozen_amps: f64,
    /// A cycle in which the coil electrics move the current by at least this much (the test
    /// signal's swing, half of it) must move the sensor's count, A.
    pub swing_amps: f64,
    /// Cycles of such a swing with the count standing still that mark the sensor stuck.
    pub swing_cycles: u32,
    /// One joint's steady static-model mismatch that marks its spring broken, A.
    pub spring_amps: f64,
    /// How long it must last with the targets held still, s.
    pub spring_time: f64,
    /// Time constant of the means the spring check compares (a joint that lost its spring hunts
    /// about its target for a while: the means see through it), s.
    pub spring_window: f64,
    /// A joint on an end stop with its target at least this many counts off it is held there
    /// against its PID, and one within this many of its target is held by it (check 7b): check
    /// 2b's 12 counts, which no healthy joint's unpaused PID let its target get from its count
    /// (measured: the healthy runs first tripped 2b at 5).
    pub pinned_counts: f64,
    /// Time constant of the mean of the static model's mismatch over a hold, its own error at the
    /// pose (check 7b), s: long against the 50 ms means it is compared with, short against the
    /// second a robot rests before it is judged.
    pub rest_window: f64,
}

impl Thresholds {
    /// The thresholds for `robot` at control period `dt`.
    pub fn for_robot(robot: &RobotDescription, dt: f64) -> Self {
        let a = &robot.actuator;
        let cpr = robot.sensors.counts_per_radian();
        // The lightest a joint can be: its rotor (through the gear) and its upper link.
        let n2 = a.gear_ratio * a.gear_ratio;
        let l1 = robot.geometry.l1;
        let inertia = a.rotor_inertia * n2 + robot.masses.upper_link * l1 * l1 / 3.0;
        let accel = a.joint_torque_constant() * robot.electronics.current_clamp / inertia.max(1e-9);
        let accel_counts = accel * cpr;
        Self {
            jump_counts: encoder::jump_bound(accel_counts, dt, dt),
            accel_counts,
            // A healthy joint runs further behind its target the longer the loop's period (its PID
            // acts once a period): 3 counts at 1 kHz, in proportion at slower rates.
            stuck_counts: 3.0 * (dt / 1e-3).max(1.0),
            stop_counts: 12.0,
            lag_time: 0.02,
            lag_counts: 12.0,
            moving_interval: 0.004,
            current_abs: 0.3,
            current_rel: 0.15,
            confirm: 2,
            current_mean: 0.15,
            mean_window: 0.01,
            bias_window: 0.3,
            frozen_cycles: 20,
            frozen_amps: 0.08,
            swing_amps: 0.5 * super::test_signal::SWING_COUNTS * robot.sensors.amps_per_count(),
            swing_cycles: 3,
            spring_amps: 0.2,
            spring_time: 0.1,
            spring_window: 0.05,
            pinned_counts: 12.0,
            rest_window: 0.2,
        }
    }
}

/// What the monitor found.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// Which check.
    pub kind: FaultKind,
    /// The joint.
    pub joint: usize,
    /// For people.
    pub message: String,
}

/// What one cycle hands the monitor.
#[derive(Debug, Clone, Copy)]
pub struct Inputs<'a> {
    /// This cycle's measurement.
    pub measurement: &'a Measurement,
    /// The signed duty the bridges were given over the cycle just ended.
    pub pwm: [i16; 3],
    /// The static model's current at the measured pose, A.
    pub expected: [f64; 3],
    /// The share of `expected` that holds each leg's spring, A.
    pub spring_current: [f64; 3],
    /// The joint targets, rad.
    pub theta_target: [f64; 3],
    /// The joint rate estimate, rad/s.
    pub rate: [f64; 3],
    /// The joints whose PID the current limit paused last cycle (held by a hand: a still count
    /// is no sign of a frozen encoder).
    pub paused: [bool; 3],
    /// The joints follow their targets (position mode): in the haptic modes the hand moves the
    /// platform and may hold it, so a still count says nothing of the encoder.
    pub tracking: bool,
    /// The current limit's margin, A, where the limit may pause the joints' PIDs this cycle (on,
    /// in position mode); `None` where it may not.
    pub limit_margin: Option<f64>,
    /// The cycle's length, s.
    pub dt: f64,
}

/// What the checks need of the robot's geometry and sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Robot {
    /// Encoder counts per radian.
    cpr: f64,
    /// The joints' end stops, rad.
    range: [f64; 2],
}

impl Robot {
    /// Whether a joint at `theta`, rad, is more than `stop_counts` from both end stops (on a stop,
    /// the stop's unknown reaction holds it: a still count or an unexplained current there is no
    /// sign of a fault).
    fn off_stops(&self, theta: f64, stop_counts: f64) -> bool {
        (theta - self.range[0]) * self.cpr > stop_counts
            && (self.range[1] - theta) * self.cpr > stop_counts
    }
}

/// One joint's memory for the coil-electrics checks (3-6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Coil {
    /// The current measured last cycle, A.
    current: f64,
    /// The joint's mean rate over the last cycle, rad/s (from the counts).
    rate: f64,
    /// The residual's slow mean, A: the model's own error at this pose (R, K_b as built).
    bias: f64,
    /// Cycles the current sensor's ADC count has read the same.
    frozen: u32,
    /// That count.
    raw: u16,
    /// The residual's mean over the frozen run, A.
    frozen_mean: f64,
    /// Cycles of the frozen run in which the electrics moved the current by `swing_amps`.
    frozen_swings: u32,
    /// Cycles in a row the residual has exceeded its bound (check 3).
    over: u32,
    /// The residual's running mean over `mean_window`, A (check 4).
    mean: f64,
}

/// The monitor's memory.
#[derive(Debug, Clone, PartialEq)]
pub struct Plausibility {
    thresholds: Thresholds,
    supply: f64,
    pwm_max: f64,
    resistance: f64,
    inductance: f64,
    back_emf: f64,
    clamp: f64,
    robot: Robot,
    encoders: [encoder::Encoder; 3],
    coils: [Coil; 3],
    /// The loop's nominal period, s.
    period: f64,
    /// After a late cycle, findings wait until this time, s.
    settle_until: f64,
    /// The static-balance checks (7 and 7b).
    balance: balance::Balance,
    t: f64,
    /// Simulated time of the last finding, s (what Reset asks).
    last_seen: Option<f64>,
    /// Check 2b (a count left behind by a target its unpaused PID drives towards) runs.
    lag_check: bool,
    /// The board's clock at the last telemetry judged, µs (a board driver's measurements only).
    board_time_us: Option<u32>,
    /// Time since the last measurement judged, over cycles that brought none new, s.
    unjudged: f64,
}

/// A cycle longer than this many nominal periods restarts the monitor...
const LATE: f64 = 2.0;
/// ... which then holds its findings this long, s.
const LATE_SETTLE: f64 = 0.1;

/// How long after its last finding the monitor still counts a fault as present, s.
const STILL_SEEN: f64 = 0.05;

impl Plausibility {
    /// A monitor for `robot` at control period `dt`.
    pub fn new(robot: &RobotDescription, dt: f64) -> Self {
        let a = &robot.actuator;
        Self {
            thresholds: Thresholds::for_robot(robot, dt),
            supply: robot.electronics.supply_voltage,
            pwm_max: f64::from(robot.electronics.pwm_max),
            resistance: a.resistance,
            inductance: a.inductance,
            back_emf: a.joint_torque_constant(),
            clamp: robot.electronics.current_clamp,
            robot: Robot {
                cpr: robot.sensors.counts_per_radian(),
                range: robot.geometry.joint_range,
            },
            encoders: [encoder::Encoder::default(); 3],
            coils: [Coil::default(); 3],
            period: dt,
            settle_until: 0.0,
            balance: balance::Balance::default(),
            t: 0.0,
            last_seen: None,
            lag_check: true,
            board_time_us: None,
            unjudged: 0.0,
        }
    }

    /// Without check 2b: for the calibration sweep, whose slow moves against stiction are what
    /// it measures. A healthy joint there sticks while its target creeps on and its PID winds up:
    /// the robot at its parts' tolerance limits left its count 10 counts behind (check 2b at 10
    /// counts tripped on it; at 12 it did not: too thin a margin to keep it on).
    pub fn without_lag_check(mut self) -> Self {
        self.lag_check = false;
        self
    }

    /// Its thresholds.
    pub fn thresholds(&self) -> &Thresholds {
        &self.thresholds
    }

    /// Forgets the history (after a gap in the measurements: a start-up, a fault).
    pub fn restart(&mut self) {
        self.board_time_us = None;
        self.unjudged = 0.0;
        self.encoders = [encoder::Encoder::default(); 3];
        self.coils = [Coil::default(); 3];
        self.balance.restart();
    }

    /// Whether a finding was made within the last 50 ms.
    pub fn still_seen(&self) -> bool {
        self.last_seen.is_some_and(|t| self.t - t <= STILL_SEEN)
    }

    /// The current the coil electrics predict at the end of a cycle, A.
    fn predicted(&self, pwm: i16, start: f64, rate: f64, dt: f64) -> (f64, f64) {
        let steady = if pwm == 0 {
            0.0
        } else {
            (self.supply * f64::from(pwm) / self.pwm_max - self.back_emf * rate) / self.resistance
        };
        let decay = (-dt * self.resistance / self.inductance).exp();
        let end = steady + (start - steady) * decay;
        (end.clamp(-self.clamp, self.clamp), steady)
    }

    /// One cycle: the first implausibility found, if any.
    pub fn update(&mut self, inputs: &Inputs<'_>) -> Option<Finding> {
        self.t += inputs.dt;
        // A board's telemetry that has not moved on since last cycle (a link that brought no frame
        // in time: a loaded PC, a pty's buffering) is the same reading again, not a sensor that
        // stands still: it is not judged, and the next new one covers the time since the last one
        // judged (a late cycle, if that is long).
        let board_time = inputs.measurement.board_loop.map(|b| b.board_time_us);
        if board_time.is_some() && board_time == self.board_time_us {
            self.unjudged += inputs.dt;
            return None;
        }
        self.board_time_us = board_time;
        let dt = inputs.dt + std::mem::take(&mut self.unjudged);
        // A late cycle (the loop overran and this one covers the time that passed) is a gap in the
        // measurements: what the monitor knew of rates and runs no longer holds. It starts over, as
        // after a start-up, and lets the joints catch up with what their targets did meanwhile (a
        // 50 ms stall on the circle leaves a joint 30 mrad behind; it overshoots and turns) before
        // it judges again. The loop counts the overrun.
        if dt > LATE * self.period {
            self.restart();
            self.board_time_us = board_time;
            self.settle_until = self.t + LATE_SETTLE;
            return None;
        }
        let m = inputs.measurement;
        let th = self.thresholds;
        // Held: every joint known and no target moving (the joints may still hunt about them).
        let held = (0..3).all(|i| self.encoders[i].holds(inputs.theta_target[i], self.robot.cpr));
        let robot = self.robot;
        self.balance.observe(inputs, held, &robot, &th, dt);
        let mut found = None;
        for i in 0..3 {
            let count = m.encoder_counts[i];
            let rate = self.encoders[i].rate(count, robot.cpr, dt);
            let (predicted, steady) =
                self.predicted(inputs.pwm[i], self.coils[i].current, rate, dt);
            let back_emf = self.back_emf / self.resistance;
            let observed = self.encoders[i].observe(
                count,
                inputs.theta_target[i],
                inputs.paused[i],
                &th,
                self.t,
                dt,
            );
            let j = &mut self.coils[i];
            let Some(step) = observed else {
                *j = Coil {
                    current: m.current[i],
                    raw: m.current_counts[i],
                    ..Coil::default()
                };
                continue;
            };
            let residual = m.current[i] - predicted;
            // How far the electrics (their slow error at this pose taken out) move the current
            // from the last reading: the test signal's swing, mostly.
            let swing = predicted + j.bias - j.current;
            j.current = m.current[i];
            // The back-EMF is known only to the change of the rate over the cycle (an end stop
            // stops a joint within a cycle).
            let bound =
                th.current_abs + th.current_rel * steady.abs() + back_emf * (rate - j.rate).abs();
            j.rate = rate;
            let raw = m.current_counts[i];
            if raw == j.raw {
                j.frozen += 1;
                // The model's own error is learnt while driven; an unpowered coil has none.
                let bias = if inputs.pwm[i] == 0 { 0.0 } else { j.bias };
                j.frozen_mean += (residual - bias - j.frozen_mean) / f64::from(j.frozen);
                if inputs.pwm[i] != 0 && swing.abs() >= th.swing_amps {
                    j.frozen_swings += 1;
                }
            } else {
                j.frozen = 0;
                j.frozen_mean = 0.0;
                j.frozen_swings = 0;
                j.raw = raw;
            }
            j.bias += dt / (dt + th.bias_window) * (residual - j.bias);
            j.over = if residual.abs() > bound {
                j.over + 1
            } else {
                0
            };
            let alpha = dt / (dt + th.mean_window);
            j.mean += alpha * (residual - j.mean);
            // Judged every cycle (its runs go on), found only where nothing else is.
            let spring = self.balance.judge(i, inputs, held, &robot, &th, self.t);
            if found.is_some() {
                continue;
            }
            found = if let Some(encoder) =
                self.encoders[i].judge(&step, i, inputs, &robot, &th, self.lag_check)
            {
                Some(encoder)
            } else if j.over >= th.confirm {
                let what = if m.current[i].abs() < th.current_abs && steady.abs() > bound {
                    "no current flows: the coil or its wiring is open"
                } else if m.current[i].abs() > predicted.abs() {
                    "more current than the duty drives: the bridge is saturated, or the sensor is off"
                } else {
                    "the current sensor does not follow the coil"
                };
                Some(Finding {
                    kind: FaultKind::PlausibilityCurrent,
                    joint: i,
                    message: format!(
                        "joint {i} measured {:.2} A where the coil electrics give {predicted:.2} A \
                         at duty {}: {what}",
                        m.current[i], inputs.pwm[i]
                    ),
                })
            } else if j.frozen_swings >= th.swing_cycles {
                Some(Finding {
                    kind: FaultKind::PlausibilityCurrent,
                    joint: i,
                    message: format!(
                        "joint {i}'s current sensor has read the same ADC count for {} cycles \
                         through {} swings of the test signal the coil electrics say it carries \
                         (each at least {:.3} A): the sensor is stuck",
                        j.frozen, j.frozen_swings, th.swing_amps
                    ),
                })
            } else if j.frozen >= th.frozen_cycles && j.frozen_mean.abs() > th.frozen_amps {
                Some(Finding {
                    kind: FaultKind::PlausibilityCurrent,
                    joint: i,
                    message: format!(
                        "joint {i}'s current sensor has read the same ADC count for {} cycles \
                         while the coil electrics put the current {:.3} A away from it: the \
                         sensor is stuck",
                        j.frozen, j.frozen_mean
                    ),
                })
            } else if j.mean.abs() > th.current_mean {
                Some(Finding {
                    kind: FaultKind::PlausibilityCurrent,
                    joint: i,
                    message: format!(
                        "joint {i}'s current reads {:.2} A off the coil electrics on average (more \
                         than {:.2} A): the current sensor drifts or is stuck",
                        j.mean, th.current_mean
                    ),
                })
            } else {
                spring
            };
        }
        if self.t < self.settle_until {
            return None;
        }
        if found.is_some() {
            self.last_seen = Some(self.t);
        }
        found
    }
}
