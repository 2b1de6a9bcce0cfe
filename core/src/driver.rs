//! The hardware boundary, as ros2_control draws it: a driver `read`s measurements and `write`s
//! commands; a controller turns one into the other; a loop owns both and times them. The simulator
//! is a driver like any other, so the loop cannot tell it from the bench robot.

/// What the robot's sensors report in one cycle, raw and converted as the board's firmware does.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// θ1 of each leg, rad: the encoder count turned into an angle.
    pub theta: [f64; 3],
    /// Coil current of each actuator, A: the ADC reading turned into a current.
    pub current: [f64; 3],
    /// Quadrature encoder counts since power-on (whole counts: the resolution of `theta`).
    pub encoder_counts: [i32; 3],
    /// Raw ADC readings of the current sensors (whole counts: the resolution of `current`).
    pub current_counts: [u16; 3],
    /// The platform force sensor's reading, N, where one is fitted (the force the hand passes into the
    /// platform).
    pub force: Option<[f64; 3]>,
}

/// What the motor drivers are told in one cycle: the H-bridge direction pins and 8-bit PWM of each
/// actuator, as one signed duty (`-pwm_max..=pwm_max`; the sign picks the direction).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActuatorCommand {
    /// Signed PWM duty per actuator.
    pub pwm: [i16; 3],
}

impl ActuatorCommand {
    /// All coils unpowered: the safe state.
    pub const OFF: Self = Self { pwm: [0; 3] };
}

/// Why a driver could not read or write.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The hardware did not answer in time.
    #[error("driver did not answer within {after_ms} ms")]
    Timeout {
        /// How long the driver waited, ms.
        after_ms: u64,
    },
    /// The link to the hardware failed.
    #[error("driver link failed: {message}")]
    Link {
        /// The underlying error.
        message: String,
    },
    /// The hardware answered with something the driver does not understand.
    #[error("driver protocol error: {message}")]
    Protocol {
        /// What was wrong.
        message: String,
    },
    /// The driver cannot do what was asked (e.g. apply an external force to real hardware).
    #[error("the {driver} driver cannot {what}")]
    Unsupported {
        /// The driver's name.
        driver: &'static str,
        /// What it cannot do.
        what: &'static str,
    },
}

/// A fault a simulator can be told to act out, to exercise the watchdog and the safe states.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum SimFault {
    /// The link goes silent: every read times out, as a pulled cable would.
    Stall,
    /// The link answers again.
    Recover,
}

/// A robot, real or simulated.
pub trait Driver: Send {
    /// Short name for logs and the API (`sim`, `serial`).
    fn name(&self) -> &'static str;

    /// Measurements at the start of a cycle. `period` is the time since the previous `read`, s; a
    /// simulator advances its physics by it under the last written command, hardware ignores it.
    fn read(&mut self, period: f64) -> Result<Measurement, DriverError>;

    /// Commands the actuators until the next `write`.
    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError>;

    /// Applies a force (N, robot frame) to the platform until changed: the hand of a person pushing
    /// the robot. Only a simulator can; hardware is pushed by real hands.
    fn set_external_force(&mut self, force: [f64; 3]) -> Result<(), DriverError> {
        let _ = force;
        Err(DriverError::Unsupported {
            driver: self.name(),
            what: "apply an external force",
        })
    }

    /// Acts out a fault (simulators only).
    fn inject_fault(&mut self, fault: SimFault) -> Result<(), DriverError> {
        let _ = fault;
        Err(DriverError::Unsupported {
            driver: self.name(),
            what: "act out faults",
        })
    }
}
