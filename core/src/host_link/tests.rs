//! The session against the test board, a millisecond at a time, with a link that delivers each
//! side's bytes at the next millisecond: start-up, what each failure says, the demands, the
//! faults, reconnection.

use super::test_board::TestBoard;
use super::*;
use crate::control::JointTargets;
use crate::driver::{ActuatorCommand, BoardFault};
use crate::link::{FaultBits, LINK_VERSION, Mode};

struct Bench {
    s: HostSession,
    b: TestBoard,
    now: u64,
    demand: Actuation,
    steps: Vec<Startup>,
    errors: Vec<(u64, DriverError)>,
    last: Measurement,
    /// The link carries bytes (false: unplugged, nothing either way).
    connected: bool,
}

fn robot() -> RobotDescription {
    RobotDescription::vca_delta()
}

fn options() -> SessionOptions {
    SessionOptions {
        handshake_timeout_us: 1_000_000,
        ..SessionOptions::new("/dev/ttyTEST")
    }
}

fn joints(theta: f64) -> Actuation {
    Actuation::Joints(JointTargets {
        theta: [theta; 3],
        expected_current: [0.5; 3],
        feedforward_current: [0.5; 3],
        limit: true,
    })
}

impl Bench {
    fn new(options: SessionOptions, board: TestBoard) -> Self {
        let mut s = HostSession::new(&robot(), options);
        s.port_opened(0);
        Self {
            s,
            b: board,
            now: 0,
            demand: Actuation::Standby,
            steps: vec![Startup::Handshake],
            errors: Vec::new(),
            last: Measurement::default(),
            connected: true,
        }
    }

    fn ms(&mut self, n: u64) {
        for _ in 0..n {
            self.now += 1000;
            self.b.tick();
            let out = self.b.take_output();
            if self.connected {
                self.s.receive(&out, self.now);
            }
            self.s.poll(self.now);
            match self.s.measurement() {
                Ok(m) => self.last = m,
                Err(e) => self.errors.push((self.now, e)),
            }
            let demand = self.demand;
            self.s.demand(&demand, self.now).expect("demand");
            while let Some(o) = self.s.next_outgoing() {
                if self.connected {
                    self.b.receive(o.bytes());
                }
            }
            let step = self.s.startup();
            if self.steps.last() != Some(&step) {
                self.steps.push(step);
            }
        }
    }

    /// Runs until `done`, at most `max` ms; the ms it took.
    fn until(&mut self, max: u64, mut done: impl FnMut(&Self) -> bool) -> u64 {
        for k in 0..max {
            if done(self) {
                return k;
            }
            self.ms(1);
        }
        panic!(
            "not done after {max} ms: startup {:?}, errors {:?}",
            self.s.startup(),
            self.errors
        );
    }

    fn ready(options: SessionOptions) -> Self {
        let mut bench = Self::new(options, TestBoard::new(LINK_VERSION));
        bench.until(3000, |b| b.s.startup() == Startup::Ready);
        bench
    }

    fn sent(&self) -> Vec<MessageTypeOf> {
        self.b.received.iter().map(|m| m.message_type()).collect()
    }
}

type MessageTypeOf = crate::link::MessageType;

#[test]
fn start_up_handshakes_calibrates_and_homes_then_is_ready() {
    let mut bench = Bench::new(options(), TestBoard::new(LINK_VERSION));
    let took = bench.until(3000, |b| b.s.startup() == Startup::Ready);
    assert_eq!(
        bench.steps,
        [
            Startup::Handshake,
            Startup::Calibrating,
            Startup::Homing,
            Startup::Ready
        ]
    );
    assert_eq!(bench.s.handshake(), &Handshake::Done);
    assert!(bench.errors.is_empty(), "{:?}", bench.errors);
    // 0.5 s of calibration and at least 0.2 s of homing, on the board's clock.
    assert!((700..2000).contains(&took), "{took} ms");
    let b = &bench.b;
    assert!(
        b.encoders_set && b.counts == [0; 3],
        "homed to the stop's count"
    );
    assert_eq!(b.mode, Mode::Idle, "idle until the supervisor drives");
    assert!(b.faults.is_empty(), "RESET cleared: {:?}", b.faults);
    let config = b.config.expect("configured");
    assert_eq!(
        config.adc_zero_q4,
        [514 * 16, 510 * 16, 512 * 16],
        "calibrated"
    );
    assert_eq!(config.telemetry_divisor, 2, "500 Hz at 1 Mbaud");
    // Homing drove the joints down at the low current with a low overcurrent limit.
    let homing = b
        .received
        .iter()
        .find_map(|m| match m {
            Message::Config(c) if c.mode == Mode::Pwm => Some(*c),
            _ => None,
        })
        .expect("a Pwm config");
    assert!(homing.overcurrent_q4 < config.overcurrent_q4);
    assert!(
        b.received
            .iter()
            .any(|m| matches!(m, Message::Pwm(p) if p.pwm == [-26; 3]))
    );
    let types = bench.sent();
    assert_eq!(types[0], MessageTypeOf::Hello);
    assert_eq!(types[1], MessageTypeOf::Config);
}

#[test]
fn a_joint_demand_arms_the_board_and_streams_a_setpoint_per_telemetry() {
    let mut bench = Bench::ready(options());
    bench.b.received.clear();
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    let types = bench.sent();
    assert_eq!(
        &types[..2],
        [MessageTypeOf::ClearFaults, MessageTypeOf::Config]
    );
    bench.b.received.clear();
    bench.ms(400);
    let setpoints: Vec<_> = bench
        .b
        .received
        .iter()
        .filter_map(|m| match m {
            Message::Setpoint(s) => Some(*s),
            _ => None,
        })
        .collect();
    assert!(
        (195..=205).contains(&setpoints.len()),
        "{} setpoints in 400 ms at 500 Hz",
        setpoints.len()
    );
    let units = Units::new(&robot());
    assert_eq!(setpoints[0].target, [units.count(0.1); 3]);
    // The feedforward ramps in over 200 ms, then stays.
    let ff: Vec<i16> = setpoints.iter().map(|s| s.feedforward_pwm[0]).collect();
    assert!(ff[0] < 5, "{ff:?}");
    assert_eq!(*ff.last().expect("setpoints"), units.feedforward_pwm(0.5));
    assert!(ff.windows(2).all(|w| w[1] >= w[0]), "monotonic");
    // The measurement carries the board's loop.
    let board = bench.last.board_loop.expect("board loop report");
    assert_eq!(board.pwm, bench.b.pwm);
    assert_eq!(bench.s.metrics().telemetry_hz.round(), 500.0);
    // Off idles it.
    bench.demand = Actuation::Off;
    bench.until(200, |b| b.b.mode == Mode::Idle);
}

#[test]
fn the_estop_goes_first_and_rearming_clears_it() {
    let mut bench = Bench::ready(options());
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    bench.ms(20);
    bench.s.estop(bench.now);
    let first = bench.s.next_outgoing().expect("the e-stop");
    assert!(first.urgent);
    bench.b.receive(first.bytes());
    assert_eq!(bench.b.mode, Mode::Idle, "at once");
    assert!(bench.b.faults.contains(FaultBits::ESTOP));
    bench.demand = Actuation::Off;
    bench.ms(50);
    assert!(
        bench.errors.is_empty(),
        "our own e-stop is no fault: {:?}",
        bench.errors
    );
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    assert!(bench.b.faults.is_empty());
}

#[test]
fn a_silent_port_fails_the_handshake_naming_the_port_after_the_timeout() {
    let mut board = TestBoard::new(LINK_VERSION);
    board.silent = true;
    let mut bench = Bench::new(options(), board);
    let took = bench.until(2000, |b| b.s.handshake() != &Handshake::Pending);
    assert_eq!(took, 1000, "the handshake timeout, to the millisecond");
    let Handshake::Failed(e) = bench.s.handshake() else {
        panic!("{:?}", bench.s.handshake())
    };
    let text = e.to_string();
    assert!(text.contains("/dev/ttyTEST"), "{text}");
    assert!(text.contains("within 1000 ms"), "{text}");
    assert!(text.contains("heard nothing (0 bytes)"), "{text}");
    let hellos = bench
        .sent()
        .iter()
        .filter(|t| **t == MessageTypeOf::Hello)
        .count();
    assert_eq!(hellos, 10, "every 100 ms");
}

#[test]
fn garbage_is_quoted() {
    let mut bench = Bench::new(options(), TestBoard::new(LINK_VERSION));
    bench.b.silent = true;
    for _ in 0..100 {
        bench
            .s
            .receive(b"\x7fELF garbage at the wrong baud\x00", bench.now);
        bench.ms(10);
    }
    let Handshake::Failed(e) = bench.s.handshake() else {
        panic!("{:?}", bench.s.handshake())
    };
    let text = e.to_string();
    assert!(text.contains("no valid frame"), "{text}");
    assert!(text.contains("7f 45 4c 46"), "{text}");
}

#[test]
fn a_board_of_another_version_is_refused_at_once_naming_both() {
    let mut bench = Bench::new(options(), TestBoard::new(2));
    let took = bench.until(1000, |b| b.s.handshake() != &Handshake::Pending);
    assert!(took < 10, "at the first answer, {took} ms");
    match bench.s.handshake() {
        Handshake::Failed(
            e @ DriverError::VersionMismatch {
                board: 2, host: 1, ..
            },
        ) => {
            let text = e.to_string();
            assert!(
                text.contains("version 2") && text.contains("speaks 1"),
                "{text}"
            );
            assert!(text.contains("/dev/ttyTEST"), "{text}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_sensor_far_off_its_zero_fails_calibration_naming_the_joint_and_retries_after_reset() {
    let mut board = TestBoard::new(LINK_VERSION);
    board.adc[1] = 530;
    let mut bench = Bench::new(options(), board);
    bench.until(2000, |b| !b.errors.is_empty());
    let (_, e) = &bench.errors[0];
    match e {
        DriverError::Startup {
            step: Startup::Calibrating,
            joint: Some(1),
            message,
        } => {
            assert!(message.contains("joint 1"), "{message}");
            assert!(message.contains("±40 mV"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(bench.s.startup(), Startup::Calibrating);
    // The supervisor latched the fault (Off), the sensor was fixed, it was reset (Standby).
    bench.demand = Actuation::Off;
    bench.ms(10);
    bench.b.adc[1] = 516;
    bench.demand = Actuation::Standby;
    bench.until(3000, |b| b.s.startup() == Startup::Ready);
    assert_eq!(bench.errors.len(), 1);
}

#[test]
fn homing_waits_for_power() {
    let mut bench = Bench::new(options(), TestBoard::new(LINK_VERSION));
    bench.demand = Actuation::Off;
    bench.until(2000, |b| b.s.startup() == Startup::Homing);
    bench.ms(1000);
    assert_eq!(
        bench.s.startup(),
        Startup::Homing,
        "no current without power"
    );
    assert!(
        !bench
            .b
            .received
            .iter()
            .any(|m| matches!(m, Message::Pwm(_)))
    );
    bench.demand = Actuation::Standby;
    bench.until(2000, |b| b.s.startup() == Startup::Ready);
}

#[test]
fn silence_is_a_link_timeout_then_it_reconnects_and_holds_the_coils_off() {
    let mut bench = Bench::ready(options());
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    bench.ms(20);
    let silent_at = bench.now;
    bench.b.silent = true;
    bench.until(200, |b| !b.errors.is_empty());
    let (at, e) = bench.errors[0].clone();
    // The last telemetry came at most 2 ms before; the timeout is 50 ms.
    let detected = at - silent_at;
    assert!((50_000..=54_000).contains(&detected), "{detected} µs");
    assert!(matches!(e, DriverError::LinkTimeout { .. }), "{e:?}");
    assert!(e.to_string().contains("/dev/ttyTEST"), "{e}");
    assert_eq!(bench.s.startup(), Startup::Handshake);
    // Down for as long as it is.
    let before = bench.errors.len();
    bench.demand = Actuation::Off;
    bench.ms(100);
    assert_eq!(bench.errors.len(), before + 100);
    // The board's own watchdog has stopped it meanwhile.
    assert!(bench.b.faults.contains(FaultBits::WATCHDOG));
    bench.b.silent = false;
    bench.until(1000, |b| b.s.startup() == Startup::Ready);
    assert_eq!(bench.s.metrics().reconnects, 1);
    assert!(bench.s.measurement().is_ok());
    // It kept its encoders: no second homing; its coils stay off while the supervisor says Off.
    bench.ms(200);
    assert_eq!(bench.b.mode, Mode::Idle);
    assert!(bench.b.faults.is_empty(), "the watchdog cleared");
    assert_eq!(
        bench
            .steps
            .iter()
            .filter(|s| **s == Startup::Homing)
            .count(),
        1
    );
    // The supervisor's Reset: it drives again.
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
}

#[test]
fn a_board_that_reset_is_calibrated_and_homed_again() {
    let mut bench = Bench::ready(options());
    bench.b.counts = [40; 3];
    bench.b.reset();
    bench.demand = Actuation::Off;
    bench.until(500, |b| !b.errors.is_empty());
    bench.until(2000, |b| b.s.startup() == Startup::Homing);
    assert!(!bench.b.encoders_set);
    bench.demand = Actuation::Standby;
    bench.until(2000, |b| b.s.startup() == Startup::Ready);
    assert_eq!(bench.b.counts, [0; 3], "homed again");
}

#[test]
fn an_unplugged_port_is_a_lost_link_and_a_new_one_reconnects() {
    let mut bench = Bench::ready(options());
    bench.connected = false;
    bench.s.port_lost(bench.now, "Broken pipe");
    bench.ms(1);
    match &bench.errors[0].1 {
        DriverError::LinkLost { port, reason } => {
            assert_eq!(
                (port.as_str(), reason.as_str()),
                ("/dev/ttyTEST", "Broken pipe")
            )
        }
        other => panic!("{other:?}"),
    }
    bench.ms(300);
    assert!(bench.errors.len() > 300, "down while unplugged");
    bench.connected = true;
    bench.s.port_opened(bench.now);
    bench.until(1000, |b| b.s.startup() == Startup::Ready);
    assert_eq!(bench.s.metrics().reconnects, 1);
}

#[test]
fn a_board_fault_is_reported_once_with_its_joint() {
    let mut bench = Bench::ready(options());
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    bench.b.raise(FaultBits::OVERCURRENT, Some(1));
    bench.ms(20);
    assert_eq!(bench.errors.len(), 1, "{:?}", bench.errors);
    match &bench.errors[0].1 {
        DriverError::Board {
            fault: BoardFault::Overcurrent,
            joint: Some(1),
            message,
        } => assert!(message.contains("OVERCURRENT on joint 1"), "{message}"),
        other => panic!("{other:?}"),
    }
    let f = crate::supervisor::Fault::from(&bench.errors[0].1);
    assert_eq!((f.kind.name(), f.joint), ("board_overcurrent", Some(1)));
}

#[test]
fn corrupt_frames_are_counted_and_a_flood_is_a_fault() {
    let mut bench = Bench::ready(options());
    bench.b.corrupt_every = Some(20);
    bench.ms(2000);
    assert!(
        bench.errors.is_empty(),
        "5% is survived: {:?}",
        bench.errors
    );
    let m = bench.s.metrics();
    assert!((45..=55).contains(&m.crc_errors), "{m:?}");
    assert!(!bench.s.quality().degraded || m.telemetry_hz < 450.0);
    bench.b.corrupt_every = Some(2);
    bench.until(300, |b| !b.errors.is_empty());
    assert!(
        matches!(bench.errors[0].1, DriverError::CorruptFlood { .. }),
        "{:?}",
        bench.errors
    );
    assert!(bench.s.quality().degraded);
}

#[test]
fn gains_reach_a_driving_board_and_what_it_cannot_hold_is_refused() {
    let mut bench = Bench::ready(options());
    bench.demand = joints(0.1);
    bench.until(500, |b| b.b.mode == Mode::JointPid);
    let mut settings = LoopSettings {
        control: robot().control,
        compliance: crate::control::Compliance {
            enabled: false,
            margin: 0.5,
        },
    };
    settings.control.kp = [1.0; 3];
    bench.s.configure(&settings).expect("representable");
    bench.ms(10);
    let c = bench.b.config.expect("config");
    assert_eq!(
        (c.kp_q8, c.flags.bits(), c.mode),
        ([256; 3], 0, Mode::JointPid)
    );
    settings.control.kd = [1.0; 3];
    let e = bench
        .s
        .configure(&settings)
        .expect_err("kd 1 is beyond the board");
    assert!(e.to_string().contains("kd"), "{e}");
}

#[test]
fn the_loop_in_the_server_measures_the_round_trip_and_streams_pwm() {
    let pc = SessionOptions {
        inner_loop: InnerLoop::Pc,
        loop_period_us: 5000,
        ..options()
    };
    let mut bench = Bench::new(pc.clone(), TestBoard::new(LINK_VERSION));
    bench.until(3000, |b| b.s.startup() == Startup::Ready);
    let rtt = bench.s.metrics().rtt_us;
    assert_eq!(rtt.samples, 50);
    // The link of this bench delivers at the next millisecond each way.
    assert!((1000.0..=3000.0).contains(&rtt.p99), "{rtt:?}");
    assert_eq!(bench.s.metrics().telemetry_expected_hz, 1000.0);
    bench.demand = Actuation::Pwm(ActuatorCommand { pwm: [30, 0, -30] });
    bench.until(500, |b| b.b.mode == Mode::Pwm);
    bench.ms(5);
    assert_eq!(bench.b.pwm, [30, 0, -30]);
    // A loop faster than the round trip refuses the mode, giving the figure.
    let fast = SessionOptions {
        loop_period_us: 500,
        ..pc
    };
    let mut bench = Bench::new(fast, TestBoard::new(LINK_VERSION));
    bench.until(3000, |b| b.s.handshake() != &Handshake::Pending);
    let Handshake::Failed(e) = bench.s.handshake() else {
        panic!("{:?}", bench.s.handshake())
    };
    let text = e.to_string();
    assert!(text.contains("p99") && text.contains("500 µs"), "{text}");
    assert!(text.contains("--inner-loop board"), "{text}");
}

mod watchdog;
