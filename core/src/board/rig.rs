//! The board on the bench against the physics, in simulated time and with no I/O: the [`Board`]
//! model wired to the simulator's [`Plant`] through the same sensor models [`crate::sim::SimDriver`]
//! reads (encoders counting from power-on, ACS712s into a 10-bit ADC, noise from the description's
//! seed), and its PWM driving the coils. The board emulator puts a pty and a wall clock around it;
//! tests run it in memory as fast as they like.
//!
//! Time goes in 1 ms turns: the physics advances in substeps ([`SUBSTEP_RATE`]: ten per
//! millisecond, each [`Plant::advance`]d in the plant's own steps), bytes from the PC reach the
//! board between substeps ([`Rig::receive`]), and at the end of each millisecond the board's
//! tick samples the sensors and sets the PWM for the next ([`Rig::tick`]): the firmware's first
//! tick is at 1 ms, its clock reads 1000 µs.

use nalgebra::Vector3;

use crate::rng::Rng;
use crate::robot::RobotDescription;
use crate::sim::Plant;
use crate::sim::sensors::{CurrentSensor, Encoder};

use super::model::{Board, LOOP_HZ};

/// Substeps per second: how finely bytes from the PC are placed in time against the physics (a
/// byte at 115 200 baud takes 87 µs), whatever steps the plant itself takes.
pub const SUBSTEP_RATE: f64 = 10_000.0;
use super::port::{Inputs, Port};

/// Where the board's frames go: its UART's transmit buffer (`board_port_write` without the rest
/// of the platform).
pub trait Uart {
    /// Queues one encoded frame; returns whether it was taken (see [`Port::write`]).
    fn write(&mut self, frame: &[u8], must: bool) -> bool;
}

impl Uart for Vec<u8> {
    fn write(&mut self, frame: &[u8], _must: bool) -> bool {
        self.extend_from_slice(frame);
        true
    }
}

/// The robot, its sensors and the board, in lockstep.
#[derive(Debug, Clone)]
pub struct Rig {
    board: Board,
    plant: Plant,
    encoders: [Encoder; 3],
    sensors: [CurrentSensor; 3],
    rng: Rng,
    /// What `SetEncoders` added to each encoder's count since power-on.
    offsets: [i32; 3],
    /// The PWM on the coils, and the simulated time it took these values, s.
    pwm: [i16; 3],
    pwm_since: f64,
    substeps: u32,
    h: f64,
    /// Whole milliseconds simulated, and substeps into the next one.
    ticks: u64,
    substep: u32,
}

/// The platform functions of the board on the rig: its UART is the caller's, the rest is the rig.
struct RigPort<'a, U: Uart> {
    uart: &'a mut U,
    plant: &'a mut Plant,
    encoders: &'a [Encoder; 3],
    offsets: &'a mut [i32; 3],
    pwm: &'a mut [i16; 3],
    pwm_since: &'a mut f64,
    now: f64,
}

impl<U: Uart> Port for RigPort<'_, U> {
    fn write(&mut self, frame: &[u8], must: bool) -> bool {
        self.uart.write(frame, must)
    }

    fn pwm_off(&mut self) {
        if *self.pwm != [0; 3] {
            *self.pwm = [0; 3];
            *self.pwm_since = self.now;
        }
        self.plant.set_pwm([0; 3]);
    }

    fn set_counts(&mut self, counts: [i32; 3], mask: u8) {
        let theta = self.plant.theta();
        for j in 0..3 {
            if mask & (1 << j) != 0 {
                self.offsets[j] = counts[j].wrapping_sub(self.encoders[j].count(theta[j]));
            }
        }
    }

    fn time_us(&self) -> u32 {
        // The board clock wraps after 71.6 min, as the firmware's.
        ((self.now * 1e6).round() as u64 & u64::from(u32::MAX)) as u32
    }
}

impl Rig {
    /// `board` on a fresh `robot`, at rest on its lower stops and powered on (the encoders count
    /// from there; the board has not yet sent its boot delimiter: [`Rig::boot`]).
    pub fn new(robot: &RobotDescription, board: Board) -> Self {
        let plant = Plant::new(robot);
        let mut rng = Rng::new(robot.simulation.seed);
        let noise = robot.simulation.noise;
        let theta = plant.theta();
        let period = 1.0 / f64::from(LOOP_HZ);
        let substeps = (period * SUBSTEP_RATE).ceil().clamp(1.0, 1e4) as u32;
        Self {
            encoders: [0, 1, 2].map(|j| Encoder::new(robot, j, theta[j])),
            sensors: [0, 1, 2].map(|j| CurrentSensor::new(robot, j, noise, &mut rng)),
            rng,
            board,
            plant,
            offsets: [0; 3],
            pwm: [0; 3],
            pwm_since: 0.0,
            substeps,
            h: period / f64::from(substeps),
            ticks: 0,
            substep: 0,
        }
    }

    /// The board's boot: its delimiter on the UART.
    pub fn boot(&mut self, uart: &mut impl Uart) {
        self.with_port(uart, |board, port| board.boot(port));
    }

    /// Physics substeps per millisecond.
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// One substep's length, s.
    pub fn substep_length(&self) -> f64 {
        self.h
    }

    /// Simulated time since power-on, s.
    pub fn time(&self) -> f64 {
        self.ticks as f64 / f64::from(LOOP_HZ) + f64::from(self.substep) * self.h
    }

    /// The board.
    pub fn board(&self) -> &Board {
        &self.board
    }

    /// The physics.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The PWM on the coils now.
    pub fn pwm(&self) -> [i16; 3] {
        self.pwm
    }

    /// When the PWM took its present values, simulated s.
    pub fn pwm_since(&self) -> f64 {
        self.pwm_since
    }

    /// A hand's force on the platform, N.
    pub fn push(&mut self, force: [f64; 3]) {
        self.plant.set_external_force(Vector3::from(force));
    }

    /// What the encoders read now (the count the board's next tick samples).
    pub fn counts(&self) -> [i32; 3] {
        let theta = self.plant.theta();
        [0, 1, 2].map(|j| {
            self.encoders[j]
                .count(theta[j])
                .wrapping_add(self.offsets[j])
        })
    }

    /// Bytes from the PC reach the board now: it handles each frame they complete and answers
    /// through `uart`.
    pub fn receive(&mut self, bytes: &[u8], uart: &mut impl Uart) {
        self.with_port(uart, |board, port| board.receive(bytes, port));
    }

    /// Advances the physics one substep. Returns true when the millisecond is complete and the
    /// board's tick is due ([`Rig::tick`]).
    pub fn substep(&mut self) -> bool {
        self.plant.advance(self.h);
        self.substep += 1;
        self.substep >= self.substeps
    }

    /// The end of the millisecond: the tick samples the sensors, runs, and sets the coils' PWM;
    /// the main loop then sends what is due through `uart`.
    pub fn tick(&mut self, uart: &mut impl Uart) {
        self.ticks += 1;
        self.substep = 0;
        let sensed = self.plant.sensed_current();
        let inputs = Inputs {
            counts: self.counts(),
            adc: [0, 1, 2].map(|j| {
                let (pwm, t) = (self.plant.pwm()[j], self.plant.time());
                self.sensors[j].sample_driven(sensed[j], pwm, t, &mut self.rng)
            }),
            adc_valid: true,
            ..Inputs::default()
        };
        let pwm = self.board.tick(&inputs);
        if pwm != self.pwm {
            self.pwm = pwm;
            self.pwm_since = self.time();
        }
        self.plant.set_pwm(pwm);
        self.with_port(uart, |board, port| board.service(port));
    }

    /// One whole millisecond without bytes from the PC: the substeps, then the tick.
    pub fn run_ms(&mut self, uart: &mut impl Uart) {
        while !self.substep() {}
        self.tick(uart);
    }

    fn with_port<U: Uart>(
        &mut self,
        uart: &mut U,
        f: impl FnOnce(&mut Board, &mut RigPort<'_, U>),
    ) {
        let now = self.time();
        let mut port = RigPort {
            uart,
            plant: &mut self.plant,
            encoders: &self.encoders,
            offsets: &mut self.offsets,
            pwm: &mut self.pwm,
            pwm_since: &mut self.pwm_since,
            now,
        };
        f(&mut self.board, &mut port);
    }
}
