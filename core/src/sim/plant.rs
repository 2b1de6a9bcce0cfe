//! The simulated robot's physics: three arc voice coil actuators driving the delta's legs.
//!
//! Per substep h (10 kHz under a 1 kHz loop):
//!
//! - **Coil** (force-feedback paper eq. 1, gear ratio n = 1 for a direct drive, K_v = M in SI units):
//!   L di/dt = V − R i − M ω, integrated exactly over the step for constant V and ω, and clamped to
//!   the driver's current limit. V is the supply times the signed PWM duty (H-bridge direction pins
//!   and 8-bit PWM). Open coils carry no current.
//! - **Mechanics**: the lumped-mass delta model (see [`super::dynamics`]),
//!   M(θ) θ̈ + m_p Jᵀ J̇θ̇ = M_t i − G(θ) − τ_spring(θ) − τ_friction(ω) + τ_stop(θ, ω) + Jᵀ F_ext.
//! - **Integrator**: velocity Verlet (kick, drift, kick) with one evaluation of the dynamics per step,
//!   second order, so energy is kept to (hω)² between stops, and stable at the stiff end stops for
//!   h·√(k_stop / I) ≪ 2. Velocity-dependent terms are evaluated at the half-step velocity.
//! - **Sensor bandwidth**: the current the sensor sees follows the coil current through the
//!   sensor's first-order filter.

use nalgebra::Vector3;

use super::dynamics::{Dynamics, Energy};
use crate::kinematics::{DeltaKinematics, KinematicsError, Pose};
use crate::robot::RobotDescription;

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
    /// θ̈ from the last evaluation (the first kick of the next step).
    accel: Vector3<f64>,
    /// Time simulated so far, s.
    time: f64,
    /// Mechanical steps taken so far.
    steps: u64,
    /// The step-dependent decay factors, for the last step length used.
    factors: StepFactors,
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

/// exp() factors that depend only on the step length: computed once per length, not per step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepFactors {
    h: f64,
    /// e^(−R h / L): how much of the coil's transient survives a step.
    coil_decay: f64,
    /// 1 − e^(−2π f_c h): how far the sensor's filtered current moves towards the coil current.
    sensor_pass: f64,
}

impl StepFactors {
    fn new(robot: &RobotDescription, h: f64) -> Self {
        let a = &robot.actuator;
        Self {
            h,
            coil_decay: (-a.resistance * h / a.inductance).exp(),
            sensor_pass: 1.0 - (-std::f64::consts::TAU * robot.sensors.current_bandwidth * h).exp(),
        }
    }
}

impl Plant {
    /// The robot at rest on its lower end stops with the coils off, as it is at power-on.
    pub fn new(robot: &RobotDescription) -> Self {
        Self::at_rest(robot, [robot.geometry.joint_range[0]; 3])
    }

    /// The robot at rest at `theta` with the coils off.
    pub fn at_rest(robot: &RobotDescription, theta: [f64; 3]) -> Self {
        let mut plant = Self {
            dynamics: Dynamics::new(robot),
            theta,
            omega: [0.0; 3],
            current: [0.0; 3],
            sensed: [0.0; 3],
            pwm: [0; 3],
            external_force: Vector3::zeros(),
            sensor: None,
            coils_open: false,
            accel: Vector3::zeros(),
            time: 0.0,
            steps: 0,
            factors: StepFactors::new(robot, super::DEFAULT_SUBSTEP),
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
        plant.accel = plant.evaluate(&omega);
        plant
    }

    /// The force the force sensor passes to the platform now, N, if one is fitted.
    pub fn sensor_force(&self) -> Option<Vector3<f64>> {
        self.sensor.map(|s| s.transmitted)
    }

    /// The robot being simulated.
    pub fn robot(&self) -> &RobotDescription {
        self.dynamics.robot()
    }

    /// Its kinematics.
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
        self.external_force = force.map(|f| if f.is_finite() { f } else { 0.0 });
    }

    /// Disconnects (or reconnects) the coils: open coils carry no current, so no back-EMF brakes.
    pub fn set_coils_open(&mut self, open: bool) {
        self.coils_open = open;
        if open {
            self.current = [0.0; 3];
        }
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
        self.accel = self.evaluate(&omega);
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

    /// θ̈ at the present angles and `omega` (and, with a force sensor, its acceleration and the force
    /// it transmits), or zero where the legs cannot assemble (never reached within the stroke and
    /// stops; zero keeps the state finite if it were).
    fn evaluate(&mut self, omega: &[f64; 3]) -> Vector3<f64> {
        let torque = Vector3::from(self.current) * self.robot().actuator.torque_constant;
        let hand = self.external_force;
        let fs = self.dynamics.robot().force_sensor;
        let mut sensor = self.sensor;
        let accel = self
            .dynamics
            .acceleration(&self.theta, omega, &torque, |p, p_dot| match &mut sensor {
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
        accel.unwrap_or_default()
    }

    /// Advances the physics by `h` seconds under the present PWM.
    pub fn step(&mut self, h: f64) {
        if !(h.is_finite() && h > 0.0) {
            return;
        }
        if self.factors.h != h {
            self.factors = StepFactors::new(self.robot(), h);
        }
        self.step_coils();
        let half: [f64; 3] = [0, 1, 2].map(|i| self.omega[i] + 0.5 * h * self.accel[i]);
        for i in 0..3 {
            self.theta[i] += h * half[i];
        }
        if let Some(s) = &mut self.sensor {
            s.velocity += 0.5 * h * s.acceleration;
            s.position += h * s.velocity;
        }
        self.accel = self.evaluate(&half);
        for i in 0..3 {
            self.omega[i] = half[i] + 0.5 * h * self.accel[i];
        }
        if let Some(s) = &mut self.sensor {
            s.velocity += 0.5 * h * s.acceleration;
        }
        let pass = self.factors.sensor_pass;
        for i in 0..3 {
            self.sensed[i] += pass * (self.current[i] - self.sensed[i]);
        }
        self.time += h;
        self.steps += 1;
    }

    fn step_coils(&mut self) {
        if self.coils_open {
            self.current = [0.0; 3];
            return;
        }
        let robot = self.dynamics.robot();
        let (m, r) = (robot.actuator.torque_constant, robot.actuator.resistance);
        let e = robot.electronics;
        let decay = self.factors.coil_decay;
        let pwm_max = f64::from(e.pwm_max);
        for i in 0..3 {
            if self.pwm[i] == 0 {
                // Zero duty disables the bridge: the coil is disconnected, its current dies away
                // through the freewheel path, and a back-driven coil cannot brake. This is the
                // e-stop's "zero current".
                self.current[i] *= decay;
                continue;
            }
            let volts = e.supply_voltage * f64::from(self.pwm[i]) / pwm_max;
            let steady = (volts - m * self.omega[i]) / r;
            let current = steady + (self.current[i] - steady) * decay;
            self.current[i] = current.clamp(-e.current_clamp, e.current_clamp);
        }
    }
}
