//! The supervisor split: the same supervisor with the joint loop on a board. The "board" here is
//! the simulator with a second [`JointLoops`] beside it that takes the joint demand, as a board's
//! firmware would, and reports what it applied; the tests check what the supervisor asks of such a
//! driver and reports from it, cycle by cycle.

use nalgebra::Vector3;

use super::*;
use crate::control::{JointLoops, JointStatus};
use crate::driver::{
    Actuation, BoardLoop, DriverError, DriverInfo, DriverKind, InnerLoop, LoopSettings, Startup,
};
use crate::sim::SimDriver;

const DT: f64 = 1e-3;

/// The simulator behind a joint loop of its own, reached as the board's would be.
struct BoardLike {
    sim: SimDriver,
    loops: JointLoops,
    startup: Startup,
    last: Measurement,
    /// The report the last `read` returned (a cycle behind the loop, as telemetry is).
    reported: Option<BoardLoop>,
    demands: Vec<Actuation>,
    configured: Vec<LoopSettings>,
    estops: u32,
    /// Refuse any kd above this (as a board's fixed-point field would).
    kd_max: f64,
}

impl BoardLike {
    fn new(robot: &RobotDescription) -> Self {
        Self {
            sim: SimDriver::new(robot),
            loops: JointLoops::new(robot),
            startup: Startup::Ready,
            last: Measurement::default(),
            reported: None,
            demands: Vec::new(),
            configured: Vec::new(),
            estops: 0,
            kd_max: 0.25,
        }
    }
}

impl Driver for BoardLike {
    fn info(&self) -> DriverInfo {
        DriverInfo {
            kind: DriverKind::Serial,
            port: Some("/dev/null".into()),
            baud: Some(1_000_000),
            inner_loop: Some(InnerLoop::Board),
        }
    }

    fn startup(&self) -> Startup {
        self.startup
    }

    fn read(&mut self, period: f64) -> Result<Measurement, DriverError> {
        let mut m = self.sim.read(period)?;
        m.board_loop = self.last.board_loop;
        self.reported = m.board_loop;
        self.last = m;
        Ok(m)
    }

    fn write(&mut self, command: &ActuatorCommand) -> Result<(), DriverError> {
        self.sim.write(command)
    }

    fn actuate(&mut self, actuation: &Actuation) -> Result<(), DriverError> {
        self.demands.push(*actuation);
        let pwm = match actuation {
            Actuation::Joints(targets) => self.loops.update(&self.last, targets, DT),
            Actuation::Pwm(c) => *c,
            Actuation::Off | Actuation::Standby => {
                self.loops.reset();
                ActuatorCommand::OFF
            }
        };
        let status = self.loops.status(&pwm);
        self.last.board_loop = Some(BoardLoop {
            pwm: pwm.pwm,
            limiting: self.loops.paused(),
            saturated: status.map(|s| s == JointStatus::Saturated),
            board_time_us: 0,
        });
        self.sim.write(&pwm)
    }

    fn configure(&mut self, settings: &LoopSettings) -> Result<(), DriverError> {
        if settings.control.kd.iter().any(|&kd| kd > self.kd_max) {
            return Err(DriverError::Unsupported {
                driver: "serial",
                what: format!("hold kd above {} on its board", self.kd_max),
            });
        }
        self.configured.push(*settings);
        self.loops.set_control(settings.control);
        self.loops.set_compliance(settings.compliance);
        Ok(())
    }

    fn estop(&mut self) -> Result<(), DriverError> {
        self.estops += 1;
        Ok(())
    }
}

fn rig() -> (Supervisor, BoardLike) {
    let robot = RobotDescription::vca_delta();
    (
        Supervisor::new(&robot).expect("supervisor"),
        BoardLike::new(&robot),
    )
}

fn run(sup: &mut Supervisor, driver: &mut BoardLike, seconds: f64) -> Snapshot {
    let mut state = sup.cycle(driver, DT);
    for _ in 1..(seconds / DT).round() as usize {
        state = sup.cycle(driver, DT);
    }
    state
}

#[test]
fn the_board_gets_joint_demands_and_a_jog_settles() {
    let (mut sup, mut board) = rig();
    run(&mut sup, &mut board, 1.5);
    assert!(
        board
            .demands
            .iter()
            .all(|d| matches!(d, Actuation::Joints(_))),
        "only joint demands"
    );
    let outcome = sup
        .apply(Command::Jog(Vector3::new(1e-3, 0.0, 0.0)), &mut board)
        .expect("jog");
    let state = run(&mut sup, &mut board, 2.0);
    let error = (Vector3::from(state.ee) - outcome.target).norm();
    assert!(error < 0.2e-3, "error {:.3} mm", error * 1e3);
    // The PWM in the state is what the board applied.
    let applied = board.reported.expect("board report").pwm;
    assert_eq!(state.joints.map(|j| j.pwm), applied);
    assert!(applied.iter().all(|&p| p != 0), "holding takes current");
    assert_eq!(state.driver.inner_loop, Some(InnerLoop::Board));
}

#[test]
fn the_boards_limit_flags_are_the_states() {
    let (mut sup, mut board) = rig();
    run(&mut sup, &mut board, 1.5);
    board
        .sim
        .plant_mut()
        .set_external_force(Vector3::new(0.0, 0.0, -4.0));
    let state = run(&mut sup, &mut board, 0.5);
    let report = board.reported.expect("board report");
    assert!(
        report.limiting.iter().any(|&l| l),
        "the push makes it limit"
    );
    for i in 0..3 {
        assert_eq!(state.joints[i].paused, report.limiting[i]);
        assert_eq!(
            state.joints[i].status == JointStatus::Limiting,
            report.limiting[i]
        );
    }
}

#[test]
fn until_ready_it_demands_standby_and_refuses_motion() {
    let (mut sup, mut board) = rig();
    board.startup = Startup::Homing;
    let state = run(&mut sup, &mut board, 0.1);
    assert_eq!(state.startup, Startup::Homing);
    assert!(
        board
            .demands
            .iter()
            .all(|d| matches!(d, Actuation::Standby))
    );
    match sup.apply(Command::Jog(Vector3::new(1e-3, 0.0, 0.0)), &mut board) {
        Err(CommandError::StartingUp { step }) => assert_eq!(step, Startup::Homing),
        other => panic!("expected StartingUp, got {other:?}"),
    }
    let message = CommandError::StartingUp {
        step: Startup::Homing,
    }
    .to_string();
    assert!(message.contains("homing"), "{message}");
    // Settings are not motion: they are taken (and reach the board) during start-up.
    sup.apply(
        Command::Gains(GainsRequest {
            kp: Some(0.8),
            ..GainsRequest::default()
        }),
        &mut board,
    )
    .expect("gains during start-up");
    assert_eq!(
        board.configured.last().map(|s| s.control.kp),
        Some([0.8; 3])
    );
    // Eq. 11's reading is a setting like the gains: it reaches the board's configuration and the
    // state reports it.
    let form = crate::robot::PidForm::AsPrinted;
    sup.apply(
        Command::Gains(GainsRequest {
            pid_form: Some(form),
            ..GainsRequest::default()
        }),
        &mut board,
    )
    .expect("pid_form");
    assert_eq!(
        board.configured.last().map(|s| s.control.pid_form),
        Some(form)
    );
    assert_eq!(sup.joint_loops().gains().pid_form, form);
    sup.apply(
        Command::Gains(GainsRequest {
            pid_form: Some(crate::robot::PidForm::Restored),
            ..GainsRequest::default()
        }),
        &mut board,
    )
    .expect("pid_form back");
    board.startup = Startup::Ready;
    board.demands.clear();
    run(&mut sup, &mut board, 0.01);
    assert!(matches!(board.demands.last(), Some(Actuation::Joints(_))));
    sup.apply(Command::Jog(Vector3::new(1e-3, 0.0, 0.0)), &mut board)
        .expect("ready: jogs");
}

#[test]
fn an_estop_reaches_the_board_at_once_and_then_off_is_demanded() {
    let (mut sup, mut board) = rig();
    run(&mut sup, &mut board, 0.5);
    sup.apply(Command::Estop, &mut board).expect("estop");
    assert_eq!(board.estops, 1, "before the next cycle");
    board.demands.clear();
    run(&mut sup, &mut board, 0.05);
    assert!(board.demands.iter().all(|d| matches!(d, Actuation::Off)));
    sup.apply(Command::Reset, &mut board).expect("reset");
    run(&mut sup, &mut board, 0.01);
    assert!(matches!(board.demands.last(), Some(Actuation::Joints(_))));
}

#[test]
fn gains_and_the_limit_reach_the_board_or_are_refused_whole() {
    let (mut sup, mut board) = rig();
    run(&mut sup, &mut board, 0.1);
    sup.apply(
        Command::Compliance(ComplianceRequest {
            enabled: Some(false),
            margin: Some(0.5),
        }),
        &mut board,
    )
    .expect("compliance");
    let sent = board.configured.last().expect("configured");
    assert!(!sent.compliance.enabled);
    assert_eq!(sent.compliance.margin, 0.5);
    let before = sup.joint_loops().gains();
    match sup.apply(
        Command::Gains(GainsRequest {
            kd: Some(0.3),
            ..GainsRequest::default()
        }),
        &mut board,
    ) {
        // The board's per-tick field holds kd up to 0.25 PWM·s/count at 1 kHz; since the shared
        // ranges of `limits.rs` match the board's fields, the range check refuses it first.
        Err(CommandError::Unsupported(why)) => assert!(why.contains("kd"), "{why}"),
        Err(CommandError::OutOfRange { field: "kd", .. }) => {}
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert_eq!(sup.joint_loops().gains(), before, "nothing changed");
}

#[test]
fn impedance_mode_is_refused_with_the_loop_on_the_board() {
    let (mut sup, mut board) = rig();
    run(&mut sup, &mut board, 0.1);
    match sup.apply(
        Command::Mode(ModeRequest {
            mode: Mode::Impedance,
            mass: None,
            damping: None,
            stiffness: None,
        }),
        &mut board,
    ) {
        Err(CommandError::Unsupported(why)) => {
            assert!(why.contains("--inner-loop pc"), "{why}")
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    assert_eq!(sup.mode(), Mode::Position);
}

#[test]
fn a_push_is_refused_naming_the_driver() {
    let (mut sup, mut board) = rig();
    match sup.apply(Command::Push(Vector3::x()), &mut board) {
        Err(CommandError::Unsupported(why)) => {
            assert!(why.contains("the serial driver cannot push"), "{why}")
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    match sup.apply(Command::Fault(crate::driver::SimFault::Stall), &mut board) {
        Err(CommandError::Unsupported(why)) => assert!(why.contains("serial"), "{why}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
}
