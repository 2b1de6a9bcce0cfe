//! The bench in simulation: the firmware's ELF in a simulated ATmega2560, its pins wired to the
//! delta-core plant, stepped in lockstep: 100 µs of physics per 1600 cycles at 16 MHz.
//!
//! Per substep:
//!
//! 1. the PWM the firmware drives is read back from Timer4 (duty = (OCR4x + 1)/(ICR4 + 1) while
//!    COM4x1 connects the output and its pin is an output) and the direction pins (IN_A = 1,
//!    IN_B = 0 forward; IN_A = 0, IN_B = 1 reverse; anything else off), rounded to the plant's
//!    8-bit PWM, and applied to the plant;
//! 2. the plant advances 100 µs ([`Plant::advance`]: in its own steps, finer near the end stops,
//!    as every other driver of the plant takes them);
//! 3. each ACS712's output for the plant's (band-limited) coil current, noise included, is put on
//!    its ADC channel through delta-core's sensor model; simavr converts millivolts with
//!    ⌊mV·1023/5000⌋, so the harness feeds the smallest millivolt value that converts to the
//!    model's count (⌊V·1024/5⌋), and the firmware reads exactly what the simulator's driver would;
//! 4. each encoder's count at the plant's new angle (delta-core's encoder model) is reached by
//!    quadrature edges on the INT pins, one channel at a time, each at the cycle at which the
//!    joint, moving linearly from its old angle to its new one over the substep's 1600 cycles,
//!    crosses that edge's window boundary (as a real disc spaces them: a joint at 20 counts/ms
//!    gets an edge every 800 cycles); the firmware counts them in its interrupts like any edge;
//! 5. the chip runs to the end of the substep.
//!
//! The encoder and ADC therefore lag the physics by at most one substep (100 µs), as a 10 kHz
//! physics rate allows.

use std::path::Path;

use delta_core::rng::Rng;
use delta_core::robot::RobotDescription;
use delta_core::sim::Plant;
use delta_core::sim::sensors::{CurrentSensor, Encoder};
use nalgebra::Vector3;

use crate::avr::{Avr, AvrError};
use crate::board_map as map;
use crate::quadrature;

/// Physics substep, s.
pub const SUBSTEP: f64 = 1e-4;
/// CPU cycles per substep at 16 MHz.
pub const SUBSTEP_CYCLES: u64 = 1600;

/// The robot, its sensors and the chip, in lockstep.
pub struct Rig {
    avr: Avr,
    plant: Plant,
    encoders: [Encoder; 3],
    /// Each encoder's zero (the joint's power-on angle), rad, and its counts per radian: the
    /// encoders' continuous reading, which places each edge within a substep.
    zero: [f64; 3],
    counts_per_radian: f64,
    sensors: [CurrentSensor; 3],
    rng: Rng,
    /// The count each encoder's pins show.
    shown: [i32; 3],
    pwm: [i16; 3],
    /// When `pwm` took its present values, s.
    pwm_since: f64,
    pwm_max: i16,
    /// When each encoder's pins last changed, cycles.
    last_edge: [Option<u64>; 3],
    /// The closest two edges of one encoder have come, cycles.
    min_edge_gap: Option<u64>,
    /// The most counts one encoder moved in one substep.
    max_substep_counts: u32,
}

/// How close the harness has driven encoder edges, and how long the firmware's encoder
/// interrupts waited: an edge that comes before the handler of the one before it has read the
/// pins makes both channels change at once for the firmware (fault `ENCODER`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EncoderTiming {
    /// The closest two successive edges of one encoder, cycles (`None`: fewer than two).
    pub min_edge_gap: Option<u64>,
    /// The longest any encoder interrupt waited from its flag to its entry, cycles.
    pub max_latency: u64,
    /// The longest from an encoder interrupt's flag to its RETI, cycles.
    pub max_response: u64,
    /// The most counts one encoder moved in one substep (×10 for counts per ms).
    pub max_substep_counts: u32,
}

impl Rig {
    /// The firmware `elf` on a fresh chip, the robot at rest on its lower stops, powered on.
    pub fn new(elf: &Path, robot: &RobotDescription) -> Result<Self, AvrError> {
        let mut avr = Avr::load(elf, map::MCU, map::F_CPU)?;
        avr.write_eeprom(map::EEPROM_BOARD_ID, &map::HIL_BOARD_ID.to_le_bytes())?;
        avr.write_eeprom(map::EEPROM_EMULATED, &[map::EMULATED_MARK])?;
        for vector in [map::vector::TICK, map::vector::USART0_RX, map::vector::ADC]
            .into_iter()
            .chain(map::vector::ENCODERS.into_iter().flatten())
        {
            avr.watch_isr(vector)?;
        }
        // The firmware masks the tick while the main loop updates what the tick reads.
        avr.serve_as_level(map::vector::TICK)?;
        let plant = Plant::new(robot);
        let mut rng = Rng::new(robot.simulation.seed);
        let noise = robot.simulation.noise;
        let theta = plant.theta();
        let mut rig = Self {
            zero: theta,
            counts_per_radian: robot.sensors.counts_per_radian(),
            encoders: [0, 1, 2].map(|j| Encoder::new(robot, j, theta[j])),
            sensors: [0, 1, 2].map(|j| CurrentSensor::new(robot, j, noise, &mut rng)),
            rng,
            avr,
            plant,
            shown: [0; 3],
            pwm: [0; 3],
            pwm_since: 0.0,
            pwm_max: i16::try_from(robot.electronics.pwm_max).unwrap_or(255),
            last_edge: [None; 3],
            min_edge_gap: None,
            max_substep_counts: 0,
        };
        for j in 0..3 {
            rig.show_count(j, 0);
        }
        rig.feed_adc();
        Ok(rig)
    }

    /// Simulated time since reset, s.
    pub fn time(&self) -> f64 {
        self.avr.cycle() as f64 / f64::from(map::F_CPU)
    }

    /// The chip.
    pub fn avr(&mut self) -> &mut Avr {
        &mut self.avr
    }

    /// The chip, to read.
    pub fn avr_ref(&self) -> &Avr {
        &self.avr
    }

    /// The physics.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// A hand's force on the platform, N.
    pub fn push(&mut self, force: [f64; 3]) {
        self.plant.set_external_force(Vector3::from(force));
    }

    /// The PWM the firmware drove at the end of the last substep.
    pub fn pwm(&self) -> [i16; 3] {
        self.pwm
    }

    /// The simulated time at which the PWM took its present values (to within a substep), s.
    pub fn pwm_since(&self) -> f64 {
        self.pwm_since
    }

    /// The count the encoder pins show now.
    pub fn shown_counts(&self) -> [i32; 3] {
        self.shown
    }

    /// The encoder edges' spacing and the encoder interrupts' latency so far.
    pub fn encoder_timing(&self) -> EncoderTiming {
        let stats = map::vector::ENCODERS
            .into_iter()
            .flatten()
            .filter_map(|v| self.avr.isr_stats(v));
        let (max_latency, max_response) = stats.fold((0, 0), |(l, r), s| {
            (l.max(s.max_latency), r.max(s.max_response))
        });
        EncoderTiming {
            min_edge_gap: self.min_edge_gap,
            max_latency,
            max_response,
            max_substep_counts: self.max_substep_counts,
        }
    }

    /// One substep (see the module's documentation).
    pub fn step(&mut self) -> Result<(), AvrError> {
        let pwm = self.read_pwm();
        if pwm != self.pwm {
            self.pwm = pwm;
            self.pwm_since = self.time();
        }
        self.plant.set_pwm(self.pwm);
        let before = self.plant.theta();
        self.plant.advance(SUBSTEP);
        self.feed_adc();
        let theta = self.plant.theta();
        let target = [0, 1, 2].map(|j| self.encoders[j].count(theta[j]));
        for j in 0..3 {
            let moved = target[j].abs_diff(self.shown[j]);
            self.max_substep_counts = self.max_substep_counts.max(moved);
        }
        // The joints' positions in counts (the encoder's continuous reading, its windows
        // centred on the counts), linear over the substep: each edge at its own moment.
        let reading = |theta: [f64; 3], zero: [f64; 3]| {
            [0, 1, 2].map(|j| (theta[j] - zero[j]) * self.counts_per_radian)
        };
        let edges = quadrature::edges(
            self.shown,
            target,
            reading(before, self.zero),
            reading(theta, self.zero),
        );
        let start = self.avr.cycle();
        // A joint's next edge at least a cycle after its last (at any speed a real disc keeps
        // its edges apart); the joints' edges may share a cycle.
        let mut last = [0u64; 3];
        for e in edges {
            let offset = ((e.at * SUBSTEP_CYCLES as f64).ceil() as u64).clamp(1, SUBSTEP_CYCLES);
            let offset = offset.max(last[e.joint] + 1);
            last[e.joint] = offset;
            self.avr.run_until(start + offset)?;
            self.show_count(e.joint, self.shown[e.joint] + e.direction);
        }
        self.avr.run_until(start + SUBSTEP_CYCLES)
    }

    fn show_count(&mut self, joint: usize, count: i32) {
        let pins = map::ENCODERS[joint];
        let (a, b) = quadrature::levels(count);
        let (a0, b0) = quadrature::levels(self.shown[joint]);
        if count != self.shown[joint] {
            let now = self.avr.cycle();
            if let Some(last) = self.last_edge[joint] {
                let gap = now - last;
                self.min_edge_gap = Some(self.min_edge_gap.map_or(gap, |g| g.min(gap)));
            }
            self.last_edge[joint] = Some(now);
        }
        if a != a0 || count == self.shown[joint] {
            self.avr.set_pin(pins.port, pins.a, a);
        }
        if b != b0 || count == self.shown[joint] {
            self.avr.set_pin(pins.port, pins.b, b);
        }
        self.shown[joint] = count;
    }

    fn feed_adc(&mut self) {
        let (sensed, pwm, t) = (
            self.plant.sensed_current(),
            self.plant.pwm(),
            self.plant.time(),
        );
        for j in 0..3 {
            let count = self.sensors[j].sample_driven(sensed[j], pwm[j], t, &mut self.rng);
            let count = u32::from(count);
            // The smallest mV that simavr's ⌊mV·1023/5000⌋ turns into `count`.
            let mv = (count * map::ADC_REFERENCE_MV).div_ceil(1023);
            self.avr.set_adc_millivolts(map::CURRENT_ADC[j], mv);
        }
    }

    /// The signed PWM on each bridge, from Timer4's registers and the direction pins.
    fn read_pwm(&mut self) -> [i16; 3] {
        let tccr = self.avr.data(map::TCCR4A);
        let top = u32::from(self.avr.data16(map::ICR4)) + 1;
        let h = self.avr.port(map::PWM_PORT).unwrap_or_default();
        let dir = self.avr.port(map::DIRECTION_PORT).unwrap_or_default();
        [0, 1, 2].map(|j| {
            let connected =
                tccr & (1 << map::COM_BITS[j]) != 0 && h.ddr & (1 << map::PWM_BITS[j]) != 0;
            let driven = dir.ddr & (0b11 << (2 * j)) == 0b11 << (2 * j);
            let sign = match (dir.out >> (2 * j)) & 0b11 {
                0b01 => 1,
                0b10 => -1,
                _ => 0,
            };
            if !connected || !driven || sign == 0 {
                return 0;
            }
            let high = u32::from(self.avr.data16(map::OCR4[j])) + 1;
            let duty = (high.min(top) * 255 + top / 2) / top;
            let magnitude = i16::try_from(duty).unwrap_or(i16::MAX).min(self.pwm_max);
            sign * magnitude
        })
    }
}
