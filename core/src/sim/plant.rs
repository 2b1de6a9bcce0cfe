//! The simulated robot's physics: three actuators (arc voice coils, or geared DC motors) driving the
//! delta's legs.
//!
//! - **Coil** (force-feedback paper eq. 2, printed as a second "(1)"; K_v = K_T in SI units and
//!   M = n K_T at the joint, n = 1 for a direct drive):
//!   L di/dt = V − R i − M ω. Linear, so it is integrated exactly over a step for V constant (the
//!   PWM changes only between control cycles) and ω held at its value halfway through the step:
//!   i(t) = i_ss + (i₀ − i_ss) e^(−t R/L), i_ss = (V − M ω)/R, clamped to the driver's current
//!   limit. V is the supply times the signed PWM duty (H-bridge direction pins and 8-bit PWM). Open
//!   coils carry no current.
//! - **Mechanics**: the lumped-mass delta model (see [`super::dynamics`]),
//!   M(θ) θ̈ + m_p Jᵀ J̇θ̇ = M_t i − G(θ) − τ_spring(θ) − τ_friction(ω, τ) + τ_stop(θ, ω) + Jᵀ F_ext,
//!   with Karnopp friction ([`super::friction`], settled in each kick for that kick's motor torque)
//!   and every parameter as built ([`super::AsBuilt`]: the description plus its `[plant]`
//!   deviations, per leg: torque constant, resistance, springs, stops, link lengths).
//! - **Integrator**: velocity Verlet (kick, drift, kick) with one evaluation of the geometry and the
//!   mass matrix per step, second order, so a free motion keeps its energy to (hω)². The motors'
//!   torque enters each half kick as M_t times the coil current weighted over the step (per coil, for
//!   its own resistance) so that, for
//!   the mass matrix held over it, the drift moves the joints exactly as far and the two kicks give
//!   exactly the impulse of the exponential current: steps longer than the coil's time constant L/R
//!   lose nothing of the coil. Velocity-dependent terms are evaluated at the half-step velocity.
//! - **Step sizes** ([`Plant::advance`]): away from the end stops, `simulation.physics_rate` steps per
//!   second (1 kHz for the shipped robot: one per control cycle); near a stop, whose spring-damper
//!   is stiff, steps of h ≤ 0.16 / √(k_stop / I_axis) and h ≤ 0.5 I_axis / c_stop (11 per
//!   millisecond for the shipped robot), from the step in which a stop could be reached. docs/MODELS.md
//!   derives the bounds. Both are also held to what Karnopp's stick band needs
//!   ([`super::friction::max_step`]: about 2 ms for the shipped robot, so it changes nothing there).
//! - **Sensor bandwidth**: the current the sensor sees follows the coil current through the sensor's
//!   first-order filter, integrated exactly for the exponential current.

use nalgebra::Vector3;

use super::as_built::AsBuilt;
use super::coil_step::{CoilStep, StepFactors};
use super::dynamics::{Dynamics, Energy, Evaluation};
use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};
use crate::robot::RobotDescription;

/// How far from a stop, beyond what the joint could travel in a step, the fine steps begin, rad.
const STOP_MARGIN: f64 = 2e-3;
/// A step near the stops is at most this fraction of 1/√(k_stop/I_axis), the stop's period over 2π...
const STOP_STIFFNESS_STEP: f64 = 0.16;
/// ... and at most this fraction of its damping time I_axis / c_stop.
const STOP_DAMPING_STEP: f64 = 0.5;

/// The simulated robot's state.
#[derive(Debug, Clone)]
pub struct Plant {
    dynamics: Dynamics,
    /// θ1 per leg, rad.
    theta: [f64; 3],
    /// dθ1/dt per leg, rad/s.
    omega: [f64; 3],
    /// Coil current per actuator, A.
    current: [f64; 3],
    /// The current as the sensor's bandwidth passes it, A.
    sensed: [f64; 3],
    /// Signed PWM duty being applied.
    pwm: [i16; 3],
    /// Force of a hand, N: on the force sensor when one is fitted, else on the platform.
    external_force: Vector3<f64>,
    /// The force sensor's moving part (force-feedback paper eq. 4): position and velocity.
    sensor: Option<ForceSensorState>,
    /// Coils disconnected: no current flows whatever the PWM.
    coils_open: bool,
    /// One coil open circuit (an injected fault): no current flows in it.
    coil_open: [bool; 3],
    /// The equations of motion at the present angles (the first kick of the next step).
    last: Evaluation,
    /// Time simulated so far, s.
    time: f64,
    /// Mechanical steps taken so far.
    steps: u64,
    /// The longest step near an end stop, s.
    contact_step: f64,
    /// The longest step anywhere, s: what Karnopp's stick band allows ([`super::friction::max_step`]).
    friction_step: f64,
    /// The last period [`Plant::advance`]d and its split: (period, free steps, fine steps per free).
    split: (f64, u32, u32),
    /// The step-dependent factors of the two step lengths used last (free and fine).
    factors: [StepFactors; 2],
}

/// The force sensor's moving mass, between the hand and the platform.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ForceSensorState {
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    acceleration: Vector3<f64>,
    /// The force it passes to the platform (what it measures), N.
    transmitted: Vector3<f64>,
}

impl Plant {
    /// The robot at rest on its lower end stops with the coils off, as it is at power-on (each stop
    /// where the robot as built has it: nominal plus the encoder zero error).
    pub fn new(robot: &RobotDescription) -> Self {
        let stops = AsBuilt::new(robot).stops;
        Self::at_rest(robot, stops.map(|s| s[0]))
    }

    /// The robot at rest at `theta` with the coils off.
    pub fn at_rest(robot: &RobotDescription, theta: [f64; 3]) -> Self {
        let dynamics = Dynamics::new(robot);
        let a = &robot.actuator;
        let inertia = dynamics.axis_inertia();
        let mut contact_step = 1.0 / robot.simulation.physics_rate;
        if a.end_stop_stiffness > 0.0 {
            contact_step =
                contact_step.min(STOP_STIFFNESS_STEP / (a.end_stop_stiffness / inertia).sqrt());
        }
        if a.end_stop_damping > 0.0 {
            contact_step = contact_step.min(STOP_DAMPING_STEP * inertia / a.end_stop_damping);
        }
        let friction_step = super::friction::max_step(&dynamics.as_built().friction, inertia);
        contact_step = contact_step.min(friction_step);
        let factors = StepFactors::new(
            robot,
            dynamics.as_built(),
            1.0 / robot.simulation.physics_rate,
        );
        let mut plant = Self {
            dynamics,
            theta,
            omega: [0.0; 3],
            current: [0.0; 3],
            sensed: [0.0; 3],
            pwm: [0; 3],
            external_force: Vector3::zeros(),
            sensor: None,
            coils_open: false,
            coil_open: [false; 3],
            last: Evaluation::NONE,
            time: 0.0,
            steps: 0,
            contact_step,
            friction_step,
            split: (0.0, 1, 1),
            factors: [factors; 2],
        };
        if robot.force_sensor.enabled {
            let (p, _) = plant
                .dynamics
                .platform(&theta, &[0.0; 3])
                .unwrap_or_default();
            plant.sensor = Some(ForceSensorState {
                position: p,
                velocity: Vector3::zeros(),
                acceleration: Vector3::zeros(),
                transmitted: Vector3::zeros(),
            });
        }
        let omega = plant.omega;
        plant.last = plant.evaluate(&omega);
        plant
    }

    /// The force the force sensor passes to the platform now, N, if one is fitted.
    pub fn sensor_force(&self) -> Option<Vector3<f64>> {
        self.sensor.map(|s| s.transmitted)
    }

    /// The robot being simulated: its nominal description, with the `[plant]` deviations that the
    /// physics adds to it.
    pub fn robot(&self) -> &RobotDescription {
        self.dynamics.robot()
    }

    /// The robot as built: the parameters the physics integrates.
    pub fn as_built(&self) -> &AsBuilt {
        self.dynamics.as_built()
    }

    /// Its kinematics, as built (the true platform position).
    pub fn kinematics(&self) -> &DeltaKinematics {
        self.dynamics.kinematics()
    }

    /// θ1 per leg, rad.
    pub fn theta(&self) -> [f64; 3] {
        self.theta
    }

    /// dθ1/dt per leg, rad/s.
    pub fn omega(&self) -> [f64; 3] {
        self.omega
    }

    /// Coil current per actuator, A.
    pub fn current(&self) -> [f64; 3] {
        self.current
    }

    /// The current after the sensor's bandwidth, A.
    pub fn sensed_current(&self) -> [f64; 3] {
        self.sensed
    }

    /// Time simulated so far, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Mechanical steps taken so far (each one evaluation of the geometry and the mass matrix).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The applied PWM.
    pub fn pwm(&self) -> [i16; 3] {
        self.pwm
    }

    /// Sets the signed PWM duty, clamped to the driver's range.
    pub fn set_pwm(&mut self, pwm: [i16; 3]) {
        let max = i16::try_from(self.robot().electronics.pwm_max).unwrap_or(i16::MAX);
        self.pwm = pwm.map(|d| d.clamp(-max, max));
    }

    /// The force of a hand on the platform, N.
    pub fn external_force(&self) -> Vector3<f64> {
        self.external_force
    }

    /// Sets the force of a hand on the platform, N (non-finite components count as zero).
    pub fn set_external_force(&mut self, force: Vector3<f64>) {
        let force = force.map(|f| if f.is_finite() { f } else { 0.0 });
        if force != self.external_force {
            self.external_force = force;
            // The next step's first kick must already feel it.
            let omega = self.omega;
            self.last = self.evaluate(&omega);
        }
    }

    /// Disconnects (or reconnects) the coils: open coils carry no current, so no back-EMF brakes.
    pub fn set_coils_open(&mut self, open: bool) {
        self.coils_open = open;
        if open {
            self.current = [0.0; 3];
        }
    }

    /// Opens (or closes) one coil's circuit: an open coil carries no current, so gives no torque.
    pub fn set_coil_open(&mut self, leg: usize, open: bool) {
        if let Some(o) = self.coil_open.get_mut(leg) {
            *o = open;
            if open {
                self.current[leg] = 0.0;
            }
        }
    }

    /// Breaks (or mends) one leg's spring: broken, it pulls no more.
    pub fn set_spring_broken(&mut self, leg: usize, broken: bool) {
        self.dynamics.set_spring_broken(leg, broken);
        let omega = self.omega;
        self.last = self.evaluate(&omega);
    }

    /// Sets the joint velocities, rad/s (for tests that start a free motion).
    pub fn set_omega(&mut self, omega: [f64; 3]) {
        self.omega = omega;
        if let (Some(s), Ok((_, v))) = (
            &mut self.sensor,
            self.dynamics.platform(&self.theta, &omega),
        ) {
            s.velocity = v;
        }
        self.last = self.evaluate(&omega);
    }

    /// The full pose, for drawing and reporting.
    pub fn pose(&self) -> Result<Pose, KinematicsError> {
        self.kinematics().assemble(&self.theta)
    }

    /// Kinetic and potential energies now, the force sensor's included, J.
    pub fn energy(&self) -> Energy {
        let mut e = self
            .dynamics
            .energy(&self.theta, &self.omega)
            .unwrap_or_default();
        if let (Some(s), Ok((p, _))) = (
            &self.sensor,
            self.dynamics.platform(&self.theta, &self.omega),
        ) {
            let fs = self.robot().force_sensor;
            e.kinetic += 0.5 * fs.mass * s.velocity.norm_squared();
            e.spring += 0.5 * fs.stiffness * (s.position - p).norm_squared();
        }
        e
    }

    /// The equations of motion at the present angles and `omega` (and, with a force sensor, its
    /// acceleration and the force it transmits), or no acceleration at all where the legs cannot
    /// assemble (never reached within the stroke and stops; it keeps the state finite if it were).
    fn evaluate(&mut self, omega: &[f64; 3]) -> Evaluation {
        let hand = self.external_force;
        let fs = self.dynamics.robot().force_sensor;
        let mut sensor = self.sensor;
        let evaluation = self
            .dynamics
            .evaluate(&self.theta, omega, |p, p_dot| match &mut sensor {
                // Eq. 4: M_s q̈_s = F_ext − F_S, with F_S = k (q_s − p) + c (q̇_s − ṗ) pushed into the platform.
                Some(s) => {
                    s.transmitted =
                        fs.stiffness * (s.position - p) + fs.damping * (s.velocity - p_dot);
                    s.acceleration = (hand - s.transmitted) / fs.mass;
                    s.transmitted
                }
                None => hand,
            });
        self.sensor = sensor;
        evaluation.unwrap_or(Evaluation::NONE)
    }

    /// Advances the physics by `period` seconds (a control cycle) under the present PWM, in whole
    /// steps that end on the period: steps of `1 / simulation.physics_rate` or less away from the
    /// end stops, the finer contact step from a step in which a stop could be reached.
    pub fn advance(&mut self, period: f64) {
        if !(period.is_finite() && period > 0.0) {
            return;
        }
        if self.split.0 != period {
            let rate = self.robot().simulation.physics_rate;
            // Whole numbers between 1 and a million; no longer than the stick band allows.
            let free = (period * rate)
                .max(period / self.friction_step)
                .ceil()
                .clamp(1.0, 1e6) as u32;
            let per_free = (period / self.contact_step / f64::from(free))
                .ceil()
                .clamp(1.0, 1e6) as u32;
            self.split = (period, free, per_free);
        }
        let (_, free, per_free) = self.split;
        let ticks = free.saturating_mul(per_free);
        let (h_free, h_fine) = (period / f64::from(free), period / f64::from(ticks));
        let mut left = ticks;
        while left > 0 {
            if left % per_free == 0 && !self.near_stop(h_free) {
                self.step(h_free);
                left -= per_free;
            } else {
                self.step(h_fine);
                left -= 1;
            }
        }
    }

    /// Whether a joint could reach an end stop (as built) within a step of `h`: twice what it could
    /// travel at its rate and its acceleration bounded with the clamp's current and the largest
    /// friction, plus a margin.
    fn near_stop(&self, h: f64) -> bool {
        let built = self.dynamics.as_built();
        let m_max = built
            .torque_constant
            .iter()
            .fold(0.0_f64, |m, k| m.max(k.abs()));
        let motor = m_max * self.robot().electronics.current_clamp;
        (0..3).any(|i| {
            let [lo, hi] = built.stops[i];
            let accel = self.last.acceleration_bound(i, motor);
            let reach = 2.0 * (self.omega[i].abs() * h + 0.5 * accel * h * h) + STOP_MARGIN;
            self.theta[i] - lo < reach || hi - self.theta[i] < reach
        })
    }

    /// Puts the factors for steps of `h` first in `factors` (computing them if neither is).
    fn prepare_factors(&mut self, h: f64) {
        if self.factors[0].h == h {
            return;
        }
        if self.factors[1].h != h {
            self.factors[1] = StepFactors::new(self.robot(), self.dynamics.as_built(), h);
        }
        self.factors.swap(0, 1);
    }

    /// Advances the physics by one step of `h` seconds under the present PWM.
    pub fn step(&mut self, h: f64) {
        if !(h.is_finite() && h > 0.0) {
            return;
        }
        self.prepare_factors(h);
        // Borrowed, not copied: the factors are 136 bytes, and this runs every step.
        let f = &self.factors[0];
        let m_t = self.dynamics.as_built().torque_constant;
        let motor = |i: &[f64; 3]| Vector3::new(i[0] * m_t[0], i[1] * m_t[1], i[2] * m_t[2]);
        // The back-EMF over the step at the joint rates halfway through it (the midpoint rule:
        // second order, where the rates at its start would be first order).
        let now = self.last.with_motor(&motor(&self.current));
        let midway: [f64; 3] = [0, 1, 2].map(|i| self.omega[i] + 0.5 * h * now[i]);
        let coil = self.coil_step(f, &midway);
        let (sensor_decay, sensor_transient) = (f.sensor_decay, f.sensor_transient);

        let kick = self.last.with_motor(&motor(&coil.kicks[0]));
        let half: [f64; 3] = [0, 1, 2].map(|i| self.omega[i] + 0.5 * h * kick[i]);
        for i in 0..3 {
            self.theta[i] += h * half[i];
        }
        if let Some(s) = &mut self.sensor {
            s.velocity += 0.5 * h * s.acceleration;
            s.position += h * s.velocity;
        }
        self.last = self.evaluate(&half);
        let kick = self.last.with_motor(&motor(&coil.kicks[1]));
        for i in 0..3 {
            self.omega[i] = half[i] + 0.5 * h * kick[i];
        }
        if let Some(s) = &mut self.sensor {
            s.velocity += 0.5 * h * s.acceleration;
        }
        for i in 0..3 {
            self.sensed[i] = match coil.exponential[i] {
                Some((steady, transient)) => {
                    steady
                        + (self.sensed[i] - steady) * sensor_decay
                        + transient * sensor_transient[i]
                }
                None => coil.end[i] + (self.sensed[i] - coil.end[i]) * sensor_decay,
            };
        }
        self.current = coil.end;
        self.time += h;
        self.steps += 1;
    }

    /// The coil currents over a step, exact for the PWM and the joint rates `omega` held over it.
    fn coil_step(&self, f: &StepFactors, omega: &[f64; 3]) -> CoilStep {
        let mut step = CoilStep {
            kicks: [[0.0; 3]; 2],
            end: [0.0; 3],
            exponential: [Some((0.0, 0.0)); 3],
        };
        if self.coils_open {
            return step;
        }
        let built = self.dynamics.as_built();
        let (m, r) = (built.torque_constant, built.resistance);
        let e = self.dynamics.robot().electronics;
        let pwm_max = f64::from(e.pwm_max);
        let clamp = e.current_clamp;
        for i in 0..3 {
            // Zero duty disables the bridge: the coil is disconnected, its current dies away
            // through the freewheel path, and a back-driven coil cannot brake. This is the e-stop's
            // "zero current".
            if self.coil_open[i] {
                step.exponential[i] = None;
                continue;
            }
            let steady = if self.pwm[i] == 0 {
                0.0
            } else {
                let volts = e.supply_voltage * f64::from(self.pwm[i]) / pwm_max;
                (volts - m[i] * omega[i]) / r[i]
            };
            let transient = self.current[i] - steady;
            let end = steady + transient * f.coil_decay[i];
            let at = |weight: f64| (steady + transient * weight).clamp(-clamp, clamp);
            step.kicks[0][i] = at(f.coil_first_kick[i]);
            step.kicks[1][i] = at(f.coil_second_kick[i]);
            step.end[i] = end.clamp(-clamp, clamp);
            step.exponential[i] = (step.end[i] == end).then_some((steady, transient));
        }
        step
    }
}
