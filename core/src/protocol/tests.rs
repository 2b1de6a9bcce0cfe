//! The wire's shapes: tags, field names, the flattened state frame, structured faults, kinds.

use super::*;
use crate::driver::{
    BoardFault, DriverError, DriverInfo, DriverKind, InnerLoop, LinkQuality, Startup,
};

#[test]
fn client_messages_are_tagged() {
    let m: ClientMessage = serde_json::from_str(r#"{"type":"jog","dx":0.001}"#).expect("jog");
    assert_eq!(
        m,
        ClientMessage::Jog(Jog {
            dx: 0.001,
            dy: 0.0,
            dz: 0.0
        })
    );
    let m: ClientMessage = serde_json::from_str(r#"{"type":"home"}"#).expect("home");
    assert_eq!(m, ClientMessage::Home);
    assert_eq!(
        serde_json::to_string(&ClientMessage::Target(Target {
            x: 0.0,
            y: 0.0,
            z: 0.1
        }))
        .expect("ser"),
        r#"{"type":"target","x":0.0,"y":0.0,"z":0.1}"#
    );
    let m: ClientMessage =
        serde_json::from_str(r#"{"type":"sim_fault","kind":"stall"}"#).expect("sim fault");
    assert_eq!(
        m,
        ClientMessage::SimFault(SimFaultRequest {
            kind: SimFault::Stall
        })
    );
}

#[test]
fn nested_trajectory_messages() {
    let m: ClientMessage =
        serde_json::from_str(r#"{"type":"trajectory","kind":"circle","radius":0.004,"period":4}"#)
            .expect("circle");
    assert_eq!(
        m,
        ClientMessage::Trajectory(TrajectoryRequest::Circle {
            center: None,
            radius: 0.004,
            period: 4.0,
            revolutions: None
        })
    );
    let m: ClientMessage =
        serde_json::from_str(r#"{"type":"trajectory","kind":"stop"}"#).expect("stop");
    assert_eq!(m, ClientMessage::Trajectory(TrajectoryRequest::Stop));
    assert!(
        serde_json::from_str::<ClientMessage>(
            r#"{"type":"trajectory","kind":"circle","radius":1,"period":1,"spin":2}"#
        )
        .is_err()
    );
    let m: ClientMessage =
        serde_json::from_str(r#"{"type":"mode","mode":"impedance"}"#).expect("mode");
    assert!(matches!(
        m,
        ClientMessage::Mode(ModeRequest {
            mode: Mode::Impedance,
            ..
        })
    ));
}

#[test]
fn mistakes_are_refused() {
    for bad in [
        r#"{"type":"jog","dX":0.001}"#,
        r#"{"type":"jog","dx":"1"}"#,
        r#"{"type":"target","x":0.0,"y":0.0}"#,
        r#"{"type":"fly"}"#,
        r#"{"dx":0.001}"#,
        r#"{"type":"sim_fault","kind":"melt"}"#,
    ] {
        assert!(
            serde_json::from_str::<ClientMessage>(bad).is_err(),
            "{bad} accepted"
        );
    }
}

#[test]
fn command_kinds_are_the_type_strings() {
    for kind in CommandKind::ALL {
        assert_eq!(
            serde_json::to_value(kind).expect("kind"),
            serde_json::json!(kind.name())
        );
    }
    let messages = [
        ClientMessage::Jog(Jog::default()),
        ClientMessage::JogVelocity(JogVelocity::default()),
        ClientMessage::Release,
        ClientMessage::SimFault(SimFaultRequest {
            kind: SimFault::Recover,
        }),
    ];
    for m in messages {
        let v = serde_json::to_value(&m).expect("message");
        assert_eq!(v["type"], m.kind().name());
    }
    let ack = Ack {
        command: CommandKind::JogVelocity,
        target: [0.0, 0.0, 0.16],
        clamped: false,
    };
    let v = serde_json::to_value(&ack).expect("ack");
    assert_eq!(v["command"], "jog_velocity");
    let back: ErrorFrame =
        serde_json::from_str(r#"{"message":"no","command":"wall"}"#).expect("error frame");
    assert_eq!(back.command, Some(CommandKind::Wall));
}

fn state() -> State {
    let joint = JointState {
        theta: 0.1,
        theta_target: 0.1,
        current: 1.0,
        current_limit: 6.0,
        status: JointStatus::Tracking,
        current_expected: 1.0,
        pwm: 100,
        pwm_applied: None,
        encoder_counts: 127,
        spring_force: 1.5,
        paused: false,
    };
    State {
        snapshot: Snapshot {
            seq: 7,
            t: 0.007,
            mode: Mode::Position,
            board_time_us: None,
            ee: [0.0, 0.0, 0.16],
            target: [0.0, 0.0, 0.16],
            estop: false,
            fault: None,
            driver: DriverInfo::sim(),
            startup: Startup::Ready,
            link: None,
            force_ext: [0.0; 3],
            setpoint: [0.0, 0.0, 0.16],
            force_sensor: None,
            compliance: Compliance {
                enabled: true,
                margin: 0.3,
            },
            wall: Wall::disabled(0.15),
            trajectory: TrajectoryState::default(),
            gains: Gains::default(),
            joints: [joint; 3],
        },
        t_ns: 1_700_000_000_000_000_000,
        operator: None,
        replay: None,
    }
}

#[test]
fn state_frames_carry_the_type_and_all_fields_flat() {
    let state = state();
    let v: serde_json::Value =
        serde_json::to_value(ServerMessage::State(state.clone())).expect("to value");
    assert_eq!(v["type"], "state");
    assert_eq!(v["seq"], 7);
    assert_eq!(v["t_ns"], 1_700_000_000_000_000_000u64);
    assert_eq!(v["joints"][2]["status"], "tracking");
    assert_eq!(v["trajectory"]["kind"], "none");
    for key in [
        "seq",
        "t",
        "t_ns",
        "mode",
        "ee",
        "target",
        "estop",
        "fault",
        "driver",
        "startup",
        "force_ext",
        "setpoint",
        "compliance",
        "wall",
        "trajectory",
        "gains",
        "joints",
    ] {
        assert!(v.get(key).is_some(), "{key}");
    }
    assert!(v.get("snapshot").is_none(), "flattened");
    assert!(v["fault"].is_null(), "present, null when none");
    for key in [
        "theta",
        "theta_target",
        "current",
        "current_limit",
        "status",
    ] {
        assert!(v["joints"][0].get(key).is_some(), "{key}");
    }
    let back: ServerMessage = serde_json::from_value(v).expect("from value");
    assert_eq!(back, ServerMessage::State(state));
}

#[test]
fn a_fault_is_structured_and_round_trips() {
    let mut state = state();
    state.fault = Some(Fault {
        kind: FaultKind::DriverTimeout,
        joint: None,
        message: "driver did not answer within 5 ms".into(),
    });
    state.operator = Some("alice".into());
    let text = serde_json::to_string(&state).expect("json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("value");
    assert_eq!(
        v["fault"],
        serde_json::json!({"kind": "driver_timeout", "message": "driver did not answer within 5 ms"})
    );
    assert_eq!(v["operator"], "alice");
    let back: State = serde_json::from_str(&text).expect("back");
    assert_eq!(back, state);
    // An older frame without `fault` (and a newer one with fields this build does not know) still
    // reads.
    let mut v = v;
    v.as_object_mut().map(|o| o.remove("fault"));
    v["added_later"] = serde_json::json!(1);
    let back: State = serde_json::from_value(v).expect("tolerant");
    assert_eq!(back.fault, None);
}

#[test]
fn driver_startup_and_fault_have_the_pinned_shapes() {
    let v = serde_json::to_value(state()).expect("json");
    assert_eq!(v["driver"], serde_json::json!({"kind": "sim"}));
    assert_eq!(v["startup"], "ready");
    assert!(v.get("link").is_none(), "no link on the simulator");
    let mut serial = state();
    serial.driver = DriverInfo {
        kind: DriverKind::Serial,
        port: Some("/dev/ttyACM0".into()),
        baud: Some(1_000_000),
        inner_loop: Some(InnerLoop::Board),
    };
    serial.startup = Startup::Homing;
    serial.link = Some(LinkQuality {
        telemetry_hz: 500.0,
        ..LinkQuality::default()
    });
    serial.fault = Some(Fault::from(&DriverError::Board {
        fault: BoardFault::Overcurrent,
        joint: Some(2),
        message: "board: joint 2 overcurrent".into(),
    }));
    let v = serde_json::to_value(&serial).expect("json");
    assert_eq!(
        v["driver"],
        serde_json::json!({"kind": "serial", "port": "/dev/ttyACM0", "baud": 1000000, "inner_loop": "board"})
    );
    assert_eq!(v["startup"], "homing");
    assert_eq!(v["link"]["telemetry_hz"], 500.0);
    assert_eq!(
        v["fault"],
        serde_json::json!({"kind": "board_overcurrent", "joint": 2, "message": "board: joint 2 overcurrent"})
    );
    for (step, name) in [
        (Startup::Handshake, "handshake"),
        (Startup::Calibrating, "calibrating"),
        (Startup::Homing, "homing"),
        (Startup::Ready, "ready"),
    ] {
        assert_eq!(
            serde_json::to_value(step).expect("step"),
            serde_json::json!(name)
        );
        assert_eq!(step.name(), name);
    }
    let back: State = serde_json::from_value(v).expect("back");
    assert_eq!(back, serial);
    // A recording from before these fields reads as the simulator, ready.
    let mut old = serde_json::to_value(state()).expect("json");
    for key in ["driver", "startup"] {
        old.as_object_mut().map(|o| o.remove(key));
    }
    let back: State = serde_json::from_value(old).expect("old frame");
    assert_eq!(
        (back.driver.kind, back.startup),
        (DriverKind::Sim, Startup::Ready)
    );
}

#[test]
fn the_state_schema_lists_the_flattened_fields() {
    let schema = serde_json::to_value(schemars::schema_for!(State)).expect("schema");
    let properties = schema["properties"].as_object().expect("properties");
    for key in ["seq", "t_ns", "fault", "joints", "operator", "trajectory"] {
        assert!(properties.contains_key(key), "{key} in {properties:?}");
    }
}
