//! Once ready: the supervisor's demands reach the board. A joint demand (or PWM, for the loop in the
//! server) arms the board and streams one frame per telemetry; `Off` or `Standby` idles it; faults
//! the board raises are reported once and leave it idle until the supervisor demands power again.

use super::{Arm, HostSession, Phase, acked::AckError, units};
use crate::driver::{Actuation, BoardFault, DriverError, InnerLoop};
use crate::link::report::NO_JOINT;
use crate::link::{ClearFaults, FaultBits, FaultReport, Message, NackReason, Pwm, Telemetry};

/// Faults in the order they are named when several are raised at once.
const FAULT_ORDER: [(FaultBits, BoardFault); 8] = [
    (FaultBits::OVERCURRENT, BoardFault::Overcurrent),
    (FaultBits::ENCODER, BoardFault::Encoder),
    (FaultBits::ADC, BoardFault::Adc),
    (FaultBits::ESTOP, BoardFault::Estop),
    (FaultBits::WATCHDOG, BoardFault::Watchdog),
    (FaultBits::LOOP_OVERRUN, BoardFault::Overrun),
    (FaultBits::RX_OVERRUN, BoardFault::Overrun),
    (FaultBits::RESET, BoardFault::Reset),
];

impl HostSession {
    /// The demand, ready.
    pub(super) fn drive(&mut self, actuation: &Actuation, now_us: u64) -> Result<(), DriverError> {
        let inner = self.options.inner_loop;
        match (actuation, inner) {
            (Actuation::Off | Actuation::Standby, _) => {
                self.disarm();
                Ok(())
            }
            (Actuation::Joints(demand), InnerLoop::Board) => {
                if self.armed(now_us) {
                    let Arm::On { since_us } = self.arm else {
                        return Ok(());
                    };
                    if self.fresh {
                        self.fresh = false;
                        let ramp = units::ramp(now_us.saturating_sub(since_us));
                        let feedforward = self.settings.control.feedforward;
                        let setpoint = self.units.setpoint(demand, feedforward, ramp);
                        self.send(&Message::Setpoint(setpoint), false);
                    }
                }
                Ok(())
            }
            (Actuation::Pwm(command), InnerLoop::Pc) => {
                if self.armed(now_us) && self.fresh {
                    self.fresh = false;
                    self.send(&Message::Pwm(Pwm { pwm: command.pwm }), false);
                }
                Ok(())
            }
            (Actuation::Joints(_), InnerLoop::Pc) => Err(DriverError::Unsupported {
                driver: "serial",
                what: "take a joint demand with --inner-loop pc (the server runs the loop)".into(),
            }),
            (Actuation::Pwm(_), InnerLoop::Board) => Err(DriverError::Unsupported {
                driver: "serial",
                what: "stream PWM with --inner-loop board (impedance needs --inner-loop pc)".into(),
            }),
        }
    }

    /// Whether the board is driving for the supervisor; if it is idle, starts arming it
    /// (`ClearFaults`, then the driving `Config`).
    fn armed(&mut self, _now_us: u64) -> bool {
        match self.arm {
            Arm::On { .. } => true,
            Arm::Arming => false,
            Arm::Off => {
                let config = match self.drive_config() {
                    Ok(c) => c,
                    Err(e) => {
                        self.raise(e);
                        return false;
                    }
                };
                self.acked.clear();
                self.push(Message::ClearFaults(ClearFaults {
                    mask: FaultBits::ALL,
                }));
                self.push(Message::Config(config));
                self.estop_sent = false;
                self.arm = Arm::Arming;
                false
            }
        }
    }

    /// Idles the board (`Config` mode `Idle`) if it was driving or on its way to.
    pub(super) fn disarm(&mut self) {
        if self.arm == Arm::Off || self.phase != Phase::Ready {
            return;
        }
        self.acked.clear();
        self.arm = Arm::Off;
        match self.config(crate::link::Mode::Idle, self.units.current_clamp) {
            Ok(config) => self.push(Message::Config(config)),
            Err(e) => self.raise(e),
        }
    }

    /// New fault bits in a telemetry frame (a `Fault` frame lost on the way still shows here).
    pub(super) fn check_faults(&mut self, t: &Telemetry) {
        let new = FaultBits(t.faults.bits() & !self.known_faults.bits());
        self.known_faults = t.faults;
        if !new.is_empty() {
            self.board_fault(new, None);
        }
    }

    /// A `Fault` frame.
    pub(super) fn on_fault_report(&mut self, report: &FaultReport) {
        let new = FaultBits(report.raised.bits() & !self.known_faults.bits());
        self.known_faults = FaultBits(self.known_faults.bits() | report.raised.bits());
        let joint = (report.joint != NO_JOINT).then_some(usize::from(report.joint));
        if !new.is_empty() {
            self.board_fault(new, joint.filter(|&j| j < 3));
        }
    }

    /// The board raised `bits`: those it raised for the server's own e-stop, or before start-up's
    /// `ClearFaults`, are expected; any other is reported, and the board (idle now) stays so until
    /// the supervisor demands power again.
    fn board_fault(&mut self, bits: FaultBits, joint: Option<usize>) {
        let mut unexpected = bits.bits();
        if self.estop_sent {
            unexpected &= !FaultBits::ESTOP.bits();
        }
        let Some((bit, fault)) = FAULT_ORDER
            .iter()
            .find(|(b, _)| unexpected & b.bits() != 0)
            .copied()
        else {
            return;
        };
        let at = joint.map(|j| format!(" on joint {j}")).unwrap_or_default();
        let what = match fault {
            BoardFault::Watchdog => "its watchdog: it heard nothing valid from the server in time",
            BoardFault::Overcurrent => "overcurrent: a coil's filtered current passed its limit",
            BoardFault::Estop => "its e-stop input",
            BoardFault::Overrun => "an overrun (its 1 kHz tick or its UART receiver)",
            BoardFault::Encoder => "an impossible encoder step",
            BoardFault::Adc => "a current sensor reading 0 or full scale",
            BoardFault::Reset => "a reset: its encoders no longer count from home",
        };
        let names: Vec<&str> = FaultBits(bit.bits()).names().collect();
        self.raise(DriverError::Board {
            fault,
            joint,
            message: format!(
                "the board raised {}{at}: {what}; its coils are off",
                names.join(", ").to_uppercase()
            ),
        });
        self.arm = Arm::Off;
        self.acked.clear();
        match &self.phase {
            Phase::Calibrate { .. } => self.step_failed(
                crate::driver::Startup::Calibrating,
                joint,
                "calibration: the board raised a fault".into(),
            ),
            Phase::Homing(_) => self.step_failed(
                crate::driver::Startup::Homing,
                joint,
                "homing: the board raised a fault".into(),
            ),
            _ => {}
        }
    }

    /// The board refused, or never acknowledged, a command while ready.
    pub(super) fn drive_refused(&mut self, e: AckError) {
        self.arm = Arm::Off;
        if let AckError::Nacked { nack, .. } = e
            && nack.reason == NackReason::Faulted
        {
            // A fault whose cause is still there (or that came back): name it.
            let bits = FaultBits(nack.detail);
            let fault = FAULT_ORDER
                .iter()
                .find(|(b, _)| bits.contains(*b))
                .map_or(BoardFault::Reset, |(_, f)| *f);
            let names: Vec<&str> = bits.names().collect();
            self.raise(DriverError::Board {
                fault,
                joint: None,
                message: format!(
                    "the board will not drive: {} still latched after clearing (its cause is \
                     still there)",
                    names.join(", ").to_uppercase()
                ),
            });
            return;
        }
        self.raise(DriverError::Protocol {
            message: format!("on {}: {e}", self.options.port),
        });
    }
}
