//! The board's state and its 1 kHz tick: `firmware/src/board.c` in Rust, field for field and in
//! the same order of checks (the frame handling is in [`super::handle`]).

use crate::link::{
    Capabilities, Config, FaultBits, FaultReport, LINK_VERSION, Message, Mode, Setpoint,
    SetpointFlags, StatusBits, Telemetry, frame, report::NO_JOINT,
};

use super::joint::FixedLoops;
use super::port::{Inputs, Port};
use super::receiver::Receiver;

/// Firmware version reported in `HelloReply`, major·256 + minor (`BOARD_FIRMWARE_VERSION`): the
/// model answers as the firmware it mirrors.
pub const FIRMWARE_VERSION: u16 = 0x0100;
/// The loop rate, Hz (`BOARD_LOOP_HZ`): one [`Board::tick`] per millisecond.
pub const LOOP_HZ: u16 = 1000;
/// Actuators driven.
pub const JOINTS: u8 = 3;
/// `HelloReply.reset_cause` of a board switched on: MCUSR's PORF.
pub const RESET_POWER_ON: u8 = 0b1;

/// Who the board is, fixed at boot (`board_identity` of `board.h`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// Serial number (`HelloReply.board_id`).
    pub board_id: u32,
    /// What it can do.
    pub capabilities: Capabilities,
    /// MCUSR at boot.
    pub reset_cause: u8,
}

impl Identity {
    /// The board emulator's: every capability of the firmware, and `EMULATED`; board id
    /// 0xE_0001; powered on.
    pub const EMULATOR: Self = Self {
        board_id: 0xE_0001,
        capabilities: Capabilities(
            Capabilities::PWM.0
                | Capabilities::JOINT_PID.0
                | Capabilities::CURRENT_LIMIT.0
                | Capabilities::EMULATED.0,
        ),
        reset_cause: RESET_POWER_ON,
    };
}

/// The board: modes, faults, the link watchdog, telemetry and the joint loops, with no clock and
/// no I/O (frames and ticks in, frames and PWM out through a [`Port`]).
///
/// Drive it as the firmware's two contexts do: [`Board::tick`] once a millisecond with the sampled
/// [`Inputs`] (the timer interrupt), and, between ticks, [`Board::receive`] with the bytes the
/// UART received and [`Board::service`] after each tick (the main loop, which sends what the tick
/// left to send).
#[derive(Debug, Clone)]
pub struct Board {
    pub(super) version: u8,
    pub(super) id: Identity,

    /// The configuration in force (the defaults of `set_default_config` until the first `Config`).
    pub(super) config: Config,
    pub(super) configured: bool,
    pub(super) encoders_set: bool,

    pub(super) mode: Mode,
    pub(super) faults: FaultBits,
    /// Ticks since the last valid frame.
    pub(super) wd_age: u16,
    /// `JointPid`: the setpoint in force.
    pub(super) setpoint: Setpoint,
    /// `Pwm`: the last `Pwm`.
    pub(super) pwm_cmd: [i16; 3],
    pub(super) loops: FixedLoops,

    /// `board_in`: the last tick's inputs (telemetry reports them; `SetEncoders` writes counts).
    pub(super) inputs: Inputs,
    /// `board_pwm`: what the last tick left for the H-bridges.
    pub(super) pwm_out: [i16; 3],
    pub(super) time_us: u32,
    pub(super) ticks: u16,
    pub(super) pwm_applied: [i16; 3],
    pub(super) status: StatusBits,
    pub(super) telemetry_count: u16,
    pub(super) led: bool,

    pub(super) telemetry_due: bool,
    pub(super) fault_raised: FaultBits,
    pub(super) fault_joint: u8,
    pub(super) fault_time_us: u32,

    pub(super) rx: Receiver,
    pub(super) tx_seq: u16,
    pub(super) last_rx_seq: u16,
    pub(super) rx_errors: u8,
}

impl Board {
    /// A board at power-on speaking [`LINK_VERSION`]: `Idle`, nothing configured, fault `RESET`
    /// latched (`board_init`).
    pub fn new(id: Identity) -> Self {
        Self::with_version(id, LINK_VERSION)
    }

    /// A board that speaks link protocol `version` instead: it stamps every frame it sends with it
    /// and refuses the PC's frames of any other (the emulator's `--protocol-version`).
    pub fn with_version(id: Identity, version: u8) -> Self {
        Self {
            version,
            id,
            config: Config::default(),
            configured: false,
            encoders_set: false,
            mode: Mode::Idle,
            faults: FaultBits::RESET,
            wd_age: 0,
            setpoint: Setpoint::default(),
            pwm_cmd: [0; 3],
            loops: FixedLoops::default(),
            inputs: Inputs::default(),
            pwm_out: [0; 3],
            time_us: 0,
            ticks: 0,
            pwm_applied: [0; 3],
            status: StatusBits::EMPTY,
            telemetry_count: 0,
            led: false,
            telemetry_due: false,
            fault_raised: FaultBits::EMPTY,
            fault_joint: NO_JOINT,
            fault_time_us: 0,
            rx: Receiver::new(),
            tx_seq: 0,
            last_rx_seq: 0,
            rx_errors: 0,
        }
    }

    /// What the firmware's `main` sends before its loop: one delimiter, which ends whatever
    /// partial frame the PC's side holds (`docs/SERIAL.md` section 3).
    pub fn boot(&mut self, port: &mut impl Port) {
        port.write(&[frame::DELIMITER], true);
    }

    /// The protocol version it speaks.
    pub fn version(&self) -> u8 {
        self.version
    }

    /// Who it is.
    pub fn identity(&self) -> Identity {
        self.id
    }

    /// The mode in force.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The latched faults.
    pub fn faults(&self) -> FaultBits {
        self.faults
    }

    /// The status bits of the last tick.
    pub fn status(&self) -> StatusBits {
        self.status
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The PWM the last tick left for the H-bridges (an `EStop` since has zeroed the outputs
    /// through [`Port::pwm_off`] already).
    pub fn pwm(&self) -> [i16; 3] {
        self.pwm_out
    }

    /// Whether the status LED is lit after the last tick: steady while driving, 1 Hz blink idle,
    /// 8 Hz blink with faults latched.
    pub fn led(&self) -> bool {
        self.led
    }

    /// Corrupt frames dropped since boot (wraps): `Telemetry.rx_errors`.
    pub fn rx_errors(&self) -> u8 {
        self.rx_errors
    }

    /// Latches `bits` (those not latched yet are "raised": a `Fault` frame reports them), and puts
    /// the board in `Idle` with its coils off.
    pub(super) fn raise_fault(&mut self, bits: FaultBits, joint: u8) {
        let fresh = FaultBits(bits.0 & !self.faults.0);
        self.mode = Mode::Idle;
        if fresh.is_empty() {
            return;
        }
        self.faults |= fresh;
        self.fault_raised |= fresh;
        self.fault_joint = joint;
        self.fault_time_us = self.time_us;
    }

    /// One 1 kHz tick with the inputs sampled at its start (`board_tick`): faults, the watchdog,
    /// the PWM for the mode in force, status, whether telemetry is due. Returns the PWM for the
    /// H-bridges; [`Board::service`] then sends what became due.
    pub fn tick(&mut self, inputs: &Inputs) -> [i16; 3] {
        self.inputs = *inputs;
        self.time_us = self.time_us.wrapping_add(1000);
        self.ticks = self.ticks.wrapping_add(1);
        self.wd_age = self.wd_age.saturating_add(1);

        if inputs.loop_overrun {
            self.raise_fault(FaultBits::LOOP_OVERRUN, NO_JOINT);
        }
        if inputs.rx_overrun {
            self.raise_fault(FaultBits::RX_OVERRUN, NO_JOINT);
        }
        // Section 12: in a driving mode, nothing valid heard for watchdog_ms: coils off.
        if self.mode != Mode::Idle && self.wd_age > self.config.watchdog_ms {
            self.raise_fault(FaultBits::WATCHDOG, NO_JOINT);
        }
        for j in 0..3 {
            if inputs.encoder_errors & (1 << j) != 0 {
                self.raise_fault(FaultBits::ENCODER, j as u8);
            }
        }
        if inputs.adc_valid {
            // The current filter runs in every mode: the overcurrent fault guards Pwm too.
            let over = self.loops.current(&self.config, inputs.adc);
            for j in 0..3 {
                let adc = inputs.adc[j];
                if adc == 0 || adc >= 1023 {
                    self.raise_fault(FaultBits::ADC, j as u8);
                }
                if over & (1 << j) != 0 {
                    self.raise_fault(FaultBits::OVERCURRENT, j as u8);
                }
            }
        }

        // Faults raised above have put the board in Idle already.
        let pwm_max = self.config.pwm_max as i16;
        let mut status = StatusBits::EMPTY;
        self.pwm_out = match self.mode {
            Mode::JointPid => {
                let pwm = self.loops.pid(&self.config, inputs.counts, &self.setpoint);
                for (j, limiting) in self.loops.limiting().into_iter().enumerate() {
                    if limiting {
                        status |= StatusBits::limit(j);
                    }
                }
                pwm
            }
            // Checked against the pwm_max of its day; a later Config may have lowered it.
            Mode::Pwm => self.pwm_cmd.map(|p| p.clamp(-pwm_max, pwm_max)),
            Mode::Idle => [0; 3],
        };
        for j in 0..3 {
            if self.pwm_out[j].abs() == pwm_max {
                status |= StatusBits::saturated(j);
            }
        }
        self.pwm_applied = self.pwm_out;
        if self.mode != Mode::Idle {
            status |= StatusBits::ENABLED;
        }
        if self.configured {
            status |= StatusBits::CONFIGURED;
        }
        if self.encoders_set {
            status |= StatusBits::ENCODERS_SET;
        }
        self.status = status;

        if self.configured {
            self.telemetry_count += 1;
            if self.telemetry_count >= self.config.telemetry_divisor {
                self.telemetry_count = 0;
                self.telemetry_due = true;
            }
        }

        self.led = if !self.faults.is_empty() {
            self.ticks & 0x7F < 0x40
        } else {
            self.mode != Mode::Idle || self.ticks & 0x3FF < 0x200
        };
        self.pwm_out
    }

    /// Whether [`Board::service`] has something to send (`board_due`).
    pub fn pending(&self) -> bool {
        self.telemetry_due || !self.fault_raised.is_empty()
    }

    /// Sends what the tick left to send: a `Fault` for faults raised since, then the due
    /// `Telemetry` with the last tick's values (`board_service`).
    pub fn service(&mut self, port: &mut impl Port) {
        if !self.fault_raised.is_empty() {
            let report = FaultReport {
                board_time_us: self.fault_time_us,
                latched: self.faults,
                raised: std::mem::take(&mut self.fault_raised),
                joint: self.fault_joint,
            };
            self.send(port, &Message::Fault(report), true);
        }
        if std::mem::take(&mut self.telemetry_due) {
            let t = Telemetry {
                board_time_us: self.time_us,
                last_rx_seq: self.last_rx_seq,
                counts: self.inputs.counts,
                adc: self.inputs.adc,
                pwm: self.pwm_applied,
                status: self.status,
                faults: self.faults,
                mode: self.mode,
                rx_errors: self.rx_errors,
            };
            // No room: this sample is dropped; the next one is due in telemetry_divisor ticks.
            self.send(port, &Message::Telemetry(t), false);
        }
    }

    /// Encodes `message` as the board's next frame and writes it; the sequence number advances
    /// only for a frame the port took.
    pub(super) fn send(&mut self, port: &mut impl Port, message: &Message, must: bool) -> bool {
        let wire = frame::encode(self.version, self.tx_seq, message);
        let sent = port.write(&wire, must);
        if sent {
            self.tx_seq = self.tx_seq.wrapping_add(1);
        }
        sent
    }

    /// The setpoint that holds every joint where it is, until the PC's first (entering
    /// `JointPid`: no feedforward, no limit).
    pub(super) fn hold_here(&self) -> Setpoint {
        Setpoint {
            target: self.inputs.counts,
            feedforward_pwm: [0; 3],
            expected_current_q4: [0; 3],
            flags: SetpointFlags::EMPTY,
        }
    }
}
