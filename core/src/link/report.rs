//! What the board sends the PC.

use super::bits::{Capabilities, FaultBits, StatusBits};
use super::bytes::{Reader, Writer};
use super::config::Mode;
use super::layout::{Field, Ty};
use super::message::{FieldError, MessageType};

/// `HelloReply`: the board's answer to `Hello`, in the board's own protocol version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HelloReply {
    /// `Hello.nonce`, echoed.
    pub nonce: u32,
    /// This board's identity (a serial number; the emulator's is fixed).
    pub board_id: u32,
    /// Firmware version, major × 256 + minor.
    pub firmware_version: u16,
    /// What the board can do.
    pub capabilities: Capabilities,
    /// Its control loop rate, Hz (the T in the gains' formats is 1/loop_hz).
    pub loop_hz: u16,
    /// Actuators it drives (3).
    pub joints: u8,
    /// Why it last reset: the ATmega2560's MCUSR (bit 0 power-on, 1 external, 2 brown-out,
    /// 3 watchdog, 4 JTAG).
    pub reset_cause: u8,
}

impl HelloReply {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("nonce", Ty::U32, "-", "Hello.nonce echoed"),
        Field::one("board_id", Ty::U32, "-", "board serial number"),
        Field::one("firmware_version", Ty::U16, "-", "major·256 + minor"),
        Field::one("capabilities", Ty::U16, "bits", "DL_CAP_* bits"),
        Field::one("loop_hz", Ty::U16, "Hz", "control loop rate; T = 1/loop_hz"),
        Field::one("joints", Ty::U8, "-", "actuators driven (3)"),
        Field::one(
            "reset_cause",
            Ty::U8,
            "bits",
            "MCUSR at boot: 0 PORF, 1 EXTRF, 2 BORF, 3 WDRF, 4 JTRF",
        ),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.nonce);
        w.u32(self.board_id);
        w.u16(self.firmware_version);
        w.u16(self.capabilities.bits());
        w.u16(self.loop_hz);
        w.u8(self.joints);
        w.u8(self.reset_cause);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self {
            nonce: r.u32(),
            board_id: r.u32(),
            firmware_version: r.u16(),
            capabilities: Capabilities(r.u16()),
            loop_hz: r.u16(),
            joints: r.u8(),
            reset_cause: r.u8(),
        }
    }
}

/// `Telemetry`: one tick's raw measurement and state, every `telemetry_divisor` ticks, in every
/// mode (Idle included: calibration averages it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Telemetry {
    /// The board's clock at the tick's sampling, µs since boot (wraps after 71.6 min).
    pub board_time_us: u32,
    /// Sequence number of the last valid frame the board received from the PC.
    pub last_rx_seq: u16,
    /// Quadrature encoder counts (×4 decoding).
    pub counts: [i32; 3],
    /// Raw 10-bit ADC readings of the current sensors.
    pub adc: [u16; 3],
    /// PWM applied this tick, signed.
    pub pwm: [i16; 3],
    /// State bits.
    pub status: StatusBits,
    /// Latched faults.
    pub faults: FaultBits,
    /// Mode in force.
    pub mode: Mode,
    /// Frames from the PC the board dropped as corrupt (COBS, CRC, size), wrapping.
    pub rx_errors: u8,
}

impl Telemetry {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one(
            "board_time_us",
            Ty::U32,
            "µs",
            "board clock at sampling, since boot (wraps)",
        ),
        Field::one(
            "last_rx_seq",
            Ty::U16,
            "-",
            "seq of the last valid frame from the PC",
        ),
        Field::per_joint(
            "counts",
            Ty::I32,
            "counts",
            "encoder counts (×4 quadrature)",
        ),
        Field::per_joint("adc", Ty::U16, "ADC", "raw 10-bit current sensor reading"),
        Field::per_joint("pwm", Ty::I16, "PWM", "signed duty applied this tick"),
        Field::one("status", Ty::U16, "bits", "DL_ST_* bits (not latched)"),
        Field::one("faults", Ty::U16, "bits", "DL_FLT_* bits (latched)"),
        Field::one("mode", Ty::U8, "enum", "mode in force"),
        Field::one(
            "rx_errors",
            Ty::U8,
            "frames",
            "corrupt frames dropped by the board (wraps)",
        ),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.board_time_us);
        w.u16(self.last_rx_seq);
        w.i32s(&self.counts);
        w.u16s(&self.adc);
        w.i16s(&self.pwm);
        w.u16(self.status.bits());
        w.u16(self.faults.bits());
        w.u8(self.mode as u8);
        w.u8(self.rx_errors);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        Ok(Self {
            board_time_us: r.u32(),
            last_rx_seq: r.u16(),
            counts: r.i32s(),
            adc: r.u16s(),
            pwm: r.i16s(),
            status: StatusBits(r.u16()),
            faults: FaultBits(r.u16()),
            mode: Mode::read(r, "mode")?,
            rx_errors: r.u8(),
        })
    }
}

/// `Pong`: the answer to `Ping`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Pong {
    /// `Ping.host_time_us`, echoed: the PC's round trip is its clock now minus this.
    pub host_time_us: u32,
    /// The board's clock when it answered, µs (relates the two clocks).
    pub board_time_us: u32,
}

impl Pong {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("host_time_us", Ty::U32, "µs", "Ping.host_time_us echoed"),
        Field::one("board_time_us", Ty::U32, "µs", "board clock when answering"),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.host_time_us);
        w.u32(self.board_time_us);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Self {
        Self {
            host_time_us: r.u32(),
            board_time_us: r.u32(),
        }
    }
}

/// `Ack`: the frame with this sequence number was applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ack {
    /// The acknowledged frame's sequence number.
    pub seq: u16,
    /// Its type.
    pub msg_type: MessageType,
}

impl Ack {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("seq", Ty::U16, "-", "seq of the applied frame"),
        Field::one("msg_type", Ty::U8, "type", "its type code"),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u16(self.seq);
        w.u8(self.msg_type.code());
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let seq = r.u16();
        let offset = r.offset();
        let code = r.u8();
        let msg_type = MessageType::from_code(code).ok_or(FieldError {
            field: "msg_type",
            offset,
            value: code.into(),
        })?;
        Ok(Self { seq, msg_type })
    }
}

/// Why the board refused a frame (`Nack.reason`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum NackReason {
    /// The frame's version byte is not the board's; `detail` = the board's version.
    Version = 1,
    /// The type is not a command this board takes (an unknown code, or a board → PC type);
    /// `detail` = the code.
    UnknownType = 2,
    /// The payload is not its type's size; `detail` = the length received.
    BadLength = 3,
    /// A field is invalid or out of range; `detail` = its byte offset in the payload.
    BadField = 4,
    /// Not accepted in the mode in force (a `Setpoint` outside `JointPid`, a `Pwm` outside `Pwm`,
    /// `SetEncoders` in `JointPid`); `detail` = the mode.
    WrongMode = 5,
    /// A latched fault forbids it (a driving mode while faults are latched); `detail` = the
    /// fault bits.
    Faulted = 6,
    /// The board lacks the capability it needs (e.g. `JointPid` without `JOINT_PID`); `detail`
    /// = the capability bit.
    Unsupported = 7,
}

impl NackReason {
    /// Every reason, in code order.
    pub const ALL: [NackReason; 7] = [
        Self::Version,
        Self::UnknownType,
        Self::BadLength,
        Self::BadField,
        Self::WrongMode,
        Self::Faulted,
        Self::Unsupported,
    ];

    /// The reason with this code.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|r| *r as u8 == code)
    }
}

/// `Nack`: the frame with this sequence number was refused and changed nothing. Corrupt frames
/// (COBS, CRC, too short) get no `Nack`: their sequence number cannot be trusted; they are counted
/// in `Telemetry.rx_errors`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Nack {
    /// The refused frame's sequence number.
    pub seq: u16,
    /// Its type code (raw: it may be one the board does not know).
    pub msg_type: u8,
    /// Why.
    pub reason: NackReason,
    /// Reason-specific detail (see [`NackReason`]).
    pub detail: u16,
}

impl Nack {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("seq", Ty::U16, "-", "seq of the refused frame"),
        Field::one("msg_type", Ty::U8, "type", "its type code"),
        Field::one("reason", Ty::U8, "enum", "DL_NACK_* reason"),
        Field::one(
            "detail",
            Ty::U16,
            "-",
            "per reason: version, code, length, field offset, mode, faults, capability",
        ),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u16(self.seq);
        w.u8(self.msg_type);
        w.u8(self.reason as u8);
        w.u16(self.detail);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let seq = r.u16();
        let msg_type = r.u8();
        let offset = r.offset();
        let code = r.u8();
        let reason = NackReason::from_code(code).ok_or(FieldError {
            field: "reason",
            offset,
            value: code.into(),
        })?;
        Ok(Self {
            seq,
            msg_type,
            reason,
            detail: r.u16(),
        })
    }
}

/// No joint in particular (`FaultReport.joint`).
pub const NO_JOINT: u8 = 0xFF;

/// `Fault`: sent on the tick a fault is raised, besides the bits in every later `Telemetry`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultReport {
    /// The board's clock at the fault, µs.
    pub board_time_us: u32,
    /// Every latched fault, this one included.
    pub latched: FaultBits,
    /// The faults this event raised.
    pub raised: FaultBits,
    /// The joint at fault (0..=2), or [`NO_JOINT`].
    pub joint: u8,
}

impl FaultReport {
    /// Layout.
    pub const FIELDS: &'static [Field] = &[
        Field::one("board_time_us", Ty::U32, "µs", "board clock at the fault"),
        Field::one("latched", Ty::U16, "bits", "all latched DL_FLT_* bits"),
        Field::one("raised", Ty::U16, "bits", "the bits this event raised"),
        Field::one("joint", Ty::U8, "-", "joint at fault 0..2, or 0xFF"),
    ];

    pub(crate) fn write(&self, w: &mut Writer) {
        w.u32(self.board_time_us);
        w.u16(self.latched.bits());
        w.u16(self.raised.bits());
        w.u8(self.joint);
    }

    pub(crate) fn read(r: &mut Reader<'_>) -> Result<Self, FieldError> {
        let board_time_us = r.u32();
        let latched = FaultBits(r.u16());
        let raised = FaultBits(r.u16());
        let offset = r.offset();
        let joint = r.u8();
        if joint > 2 && joint != NO_JOINT {
            return Err(FieldError {
                field: "joint",
                offset,
                value: joint.into(),
            });
        }
        Ok(Self {
            board_time_us,
            latched,
            raised,
            joint,
        })
    }
}
