//! The demo's simulated robot behaves as `delta-server`'s: it rises home, jogs, yields to a push,
//! stops on the e-stop, runs trajectories, and answers as the server does.

use delta_core::protocol::{
    ClientMessage, CommandKind, Jog, JointStatus, Push, ServerMessage, State, TracesRequest,
    TrajectoryKind, TrajectoryRequest,
};

use super::*;

/// Polls `sim` every 16 ms of app time for `seconds`, from `*now`; returns what came out.
fn run(sim: &mut LocalSim, now: &mut f64, seconds: f64) -> Vec<ServerMessage> {
    let mut out = Vec::new();
    let end = *now + seconds;
    while *now < end {
        *now += 0.016;
        out.extend(sim.poll(*now));
    }
    out
}

fn messages(incoming: &[ServerMessage]) -> Vec<&ServerMessage> {
    incoming.iter().collect()
}

fn states(incoming: &[ServerMessage]) -> Vec<&State> {
    messages(incoming)
        .into_iter()
        .filter_map(|m| match m {
            ServerMessage::State(s) => Some(s),
            _ => None,
        })
        .collect()
}

/// The only reply to `message`, sent now.
fn reply(sim: &mut LocalSim, now: f64, message: ClientMessage) -> ServerMessage {
    assert!(sim.send(message));
    let out = sim.poll(now);
    let mut replies = messages(&out)
        .into_iter()
        .filter(|m| matches!(m, ServerMessage::Ack(_) | ServerMessage::Error(_)));
    let first = replies.next().cloned().expect("a reply");
    assert!(replies.next().is_none());
    first
}

/// A demo risen home (1.5 s), with the app clock it got there at.
fn settled() -> (LocalSim, f64) {
    let mut sim = LocalSim::vca_delta().expect("demo");
    let mut now = 10.0;
    sim.poll(now);
    run(&mut sim, &mut now, 1.5);
    (sim, now)
}

#[test]
fn the_query_asks_for_the_demo() {
    for yes in ["?demo", "demo", "?demo=1", "?x=y&demo", "?demo=&x"] {
        assert!(query_asks_for_demo(yes), "{yes}");
    }
    for no in [
        "",
        "?",
        "?demos",
        "?x=demo",
        "?demo=0",
        "?demo=false",
        "?token=demo",
    ] {
        assert!(!query_asks_for_demo(no), "{no}");
    }
}

#[test]
fn says_hello_first_then_streams_states() {
    let mut sim = LocalSim::vca_delta().expect("demo");
    assert!(!sim.started());
    let first = sim.poll(3.0);
    assert!(sim.started());
    let ServerMessage::Hello(hello) = &first[0] else {
        panic!("{first:?}")
    };
    assert_eq!(hello.robot.name, "vca-delta");
    assert_eq!(hello.driver, "sim");
    let mut now = 3.0;
    let out = run(&mut sim, &mut now, 1.0);
    let n = states(&out).len();
    assert!((55..=62).contains(&n), "{n} state frames in 1 s");
    let last = states(&out).last().map(|s| s.t).expect("states");
    assert!((last - 1.0).abs() < 0.02, "1 s simulated: {last}");
}

#[test]
fn a_late_frame_catches_up_at_most_the_cap() {
    let (mut sim, now) = settled();
    let t = sim.state().t;
    sim.poll(now + 60.0);
    let ran = sim.state().t - t;
    assert!((ran - MAX_CATCH_UP_S).abs() < 2e-3, "ran {ran} s");
    assert!(sim.skipped_cycles() > 59_000, "{}", sim.skipped_cycles());
    // A clock that goes backwards or is not a number runs nothing.
    let t = sim.state().t;
    sim.poll(now);
    sim.poll(f64::NAN);
    assert_eq!(sim.state().t, t);
}

#[test]
fn a_jog_moves_the_target_and_the_robot_follows() {
    let (mut sim, mut now) = settled();
    let home = sim.state().target;
    let jog = ClientMessage::Jog(Jog {
        dz: 0.002,
        ..Jog::default()
    });
    let ServerMessage::Ack(ack) = reply(&mut sim, now, jog) else {
        panic!("refused")
    };
    assert_eq!(ack.command, CommandKind::Jog);
    assert!((ack.target[2] - home[2] - 0.002).abs() < 1e-12);
    run(&mut sim, &mut now, 1.0);
    let state = sim.state();
    assert!((state.ee[2] - ack.target[2]).abs() < 2e-4, "{:?}", state.ee);
}

#[test]
fn refusals_read_as_the_servers() {
    let (mut sim, now) = settled();
    let target = sim.state().target;
    let bad = ClientMessage::Jog(Jog {
        dx: f64::NAN,
        ..Jog::default()
    });
    let ServerMessage::Error(error) = reply(&mut sim, now, bad) else {
        panic!("taken")
    };
    assert_eq!(error.command, Some(CommandKind::Jog));
    assert!(error.message.contains("dx"), "{}", error.message);
    assert_eq!(sim.state().target, target, "nothing changed");
    let replay = ClientMessage::Replay(protocol::ReplayControl::Pause);
    assert!(matches!(
        reply(&mut sim, now, replay),
        ServerMessage::Error(_)
    ));
}

#[test]
fn a_push_makes_the_joints_limit() {
    let (mut sim, mut now) = settled();
    let push = ClientMessage::Push(Push {
        fx: 15.0,
        ..Push::default()
    });
    assert!(matches!(reply(&mut sim, now, push), ServerMessage::Ack(_)));
    let out = run(&mut sim, &mut now, 1.0);
    assert!(
        states(&out)
            .iter()
            .any(|s| s.joints.iter().any(|j| j.status == JointStatus::Limiting)),
        "no joint limited under a 15 N push"
    );
    assert_eq!(sim.state().force_ext, [15.0, 0.0, 0.0]);
}

#[test]
fn the_estop_zeroes_the_currents() {
    let (mut sim, mut now) = settled();
    assert!(sim.state().joints.iter().any(|j| j.current.abs() > 0.01));
    assert!(matches!(
        reply(&mut sim, now, ClientMessage::Estop),
        ServerMessage::Ack(_)
    ));
    run(&mut sim, &mut now, 0.2);
    let state = sim.state();
    assert!(state.estop);
    for joint in &state.joints {
        assert_eq!(joint.pwm, 0);
        assert!(joint.current.abs() < 0.02, "{} A", joint.current);
    }
    let jog = ClientMessage::Jog(Jog::default());
    assert!(matches!(reply(&mut sim, now, jog), ServerMessage::Error(_)));
}

#[test]
fn a_circle_runs() {
    let (mut sim, mut now) = settled();
    let circle = ClientMessage::Trajectory(TrajectoryRequest::Circle {
        center: None,
        radius: 0.004,
        period: 2.0,
        revolutions: None,
    });
    assert!(matches!(
        reply(&mut sim, now, circle),
        ServerMessage::Ack(_)
    ));
    let home = sim.state().target;
    let out = run(&mut sim, &mut now, 1.0);
    let state = sim.state();
    assert_eq!(state.trajectory.kind, TrajectoryKind::Circle);
    assert!(state.trajectory.elapsed > 0.9);
    let farthest = states(&out)
        .iter()
        .map(|s| (s.setpoint[0] - home[0]).hypot(s.setpoint[1] - home[1]))
        .fold(0.0, f64::max);
    assert!(farthest > 0.003, "the setpoint went {farthest} m round");
}

#[test]
fn claims_and_traces_are_answered() {
    let (mut sim, mut now) = settled();
    let claim = crate::session::claim("  ada ");
    assert!(matches!(reply(&mut sim, now, claim), ServerMessage::Ack(_)));
    let traces = ClientMessage::Traces(TracesRequest { enabled: true });
    assert!(matches!(
        reply(&mut sim, now, traces),
        ServerMessage::Ack(_)
    ));
    let out = run(&mut sim, &mut now, 0.5);
    assert_eq!(states(&out)[0].operator.as_deref(), Some("ada"));
    let samples: usize = messages(&out)
        .iter()
        .map(|m| match m {
            ServerMessage::Trace(batch) => batch.samples.len(),
            _ => 0,
        })
        .sum();
    assert!((480..=520).contains(&samples), "{samples} samples in 0.5 s");
    assert!(matches!(
        reply(&mut sim, now, ClientMessage::Release),
        ServerMessage::Ack(_)
    ));
    run(&mut sim, &mut now, 0.1);
    assert_eq!(sim.state().operator, None);
}
