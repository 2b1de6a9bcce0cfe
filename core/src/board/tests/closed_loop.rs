//! The board model on the [`Rig`] against the physics, in memory: a PC that starts it up as
//! `docs/SERIAL.md` section 11 says and streams setpoints, the counts following them, and a push
//! the current limit yields to.

use super::*;
use crate::board::Rig;
use crate::link::{SetEncoders, Setpoint, SetpointFlags, StatusBits};
use crate::robot::RobotDescription;
use crate::statics::StaticModel;

/// A PC on the rig's UART: it sends frames between substeps and reads the board's.
struct Pc {
    rig: Rig,
    robot: RobotDescription,
    statics: StaticModel,
    encoder: Encoder,
    decoder: Decoder,
    wire: Vec<u8>,
    frames: Vec<Frame>,
    /// When the PC last sent a frame, simulated s.
    last_sent: f64,
}

impl Pc {
    fn new() -> Self {
        let robot = RobotDescription::vca_delta();
        let mut rig = Rig::new(&robot, Board::new(Identity::EMULATOR));
        let mut wire = Vec::new();
        rig.boot(&mut wire);
        Self {
            rig,
            statics: StaticModel::new(&robot),
            robot,
            encoder: Encoder::new(),
            decoder: Decoder::new(),
            wire,
            frames: Vec::new(),
            last_sent: 0.0,
        }
    }

    /// Sends `message` now; then runs the rest of this millisecond and its tick.
    fn send(&mut self, message: &Message) -> u16 {
        let seq = self.encoder.next_seq();
        let bytes = self.encoder.encode(message);
        self.last_sent = self.rig.time();
        self.rig.receive(&bytes, &mut self.wire);
        self.run_ms();
        seq
    }

    fn run_ms(&mut self) {
        self.rig.run_ms(&mut self.wire);
        let bytes = std::mem::take(&mut self.wire);
        for f in self.decoder.feed(&bytes) {
            self.frames.push(f.expect("valid frames"));
        }
    }

    fn acked(&mut self, message: &Message) {
        let seq = self.send(message);
        assert!(
            self.frames
                .iter()
                .any(|f| matches!(f.message, Message::Ack(a) if a.seq == seq)),
            "{message:?} not acknowledged: {:?}",
            self.frames
        );
        self.frames.clear();
    }

    /// The count at angle `theta`, homed on the lower stop.
    fn count(&self, theta: f64) -> i32 {
        ((theta - self.robot.geometry.joint_range[0]) * self.robot.sensors.counts_per_radian())
            .round() as i32
    }

    fn angle(&self, count: i32) -> f64 {
        self.robot.geometry.joint_range[0]
            + f64::from(count) / self.robot.sensors.counts_per_radian()
    }

    /// The setpoint towards `theta` with the static model's feedforward and expected current.
    fn setpoint(&self, theta: f64, measured: [i32; 3]) -> Setpoint {
        let pwm_per_amp = self.robot.actuator.resistance
            / (self.robot.electronics.supply_voltage / f64::from(self.robot.electronics.pwm_max));
        let amps_per_count = 5.0 / 1024.0 / 0.185;
        let current = |angles: [f64; 3]| {
            self.statics
                .at_angles(&angles)
                .map(|s| s.map(|j| j.current))
                .unwrap_or([0.0; 3])
        };
        let ff = current([theta; 3]);
        let expected = current(measured.map(|c| self.angle(c)));
        Setpoint {
            target: [self.count(theta); 3],
            feedforward_pwm: ff.map(|i| (i * pwm_per_amp).round() as i16),
            expected_current_q4: expected.map(|i| (i / amps_per_count * 16.0).round() as i16),
            flags: SetpointFlags::LIMIT,
        }
    }

    /// Runs `ms` milliseconds, a setpoint towards `theta` after each telemetry; returns the
    /// telemetry.
    fn track(&mut self, theta: f64, ms: u32) -> Vec<Telemetry> {
        let mut seen = Vec::new();
        for _ in 0..ms {
            self.run_ms();
            let last = self.frames.drain(..).fold(None, |last, f| match f.message {
                Message::Telemetry(t) => Some(t),
                _ => last,
            });
            if let Some(t) = last {
                seen.push(t);
                let sp = self.setpoint(theta, t.counts);
                let bytes = self.encoder.encode(&Message::Setpoint(sp));
                self.last_sent = self.rig.time();
                self.rig.receive(&bytes, &mut self.wire);
            }
        }
        seen
    }
}

#[test]
fn the_counts_follow_setpoints_on_the_physics_and_a_push_makes_the_limit_yield() {
    let mut pc = Pc::new();
    assert_eq!(pc.wire, [0], "the boot delimiter");
    pc.wire.clear();
    let c = Config {
        telemetry_divisor: 2,
        watchdog_ms: 50,
        ..config(Mode::Idle)
    };
    pc.acked(&Message::Config(c));
    pc.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    pc.acked(&Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }));
    // Calibrate the current sensors' zeros at rest with the coils off, as the PC's start-up does
    // (each unit's offset is the plant's, `[plant].current_offset`).
    let idle = pc.track(pc.robot.geometry.joint_range[0], 300);
    let adc_zero_q4 = [0, 1, 2].map(|j| {
        let sum: f64 = idle.iter().map(|t| f64::from(t.adc[j])).sum();
        (16.0 * sum / idle.len().max(1) as f64).round() as u16
    });
    let c = Config { adc_zero_q4, ..c };
    pc.acked(&Message::Config(Config {
        mode: Mode::JointPid,
        ..c
    }));

    let range = pc.robot.geometry.joint_range;
    let mid = 0.5 * (range[0] + range[1]);
    let goal = pc.count(mid);
    let t = pc.track(mid, 1500);
    assert!(
        (720..=760).contains(&t.len()),
        "500 Hz of telemetry: {}",
        t.len()
    );
    let last = t.last().expect("telemetry");
    assert!(
        last.faults.is_empty() && last.mode == Mode::JointPid,
        "{last:?}"
    );
    for j in 0..3 {
        assert!(
            (last.counts[j] - goal).abs() <= 2,
            "{:?} vs {goal}",
            last.counts
        );
        // The encoders count from the stops as built: the true angle is the target plus the
        // joint's encoder zero error (`[plant]`), which the board does not know.
        let theta = pc.rig.plant().theta()[j] - pc.robot.plant.encoder_zero[j];
        assert!(
            (theta - mid).abs() < 0.002,
            "the plant agrees: {theta} vs {mid}"
        );
    }

    // A 5 N push down: the current limit pauses at least one joint's PID, which yields.
    pc.rig.push([0.0, 0.0, -5.0]);
    let t = pc.track(mid, 500);
    assert!(
        t.iter()
            .any(|t| (0..3).any(|j| t.status.contains(StatusBits::limit(j)))),
        "the limit acted"
    );
    let moved = t
        .iter()
        .flat_map(|t| t.counts)
        .map(|c| (c - goal).abs())
        .max();
    assert!(
        moved.is_some_and(|m| m >= 5),
        "it yielded: {moved:?} counts"
    );
    // Let go: back to the goal.
    pc.rig.push([0.0; 3]);
    let t = pc.track(mid, 1500);
    let last = t.last().expect("telemetry");
    assert!(
        last.counts.iter().all(|c| (c - goal).abs() <= 2),
        "{:?}",
        last.counts
    );
}

#[test]
fn silence_trips_the_watchdog_and_the_coils_go_off() {
    let mut pc = Pc::new();
    pc.acked(&Message::Config(Config {
        telemetry_divisor: 2,
        ..config(Mode::Idle)
    }));
    pc.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    pc.acked(&Message::Config(Config {
        telemetry_divisor: 2,
        ..config(Mode::JointPid)
    }));
    let range = pc.robot.geometry.joint_range;
    pc.track(0.5 * (range[0] + range[1]), 300);
    assert!(pc.rig.pwm().iter().any(|&p| p != 0), "holding mid-stroke");
    let silent_from = pc.last_sent;
    for _ in 0..60 {
        pc.run_ms();
    }
    assert_eq!(pc.rig.pwm(), [0; 3]);
    // Tripped on the 51st tick after the last frame: 51 ms of silence.
    let off_after = pc.rig.pwm_since() - silent_from;
    assert!((off_after - 0.051).abs() < 1e-9, "{off_after} s");
    assert!(pc.rig.board().faults().contains(FaultBits::WATCHDOG));
}

/// A board started up as the test above does (zeros calibrated at rest), in `JointPid`.
fn started() -> Pc {
    let mut pc = Pc::new();
    pc.wire.clear();
    let c = Config {
        telemetry_divisor: 2,
        watchdog_ms: 50,
        ..config(Mode::Idle)
    };
    pc.acked(&Message::Config(c));
    pc.acked(&Message::ClearFaults(ClearFaults {
        mask: FaultBits::ALL,
    }));
    pc.acked(&Message::SetEncoders(SetEncoders {
        counts: [0; 3],
        mask: 0b111,
    }));
    let idle = pc.track(pc.robot.geometry.joint_range[0], 300);
    let adc_zero_q4 = [0, 1, 2].map(|j| {
        let sum: f64 = idle.iter().map(|t| f64::from(t.adc[j])).sum();
        (16.0 * sum / idle.len().max(1) as f64).round() as u16
    });
    pc.acked(&Message::Config(Config {
        mode: Mode::JointPid,
        adc_zero_q4,
        ..c
    }));
    pc
}

/// Joint 0's mean PWM over a constant-speed move from `from` to `to` (0.2 rad/s, the first 200
/// ms left out): as applied every tick, and as every-other-tick `Telemetry` reports it.
fn move_means(pc: &mut Pc, from: f64, to: f64) -> (f64, f64) {
    let ms = ((to - from).abs() / 0.2 * 1000.0) as u32;
    let (mut applied, mut reported) = (Vec::new(), Vec::new());
    for k in 0..ms {
        let theta = from + (to - from) * f64::from(k) / f64::from(ms);
        pc.run_ms();
        let last = pc.frames.drain(..).fold(None, |last, f| match f.message {
            Message::Telemetry(t) => Some(t),
            _ => last,
        });
        if k > 200 {
            applied.push(f64::from(pc.rig.pwm()[0]));
        }
        if let Some(t) = last {
            if k > 200 {
                reported.push(f64::from(t.pwm[0]));
            }
            let bytes = pc
                .encoder
                .encode(&Message::Setpoint(pc.setpoint(theta, t.counts)));
            pc.rig.receive(&bytes, &mut pc.wire);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    (mean(&applied), mean(&reported))
}

#[test]
fn telemetry_at_half_the_tick_rate_misses_part_of_a_moves_pwm() {
    // Setpoints at 500 Hz step the target every other tick, so the PWM has a two-tick component;
    // Telemetry at 500 Hz samples it at one phase. Over a move the reported mean stays within
    // half a PWM of the applied one, but the up-and-down difference, where the calibration's
    // electrical fit finds the back-EMF, comes out short (measured: 26.29 against 26.59 PWM,
    // 0.014 V of the 0.12 V the back-EMF accounts for): why `calibrate --driver serial` finds
    // the torque constant low (docs/MODELS.md, "Calibration over the serial link").
    let mut pc = started();
    let range = pc.robot.geometry.joint_range;
    let (lo, hi) = (
        range[0] + 0.3 * (range[1] - range[0]),
        range[0] + 0.7 * (range[1] - range[0]),
    );
    pc.track(lo, 1500);
    let (up_applied, up_reported) = move_means(&mut pc, lo, hi);
    let (down_applied, down_reported) = move_means(&mut pc, hi, lo);
    eprintln!(
        "up: applied {up_applied:.3}, reported {up_reported:.3}; down: applied \
         {down_applied:.3}, reported {down_reported:.3} PWM"
    );
    assert!((up_applied - up_reported).abs() < 0.5);
    assert!((down_applied - down_reported).abs() < 0.5);
    let (applied, reported) = (up_applied - down_applied, up_reported - down_reported);
    assert!(
        reported < applied,
        "the reported difference falls short: {reported} < {applied}"
    );
}
