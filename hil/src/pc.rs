//! The PC's side of the board link, as much as the harness's own scenario and its tests need: a
//! frame encoder and decoder (delta-core's), and the conversion of the robot description into the
//! board's `Config` and `Setpoint` integers (docs/SERIAL.md section 9, "Converting on the PC").
//! The server's serial driver (issue 10) is the full client; this one drives the firmware without
//! a server.

use delta_core::control::Compliance;
use delta_core::control::fixed_point::LoopParams;
use delta_core::link::fixed::current_q4;
use delta_core::link::{
    Config, Decoder, Encoder, Frame, LinkError, Message, Mode, Setpoint, SetpointFlags,
};
use delta_core::robot::RobotDescription;
use delta_core::statics::StaticModel;

/// The board's loop rate, Hz (HelloReply.loop_hz of this firmware).
pub const LOOP_HZ: f64 = 1000.0;

/// Frames in and out.
#[derive(Debug, Default)]
pub struct Client {
    encoder: Encoder,
    decoder: Decoder,
}

impl Client {
    /// A client starting at sequence number 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// The bytes of `message` as the next frame.
    pub fn frame(&mut self, message: &Message) -> Vec<u8> {
        self.encoder.encode(message).as_bytes().to_vec()
    }

    /// The sequence number the next frame gets.
    pub fn next_seq(&self) -> u16 {
        self.encoder.next_seq()
    }

    /// The frames `bytes` complete.
    pub fn decode(&mut self, bytes: &[u8]) -> Vec<Result<Frame, LinkError>> {
        self.decoder.feed(bytes).collect()
    }

    /// The decoder's counters.
    pub fn decoder(&self) -> &Decoder {
        &self.decoder
    }
}

/// The robot's units as the board counts them.
#[derive(Debug, Clone)]
pub struct Units {
    /// Encoder counts per radian.
    pub counts_per_radian: f64,
    /// Amperes per ADC count as a driver converts its readings (the nominal sensitivity), and as
    /// `LoopParams` converts the margin and the limiter's gain.
    pub amps_per_count: f64,
    /// PWM per ampere of holding current: R / (V_supply / pwm_max).
    pub pwm_per_amp: f64,
    /// The angle at count 0 (homed on the lower stop), rad.
    pub zero: f64,
    statics: StaticModel,
}

impl Units {
    /// Of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        let s = &robot.sensors;
        let e = &robot.electronics;
        Self {
            counts_per_radian: s.counts_per_radian(),
            amps_per_count: s.amps_per_count(),
            pwm_per_amp: robot.actuator.resistance / (e.supply_voltage / f64::from(e.pwm_max)),
            zero: robot.geometry.joint_range[0],
            statics: StaticModel::new(robot),
        }
    }

    /// The count at angle `theta`, rad.
    pub fn count(&self, theta: f64) -> i32 {
        ((theta - self.zero) * self.counts_per_radian).round() as i32
    }

    /// The angle at `count`, rad.
    pub fn angle(&self, count: i32) -> f64 {
        self.zero + f64::from(count) / self.counts_per_radian
    }

    /// The static model's current per joint at angles `theta`, A (zero where the legs do not
    /// assemble).
    pub fn holding_current(&self, theta: &[f64; 3]) -> [f64; 3] {
        self.statics
            .at_angles(theta)
            .map(|s| s.map(|j| j.current))
            .unwrap_or([0.0; 3])
    }
}

/// The board's `Config` for `robot` in `mode`, telemetry every `divisor` ticks, count limits the
/// stroke's (counts from the lower stop): the joint loop's integers are delta-core's own
/// (`LoopParams`, what `JointLoops` runs), so the board runs the simulator's loop to the bit.
pub fn config(robot: &RobotDescription, mode: Mode, divisor: u16) -> Result<Config, LinkError> {
    let c = &robot.control;
    let units = Units::new(robot);
    let compliance = Compliance {
        enabled: c.compliance,
        margin: c.compliance_margin,
    };
    let mut config = Config {
        mode,
        telemetry_divisor: divisor,
        count_min: [0; 3],
        count_max: [units.count(robot.geometry.joint_range[1]); 3],
        ..Config::default()
    };
    config.set_loop_params(&LoopParams::new(robot, c, compliance, 1.0 / LOOP_HZ));
    config.validate()?;
    Ok(config)
}

/// A `Setpoint` towards angles `target` (rad), with the static model's
/// feedforward at the target and its expected current at the `measured` angles.
pub fn setpoint(
    units: &Units,
    pwm_max: u16,
    target: &[f64; 3],
    measured: &[f64; 3],
    limit: bool,
) -> Setpoint {
    let ff = units.holding_current(target);
    let expected = units.holding_current(measured);
    let max = f64::from(pwm_max);
    Setpoint {
        target: target.map(|t| units.count(t)),
        feedforward_pwm: ff.map(|i| (i * units.pwm_per_amp).round().clamp(-max, max) as i16),
        expected_current_q4: expected
            .map(|i| current_q4("expected_current", i / units.amps_per_count).unwrap_or(0)),
        flags: if limit {
            SetpointFlags::LIMIT
        } else {
            SetpointFlags::EMPTY
        },
    }
}
