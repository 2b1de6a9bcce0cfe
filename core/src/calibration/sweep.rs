//! The calibration sweep: straight lines through the workspace, each travelled up and down at the
//! motion limit's speed a few times, recording what the loop measured while the setpoint moved at
//! constant speed. Pure: [`Sweep::step`] takes each cycle's snapshot and answers with the command
//! to send, if any, so the server's loop, a driver on the bench or the simulator's rig run it alike.

use nalgebra::Vector3;

use super::CalibrationError;
use crate::kinematics::DeltaKinematics;
use crate::robot::RobotDescription;
use crate::supervisor::{Command, Snapshot};

/// How the sweep runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Times each line is travelled up and back.
    pub repeats: usize,
    /// Hold at a line's start before moving, s: the joints come to rest and the PID settles.
    pub settle: f64,
    /// After the setpoint reaches full speed, samples are kept only from this much later, s (the
    /// joints take the tracking lag's time to reach the setpoint's speed).
    pub skip: f64,
    /// How far towards the workspace's edge the lines reach, as a share of the distance from home
    /// to the edge along each line.
    pub reach: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            repeats: 4,
            settle: 0.4,
            skip: 0.08,
            reach: 0.85,
        }
    }
}

/// What one cycle measured, in a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// When it was measured, s: the board's clock where the snapshot has it (over the link a
    /// cycle's measurement is up to a tick older than the loop's time says, by an amount that
    /// beats with the loop's rate), else the loop's time.
    pub t: f64,
    /// Measured joint angles, rad.
    pub theta: [f64; 3],
    /// Measured currents, A.
    pub current: [f64; 3],
    /// PWM applied from this sample on, counts.
    pub pwm: [i16; 3],
    /// The loop's time of the cycle that read this sample, s (the snapshot's `t`): against the
    /// board's clock, how long the measurement waited for the loop, which the PWM computed from
    /// it waits too ([`Move::means`]).
    pub loop_t: f64,
}

/// One move along a line at constant setpoint speed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Move {
    /// The samples at constant speed.
    pub samples: Vec<Sample>,
    /// Each joint's direction of travel, +1 or −1 (0 for a joint that did not move).
    pub direction: [f64; 3],
}

impl Move {
    /// Joint `j`'s coil equation integrated over the move, per second of it: the mean voltage
    /// ∫V dt / T, V; the mean current ∫i dt / T, A, by the trapezoid between the samples; the
    /// mean speed Δθ / T, rad/s; and the mean rate of change of the current Δi / T, A/s. `None`
    /// for a move too short to average.
    ///
    /// The voltage: each sample's PWM holds until the next sample reports another, which it
    /// does from when the PWM the loop computed in between landed. With `landing` `None` that is
    /// taken to be the next sample (right where every cycle reads a fresh sample and its PWM
    /// lands by the next tick, as in the simulator); with `Some(λ)`, λ after the sample's
    /// telemetry left the board (the link's round trip) plus however much longer than the
    /// move's shortest the sample waited for the loop that read it (its `loop_t − t`), and no
    /// later than the next sample. Over the link the PWM lands a round trip late, mid-period:
    /// holding the old PWM for the whole period credits the coils with the old value for too
    /// long, by an amount that follows the load along the line and so the direction of travel,
    /// which the fit would take for back-EMF (docs/MODELS.md, "Calibration over the serial
    /// link": 9-10% of M per ms).
    pub fn means(&self, j: usize, volts_per_pwm: f64, landing: Option<f64>) -> Option<CoilMeans> {
        let (first, last) = (self.samples.first()?, self.samples.last()?);
        let span = last.t - first.t;
        if self.samples.len() < 50 || span <= 0.0 {
            return None;
        }
        let fastest = self
            .samples
            .iter()
            .map(|s| s.loop_t - s.t)
            .fold(f64::INFINITY, f64::min);
        let (mut volts, mut amps) = (0.0, 0.0);
        for w in self.samples.windows(2) {
            let dt = w[1].t - w[0].t;
            let held = landing.map_or(dt, |lambda| {
                (lambda + (w[0].loop_t - w[0].t - fastest)).clamp(0.0, dt)
            });
            volts += (f64::from(w[0].pwm[j]) * held + f64::from(w[1].pwm[j]) * (dt - held))
                * volts_per_pwm;
            amps += 0.5 * (w[0].current[j] + w[1].current[j]) * dt;
        }
        Some(CoilMeans {
            volts: volts / span,
            current: amps / span,
            speed: (last.theta[j] - first.theta[j]) / span,
            current_rate: (last.current[j] - first.current[j]) / span,
        })
    }
}

/// One joint's coil equation averaged over one move (see [`Move::means`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoilMeans {
    /// Mean applied voltage, V.
    pub volts: f64,
    /// Mean current, A.
    pub current: f64,
    /// Mean speed, rad/s.
    pub speed: f64,
    /// Mean di/dt, A/s.
    pub current_rate: f64,
}

/// What the sweep wants this cycle.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepStep {
    /// Send this command.
    Send(Command),
    /// Nothing to send; go on cycling.
    Wait,
    /// The sweep is over.
    Done,
}

#[derive(Debug, Clone, PartialEq)]
enum Phase {
    /// Going to the start of line `line`, then resting there from `since` (loop time).
    ToStart { since: Option<f64> },
    /// Moving towards `to`; recording once at speed.
    Moving {
        to: Vector3<f64>,
        at_speed_since: Option<f64>,
        current: Move,
    },
}

/// The sweep's state.
#[derive(Debug, Clone)]
pub struct Sweep {
    lines: Vec<(Vector3<f64>, Vector3<f64>)>,
    options: Options,
    max_speed: f64,
    line: usize,
    /// Legs travelled on the current line (each way counts one).
    legs: usize,
    phase: Phase,
    last_setpoint: Option<(f64, Vector3<f64>)>,
    started: bool,
    moves: Vec<Move>,
    /// The board's clock unwrapped: its last reading, µs, and the seconds it has counted.
    board_clock: Option<(u32, f64)>,
}

impl Sweep {
    /// The sweep for `robot`: lines through home along z, x and y, and two diagonals, each reaching
    /// `options.reach` of the way to the workspace's edge.
    pub fn new(robot: &RobotDescription, options: Options) -> Result<Self, CalibrationError> {
        let kinematics = DeltaKinematics::new(&robot.geometry);
        let fail = |e: crate::kinematics::KinematicsError| CalibrationError::Sweep {
            reason: e.to_string(),
        };
        let home = kinematics.home().map_err(fail)?.p;
        let reach = |direction: Vector3<f64>| -> Result<Vector3<f64>, CalibrationError> {
            let far = home + direction.normalize() * 0.05;
            let edge = kinematics.clamp_towards(&home, &far).map_err(fail)?.p;
            Ok(home + options.reach * (edge - home))
        };
        let mut lines = Vec::new();
        for d in [
            Vector3::z(),
            Vector3::x(),
            Vector3::y(),
            Vector3::new(1.0, 1.0, 1.0),
            Vector3::new(-1.0, 1.0, -1.0),
        ] {
            lines.push((reach(-d)?, reach(d)?));
        }
        Ok(Self {
            lines,
            options,
            max_speed: robot.motion.max_speed,
            line: 0,
            legs: 0,
            phase: Phase::ToStart { since: None },
            last_setpoint: None,
            started: false,
            moves: Vec::new(),
            board_clock: None,
        })
    }

    /// Consumes the sweep, giving its moves.
    pub fn into_moves(self) -> Vec<Move> {
        self.moves
    }

    /// Loop time the sweep takes, roughly, s (for a progress bar or a timeout).
    pub fn duration_estimate(&self) -> f64 {
        let travel: f64 = self
            .lines
            .iter()
            .map(|(a, b)| (b - a).norm() / self.max_speed + 0.3)
            .sum();
        self.lines.len() as f64 * self.options.settle
            + travel * 2.0 * self.options.repeats as f64
            + 2.0
    }

    /// When `s` was measured, s: the board's clock, unwrapped, or the loop's time.
    fn measured_at(&mut self, s: &Snapshot) -> f64 {
        let Some(us) = s.board_time_us else {
            return s.t;
        };
        let (last, seconds) = self.board_clock.unwrap_or((us, 0.0));
        let seconds = seconds + f64::from(us.wrapping_sub(last)) * 1e-6;
        self.board_clock = Some((us, seconds));
        seconds
    }

    /// One cycle: the snapshot in, what to send out.
    pub fn step(&mut self, s: &Snapshot) -> SweepStep {
        let measured_at = self.measured_at(s);
        let setpoint = Vector3::from(s.setpoint);
        let speed = self.last_setpoint.map_or(0.0, |(t, p)| {
            if s.t > t {
                (setpoint - p).norm() / (s.t - t)
            } else {
                0.0
            }
        });
        self.last_setpoint = Some((s.t, setpoint));
        let Some(&(start, end)) = self.lines.get(self.line) else {
            return SweepStep::Done;
        };
        match &mut self.phase {
            Phase::ToStart { since } => {
                if !self.started {
                    self.started = true;
                    return SweepStep::Send(Command::Target(start));
                }
                if (setpoint - start).norm() > 1e-7 {
                    return SweepStep::Wait;
                }
                let rested_from = *since.get_or_insert(s.t);
                if s.t - rested_from < self.options.settle {
                    return SweepStep::Wait;
                }
                self.phase = Phase::Moving {
                    to: end,
                    at_speed_since: None,
                    current: Move::default(),
                };
                self.legs = 0;
                SweepStep::Send(Command::Target(end))
            }
            Phase::Moving {
                to,
                at_speed_since,
                current,
            } => {
                if speed >= 0.98 * self.max_speed {
                    let since = *at_speed_since.get_or_insert(s.t);
                    // A cycle that read the same telemetry as the last measured nothing new.
                    let new = current.samples.last().is_none_or(|l| l.t < measured_at);
                    if s.t - since >= self.options.skip && new {
                        current.samples.push(Sample {
                            t: measured_at,
                            theta: s.joints.map(|j| j.theta),
                            current: s.joints.map(|j| j.current),
                            // What the coils got over the interval from this measurement on:
                            // the board's report where there is one (over the link the duty
                            // written this cycle lands a tick or two later), else this cycle's.
                            pwm: s.joints.map(|j| j.pwm_applied.unwrap_or(j.pwm)),
                            loop_t: s.t,
                        });
                    }
                } else if at_speed_since.is_some() {
                    // Decelerating into the end of the line: the move is over.
                    *at_speed_since = None;
                    let mut done = std::mem::take(current);
                    if let (Some(a), Some(b)) = (done.samples.first(), done.samples.last()) {
                        done.direction = [0, 1, 2].map(|j| {
                            let d = b.theta[j] - a.theta[j];
                            if d.abs() < 1e-4 { 0.0 } else { d.signum() }
                        });
                        self.moves.push(done);
                    }
                }
                if (setpoint - *to).norm() > 1e-7 {
                    return SweepStep::Wait;
                }
                self.legs += 1;
                if self.legs >= 2 * self.options.repeats {
                    self.line += 1;
                    self.started = false;
                    self.phase = Phase::ToStart { since: None };
                    return SweepStep::Wait;
                }
                let next = if *to == end { start } else { end };
                *to = next;
                *at_speed_since = None;
                SweepStep::Send(Command::Target(next))
            }
        }
    }
}
