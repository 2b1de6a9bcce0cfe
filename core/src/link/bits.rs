//! The bit fields of the protocol: the board's capabilities, its status and fault words, and the
//! flags of the PC's configuration and setpoints. Each is a newtype over its wire integer with the
//! defined bits as constants; `NAMES` lists them for logs and for `docs/SERIAL.md`.
//!
//! Fields the board reports (capabilities, status, faults) keep bits this side does not know, so a
//! newer board's extra bits survive into logs; fields the PC sends (flags) must have their reserved
//! bits clear, and a frame with one set is refused.

macro_rules! bit_field {
    (
        $(#[$meta:meta])*
        $name:ident($repr:ty) {
            $($(#[$bit_meta:meta])* $bit:ident = $shift:expr, $label:literal;)*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
        pub struct $name(pub $repr);

        impl $name {
            $($(#[$bit_meta])* pub const $bit: Self = Self(1 << $shift);)*
            /// No bit set.
            pub const EMPTY: Self = Self(0);
            /// Every defined bit.
            pub const ALL: Self = Self(0 $(| (1 << $shift))*);
            /// Each defined bit with its name, lowest first.
            pub const NAMES: &'static [(Self, &'static str)] = &[$((Self::$bit, $label)),*];

            /// The wire value.
            pub const fn bits(self) -> $repr {
                self.0
            }

            /// Whether every bit of `other` is set.
            pub const fn contains(self, other: Self) -> bool {
                self.0 & other.0 == other.0
            }

            /// Whether no bit is set.
            pub const fn is_empty(self) -> bool {
                self.0 == 0
            }

            /// The bits set that this version does not define.
            pub const fn unknown(self) -> $repr {
                self.0 & !Self::ALL.0
            }

            /// The names of the defined bits that are set.
            pub fn names(self) -> impl Iterator<Item = &'static str> {
                Self::NAMES.iter().filter(move |(b, _)| self.contains(*b)).map(|(_, n)| *n)
            }
        }

        impl std::ops::BitOr for $name {
            type Output = Self;
            fn bitor(self, rhs: Self) -> Self {
                Self(self.0 | rhs.0)
            }
        }

        impl std::ops::BitOrAssign for $name {
            fn bitor_assign(&mut self, rhs: Self) {
                self.0 |= rhs.0;
            }
        }
    };
}

bit_field! {
    /// What a board can do (`HelloReply.capabilities`). The PC claims nothing the board lacks: no
    /// joint PID without `JOINT_PID`, no `--inner-loop pc` without `PWM`.
    Capabilities(u16) {
        /// Mode `Pwm`: applies the PC's PWM as sent.
        PWM = 0, "pwm";
        /// Mode `JointPid`: runs the eq. 11/12 joint PID at its loop rate.
        JOINT_PID = 1, "joint_pid";
        /// The current limit that pauses a joint's PID (needs `JOINT_PID`).
        CURRENT_LIMIT = 2, "current_limit";
        /// A hardware e-stop input, reported as fault `ESTOP`.
        ESTOP_INPUT = 3, "estop_input";
        /// Not hardware: the board emulator, or the firmware in a simulated ATmega2560.
        EMULATED = 4, "emulated";
    }
}

bit_field! {
    /// The board's state this tick (`Telemetry.status`); not latched.
    StatusBits(u16) {
        /// The H-bridges are driven: mode `Pwm` or `JointPid`, no fault latched.
        ENABLED = 0, "enabled";
        /// A valid `Config` has been applied since reset.
        CONFIGURED = 1, "configured";
        /// `SetEncoders` has set the counts since reset (the actuators are homed).
        ENCODERS_SET = 2, "encoders_set";
        /// Joint 0's PID is paused by the current limit.
        LIMIT_0 = 3, "limit_0";
        /// Joint 1's PID is paused by the current limit.
        LIMIT_1 = 4, "limit_1";
        /// Joint 2's PID is paused by the current limit.
        LIMIT_2 = 5, "limit_2";
        /// Joint 0's PWM is at ±pwm_max.
        SATURATED_0 = 6, "saturated_0";
        /// Joint 1's PWM is at ±pwm_max.
        SATURATED_1 = 7, "saturated_1";
        /// Joint 2's PWM is at ±pwm_max.
        SATURATED_2 = 8, "saturated_2";
    }
}

impl StatusBits {
    /// The current-limit bit of joint `j` (0..3).
    pub const fn limit(j: usize) -> Self {
        Self(Self::LIMIT_0.0 << j)
    }

    /// The saturation bit of joint `j` (0..3).
    pub const fn saturated(j: usize) -> Self {
        Self(Self::SATURATED_0.0 << j)
    }
}

bit_field! {
    /// Faults the board has latched (`Telemetry.faults`, `Fault`). Any latched fault zeroes the
    /// PWM and puts the board in mode `Idle`; `ClearFaults` clears bits whose cause has gone.
    FaultBits(u16) {
        /// Nothing valid heard from the PC for `watchdog_ms` in a driving mode.
        WATCHDOG = 0, "watchdog";
        /// `EStop` received, or the e-stop input asserted.
        ESTOP = 1, "estop";
        /// A joint's filtered current exceeded `overcurrent_q4`.
        OVERCURRENT = 2, "overcurrent";
        /// A 1 kHz tick started before the previous one had finished.
        LOOP_OVERRUN = 3, "loop_overrun";
        /// The UART receiver overran (a byte was lost before it could be read).
        RX_OVERRUN = 4, "rx_overrun";
        /// An encoder made an impossible quadrature step (both channels changed at once).
        ENCODER = 5, "encoder";
        /// A current sensor read 0 or full scale (sensor missing or shorted).
        ADC = 6, "adc";
        /// The board has reset since faults were last cleared (set at boot).
        RESET = 7, "reset";
    }
}

bit_field! {
    /// `Config.flags`.
    ConfigFlags(u8) {
        /// The current limit (paper §3.1) may pause a joint's PID.
        COMPLIANCE = 0, "compliance";
        /// Eq. 11 as printed (`control.pid_form = "as_printed"`): the PWM is incremented by
        /// K_p e + K_i Σe + K_d Δe instead of the velocity form's increment.
        AS_PRINTED = 1, "as_printed";
    }
}

bit_field! {
    /// `Setpoint.flags`.
    SetpointFlags(u8) {
        /// The current limit may act on this setpoint (the PC clears it where it must hold the
        /// platform stiffly, as in admittance mode).
        LIMIT = 0, "limit";
    }
}

/// The joints a `SetEncoders` sets: bit j for joint j.
pub const JOINT_MASK: u8 = 0b111;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_bits_follow_joint_zero() {
        assert_eq!(StatusBits::limit(2), StatusBits::LIMIT_2);
        assert_eq!(StatusBits::saturated(1), StatusBits::SATURATED_1);
    }

    #[test]
    fn unknown_bits_are_kept_and_reported() {
        let f = FaultBits(0x8001);
        assert!(f.contains(FaultBits::WATCHDOG));
        assert_eq!(f.unknown(), 0x8000);
        assert_eq!(f.names().collect::<Vec<_>>(), ["watchdog"]);
    }

    #[test]
    fn names_cover_all() {
        let all = FaultBits::NAMES
            .iter()
            .fold(FaultBits::EMPTY, |acc, (b, _)| acc | *b);
        assert_eq!(all, FaultBits::ALL);
    }
}
