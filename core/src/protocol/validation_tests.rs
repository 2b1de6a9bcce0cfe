//! The one validation path, against a table of bad values for every numeric field of every client
//! message: each is refused naming its field, through the wire's check, the conversion into a domain
//! command and the supervisor alike, and the supervisor's state is unchanged afterwards.

use nalgebra::Vector3;

use super::*;
use crate::robot::RobotDescription;
use crate::sim::SimDriver;
use crate::supervisor::{Command, CommandError, Supervisor};

/// One numeric field of one message.
struct Case {
    /// The field's wire name.
    field: &'static str,
    /// The message with `value` in that field (and valid numbers elsewhere).
    message: fn(f64) -> ClientMessage,
    /// A value the field accepts.
    good: f64,
    /// Finite values just outside the field's range.
    out_of_range: &'static [f64],
}

const fn case(
    field: &'static str,
    message: fn(f64) -> ClientMessage,
    good: f64,
    out_of_range: &'static [f64],
) -> Case {
    Case {
        field,
        message,
        good,
        out_of_range,
    }
}

fn jog([dx, dy, dz]: [f64; 3]) -> ClientMessage {
    ClientMessage::Jog(Jog { dx, dy, dz })
}

fn target([x, y, z]: [f64; 3]) -> ClientMessage {
    ClientMessage::Target(Target { x, y, z })
}

fn push([fx, fy, fz]: [f64; 3]) -> ClientMessage {
    ClientMessage::Push(Push { fx, fy, fz })
}

fn jog_velocity([vx, vy, vz]: [f64; 3]) -> ClientMessage {
    ClientMessage::JogVelocity(JogVelocity { vx, vy, vz })
}

/// `mode` with mass, damping and stiffness.
fn mode(mode: Mode, [mass, damping, stiffness]: [Option<f64>; 3]) -> ClientMessage {
    ClientMessage::Mode(ModeRequest {
        mode,
        mass,
        damping,
        stiffness,
    })
}

/// Gains kp, ki, kd for every joint.
fn gains([kp, ki, kd]: [Option<f64>; 3]) -> ClientMessage {
    ClientMessage::Gains(GainsRequest {
        kp,
        ki,
        kd,
        ..GainsRequest::default()
    })
}

/// The wall on, with z, stiffness, damping and inertia.
fn wall([z, stiffness, damping, inertia]: [Option<f64>; 4]) -> ClientMessage {
    ClientMessage::Wall(WallRequest {
        enabled: true,
        z,
        stiffness,
        damping,
        inertia,
    })
}

fn circle(
    center: Option<[f64; 3]>,
    radius: f64,
    period: f64,
    revolutions: Option<f64>,
) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Circle {
        center,
        radius,
        period,
        revolutions,
    })
}

fn line(to: [f64; 3], speed: Option<f64>) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Line { to, speed })
}

fn waypoints(points: Vec<[f64; 3]>, speed: Option<f64>) -> ClientMessage {
    ClientMessage::Trajectory(TrajectoryRequest::Waypoints { points, speed })
}

fn replay(control: ReplayControl) -> ClientMessage {
    ClientMessage::Replay(control)
}

const HOME: [f64; 3] = [0.0, 0.0, 0.16];

/// Every numeric field of every message, with its bad values.
#[rustfmt::skip]
fn cases() -> Vec<Case> {
    use Mode::{Admittance, Impedance};
    vec![
        case("dx", |v| jog([v, 0.0, 0.0]), 1e-3, &[1.01, -1.5]),
        case("dy", |v| jog([0.0, v, 0.0]), 1e-3, &[1.01, -1.5]),
        case("dz", |v| jog([0.0, 0.0, v]), 1e-3, &[1.01, -1.5]),
        case("x", |v| target([v, 0.0, 0.16]), 0.0, &[1.5, -1.01]),
        case("y", |v| target([0.0, v, 0.16]), 0.0, &[1.5, -1.01]),
        case("z", |v| target([0.0, 0.0, v]), 0.16, &[1.5, -1.01]),
        case("fx", |v| push([v, 0.0, 0.0]), 1.0, &[50.5, -60.0]),
        case("fy", |v| push([0.0, v, 0.0]), 1.0, &[50.5, -60.0]),
        case("fz", |v| push([0.0, 0.0, v]), 1.0, &[50.5, -60.0]),
        case("mass", |v| mode(Admittance, [Some(v), None, None]), 0.5, &[0.01, 25.0, -1.0]),
        case("damping", |v| mode(Admittance, [None, Some(v), None]), 200.0, &[1.0, 6000.0]),
        case("damping", |v| mode(Impedance, [None, Some(v), None]), 1.0, &[-1.0, 150.0]),
        case("stiffness", |v| mode(Impedance, [None, None, Some(v)]), 0.0, &[-1.0, 60_000.0]),
        case(
            "margin",
            |v| ClientMessage::Compliance(ComplianceRequest { enabled: None, margin: Some(v) }),
            0.3,
            &[0.01, 4.0],
        ),
        case("kp", |v| gains([Some(v), None, None]), 0.7, &[-0.1, 101.0]),
        case("ki", |v| gains([None, Some(v), None]), 15.0, &[-1.0, 1000.0]),
        case("kd", |v| gains([None, None, Some(v)]), 0.005, &[-0.1, 0.3]),
        case("z", |v| wall([Some(v), None, None, None]), 0.158, &[1.5, -1.01]),
        case("stiffness", |v| wall([None, Some(v), None, None]), 1000.0, &[-1.0, 60_000.0]),
        case("damping", |v| wall([None, None, Some(v), None]), 0.0, &[-1.0, 101.0]),
        case("inertia", |v| wall([None, None, None, Some(v)]), 0.0, &[-0.1, 3.0]),
        case("center", |v| circle(Some([v, 0.0, 0.16]), 0.004, 4.0, None), 0.0, &[1.5, -1.01]),
        case("center", |v| circle(Some([0.0, 0.0, v]), 0.004, 4.0, None), 0.16, &[1.5, -1.01]),
        case("radius", |v| circle(None, v, 4.0, None), 0.004, &[0.0, 0.03, -0.004]),
        case("period", |v| circle(None, 0.004, v, None), 4.0, &[0.1, 200.0]),
        case("revolutions", |v| circle(None, 0.004, 4.0, Some(v)), 1.0, &[0.0, 20_000.0]),
        case("to", |v| line([0.0, v, 0.16], None), 0.0, &[1.5, -1.01]),
        case("speed", |v| line(HOME, Some(v)), 0.01, &[0.0, 2.0, -0.01]),
        case("points", |v| waypoints(vec![HOME, [v, 0.0, 0.16]], None), 0.0, &[1.5, -1.01]),
        case("speed", |v| waypoints(vec![HOME], Some(v)), 0.01, &[0.0, 2.0]),
        case(
            "speed",
            |v| ClientMessage::Trajectory(TrajectoryRequest::Home { speed: Some(v) }),
            0.01,
            &[0.0, 2.0],
        ),
        case("vx", |v| jog_velocity([v, 0.0, 0.0]), 0.01, &[1.5, -2.0]),
        case("vy", |v| jog_velocity([0.0, v, 0.0]), 0.01, &[1.5, -2.0]),
        case("vz", |v| jog_velocity([0.0, 0.0, v]), 0.01, &[1.5, -2.0]),
        case("speed", |v| replay(ReplayControl::Play { speed: Some(v) }), 1.0, &[0.01, 21.0]),
        case("position", |v| replay(ReplayControl::Seek { position: v }), 1.0, &[-1.0, 2e9]),
        case("amps_per_s", drift, 5.0, &[101.0, -200.0]),
    ]
}

fn drift(amps_per_s: f64) -> ClientMessage {
    ClientMessage::InjectFault(InjectedFault::CurrentSensorDrift {
        joint: 0,
        amps_per_s,
    })
}

use crate::injection::InjectedFault;

fn inject(fault: InjectedFault) -> ClientMessage {
    ClientMessage::InjectFault(fault)
}

/// Integer fields, which cannot hold NaN or 1e308 (the JSON parser refuses those) but can be out of
/// range.
fn integer_cases() -> Vec<(&'static str, ClientMessage)> {
    let gains = |joint, dead_band| {
        ClientMessage::Gains(GainsRequest {
            joint,
            dead_band,
            ..GainsRequest::default()
        })
    };
    vec![
        ("joint", gains(Some(3), None)),
        ("joint", gains(Some(usize::MAX), None)),
        ("dead_band", gains(None, Some(51))),
        ("dead_band", gains(None, Some(u32::MAX))),
        ("points", waypoints(Vec::new(), None)),
        ("points", waypoints(vec![HOME; 1001], None)),
        ("joint", inject(InjectedFault::CoilOpen { joint: 3 })),
        (
            "joint",
            inject(InjectedFault::EncoderStuck { joint: usize::MAX }),
        ),
        (
            "counts",
            inject(InjectedFault::EncoderJump {
                joint: 0,
                counts: 9000,
            }),
        ),
        (
            "joint",
            ClientMessage::ClearFaults(crate::injection::FaultFilter {
                kind: None,
                joint: Some(3),
            }),
        ),
    ]
}

/// Messages without numbers.
fn numberless() -> Vec<ClientMessage> {
    vec![
        ClientMessage::Home,
        ClientMessage::Estop,
        ClientMessage::Reset,
        ClientMessage::Claim(Claim::default()),
        ClientMessage::Release,
        ClientMessage::Traces(TracesRequest { enabled: true }),
        ClientMessage::SimFault(SimFaultRequest {
            kind: SimFault::Stall,
        }),
        ClientMessage::Trajectory(TrajectoryRequest::Stop),
        ClientMessage::Replay(ReplayControl::Pause),
    ]
}

fn field_named(e: &CommandError) -> Option<&'static str> {
    match e {
        CommandError::NonFinite { field } | CommandError::OutOfRange { field, .. } => Some(field),
        _ => None,
    }
}

fn supervisor() -> (Supervisor, SimDriver) {
    let robot = RobotDescription::vca_delta();
    let mut sup = Supervisor::new(&robot).expect("supervisor");
    let mut sim = SimDriver::new(&robot);
    for _ in 0..200 {
        sup.cycle(&mut sim, 1e-3);
    }
    (sup, sim)
}

/// Refused by every way in, naming `field`, changing nothing.
fn assert_refused(
    message: &ClientMessage,
    field: &str,
    non_finite: bool,
    sup: &mut Supervisor,
    sim: &mut SimDriver,
) {
    let what = format!("{message:?}");
    let e = message.check_numbers().expect_err(&what);
    assert_eq!(field_named(&e), Some(field), "{what}: {e}");
    assert_eq!(
        matches!(e, CommandError::NonFinite { .. }),
        non_finite,
        "{what}: {e}"
    );
    let text = e.to_string();
    assert!(
        text.starts_with(field),
        "the message names the field: {text}"
    );
    if !non_finite {
        assert!(text.contains("allowed range ["), "and the range: {text}");
    }
    let Some(command) = message.to_command() else {
        return;
    };
    assert_eq!(
        Command::try_from(message).as_ref().err(),
        Some(&e),
        "{what}"
    );
    let before = sup.snapshot();
    let target = sup.target();
    assert_eq!(sup.apply(command, sim).err(), Some(e), "{what}");
    assert_eq!(sup.snapshot(), before, "{what}: the state changed");
    assert_eq!(sup.target(), target);
}

#[test]
fn every_bad_number_of_every_message_is_refused_by_name() {
    let (mut sup, mut sim) = supervisor();
    let mut refused = 0;
    for c in cases() {
        let good = (c.message)(c.good);
        good.check_numbers()
            .unwrap_or_else(|e| panic!("{good:?} should pass: {e}"));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_refused(&(c.message)(bad), c.field, true, &mut sup, &mut sim);
            refused += 1;
        }
        for &bad in [1e308, -1e308].iter().chain(c.out_of_range) {
            assert_refused(&(c.message)(bad), c.field, false, &mut sup, &mut sim);
            refused += 1;
        }
    }
    for (field, message) in integer_cases() {
        assert_refused(&message, field, false, &mut sup, &mut sim);
        refused += 1;
    }
    assert!(refused > 250, "{refused} refusals");
}

#[test]
fn the_table_covers_every_numeric_field_of_every_message() {
    let mut kinds = std::collections::BTreeSet::new();
    for c in cases() {
        let message = (c.message)(c.good);
        let names: Vec<_> = message.numeric_fields().iter().map(|f| f.name).collect();
        assert!(names.contains(&c.field), "{message:?} lists {names:?}");
        // Every field the message lists (beyond the counted points) has a row in the table.
        for name in names {
            assert!(
                name == "points"
                    || integer_cases()
                        .iter()
                        .any(|(field, m)| *field == name && m.kind() == message.kind())
                    || cases().iter().any(|other| other.field == name
                        && (other.message)(other.good).kind() == message.kind()),
                "{name} of {:?} has no row",
                message.kind()
            );
        }
        kinds.insert(message.kind().name());
    }
    for (_, message) in integer_cases() {
        kinds.insert(message.kind().name());
    }
    for message in numberless() {
        let fields = message.numeric_fields();
        assert!(
            fields.is_empty() || message.kind() == CommandKind::Replay,
            "{message:?}"
        );
        message.check_numbers().expect("no numbers to refuse");
        kinds.insert(message.kind().name());
    }
    let all: std::collections::BTreeSet<_> = CommandKind::ALL.iter().map(|k| k.name()).collect();
    assert_eq!(kinds, all, "every kind of message is in the table");
}

#[test]
fn a_push_beyond_the_largest_force_is_refused_as_a_whole() {
    let m = ClientMessage::Push(Push {
        fx: 40.0,
        fy: 40.0,
        fz: 0.0,
    });
    assert!(matches!(
        m.check_numbers(),
        Err(CommandError::ForceTooLarge { .. })
    ));
}

#[test]
fn a_huge_jog_is_refused_and_a_large_one_goes_to_the_edge() {
    let (mut sup, mut sim) = supervisor();
    let before = sup.target();
    let huge = ClientMessage::Jog(Jog {
        dx: 1e308,
        ..Jog::default()
    });
    match Command::try_from(&huge) {
        Err(e @ CommandError::OutOfRange { field: "dx", .. }) => {
            assert_eq!(
                e.to_string(),
                "dx = 1e308 m is outside the allowed range [-1, 1] m"
            );
        }
        other => panic!("expected dx out of range, got {other:?}"),
    }
    let large = Command::try_from(&ClientMessage::Jog(Jog {
        dx: 0.5,
        ..Jog::default()
    }))
    .expect("half a metre is a number a person may type");
    let outcome = sup.apply(large, &mut sim).expect("carried out to the edge");
    assert!(outcome.clamped);
    assert!(outcome.target.x > before.x + 5e-3, "{:?}", outcome.target);
    assert!(
        (outcome.target.yz() - before.yz()).norm() < 1e-9,
        "along +X only"
    );
    let k = sup.kinematics();
    assert!(k.is_reachable(&outcome.target));
    assert!(
        !k.is_reachable(&(outcome.target + Vector3::x() * 1e-6)),
        "on the edge: a micrometre further is outside"
    );
}
