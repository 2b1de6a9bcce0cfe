//! The control API of the real server binary: modes, the current limit, gains, the wall,
//! trajectories and the continuous jog, each refused with a 4xx naming the field when out of range.

use std::time::Duration;

use crate::common::wait::Ticker;
use crate::common::{Server, loop_time, vec3};
use serde_json::Value;

/// POSTs and expects a refusal whose message names `field`; the settings must not change.
fn refused(server: &Server, path: &str, body: &str, field: &str) {
    refused_keeping(
        server,
        path,
        body,
        field,
        &["mode", "compliance", "wall", "gains", "target"],
    );
}

fn refused_keeping(server: &Server, path: &str, body: &str, field: &str, keys: &[&str]) {
    let before = server.state();
    let (status, reply) = server.post(path, body);
    assert!(
        status == 422 || status == 400 || status == 409,
        "{path} {body}: {status} {reply}"
    );
    let message = reply["error"].as_str().unwrap_or_default();
    assert!(
        message.contains(field),
        "{path} {body}: message does not name {field}: {message}"
    );
    let after = server.state();
    for key in keys {
        assert_eq!(before[key], after[key], "{path} {body} changed {key}");
    }
}

fn ok(server: &Server, path: &str, body: &str) -> Value {
    let (status, reply) = server.post(path, body);
    assert_eq!(status, 200, "{path} {body}: {reply}");
    reply
}

#[test]
fn modes_switch_and_refuse_what_does_not_fit() {
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    assert_eq!(server.state()["mode"], "position");
    refused(&server, "/api/mode", r#"{"mode": "levitate"}"#, "levitate");
    refused(
        &server,
        "/api/mode",
        r#"{"mode": "admittance", "mass": 500}"#,
        "mass",
    );
    refused(
        &server,
        "/api/mode",
        r#"{"mode": "impedance", "damping": 1e6}"#,
        "damping",
    );

    ok(
        &server,
        "/api/mode",
        r#"{"mode": "admittance", "damping": 300}"#,
    );
    assert_eq!(server.state()["mode"], "admittance");
    // Motion commands belong to position mode.
    let (status, reply) = server.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 409, "{reply}");
    assert!(
        reply["error"]
            .as_str()
            .is_some_and(|e| e.contains("position")),
        "{reply}"
    );

    ok(&server, "/api/mode", r#"{"mode": "impedance"}"#);
    assert_eq!(server.state()["mode"], "impedance");
    ok(&server, "/api/mode", r#"{"mode": "position"}"#);
    assert_eq!(server.state()["mode"], "position");
    ok(&server, "/api/jog", r#"{"dx": 0.001}"#);
}

#[test]
fn compliance_and_gains_are_set_and_checked() {
    let server = Server::start();
    let state = server.state();
    assert_eq!(state["compliance"]["enabled"], true);
    ok(
        &server,
        "/api/compliance",
        r#"{"enabled": false, "margin": 0.5}"#,
    );
    let state = server.state();
    assert_eq!(state["compliance"]["enabled"], false);
    assert_eq!(state["compliance"]["margin"], 0.5);
    refused(&server, "/api/compliance", r#"{"margin": 20}"#, "margin");
    refused(&server, "/api/compliance", r#"{"margin": -1}"#, "[0.05, 3]");

    let (status, gains) = server.get("/api/gains");
    assert_eq!(status, 200);
    let gains: Value = serde_json::from_str(&gains).expect("gains");
    assert_eq!(gains["kp"].as_array().map(Vec::len), Some(3));
    ok(&server, "/api/gains", r#"{"joint": 1, "kp": 1.2}"#);
    let state = server.state();
    assert_eq!(state["gains"]["kp"][1], 1.2);
    assert_eq!(
        state["gains"]["kp"][0], gains["kp"][0],
        "only joint 1 changed"
    );
    refused(&server, "/api/gains", r#"{"joint": 5, "kp": 1.0}"#, "joint");
    refused(&server, "/api/gains", r#"{"kd": 100}"#, "kd");
}

#[test]
fn the_wall_guard_refuses_an_unstable_stiffness() {
    let server = Server::start();
    let z = vec3(&server.state()["target"])[2] - 0.002;
    ok(
        &server,
        "/api/wall",
        &format!(r#"{{"enabled": true, "z": {z}, "stiffness": 2000, "damping": 0.5}}"#),
    );
    let wall = server.state()["wall"].clone();
    assert_eq!(wall["enabled"], true);
    assert_eq!(wall["stiffness"], 2000.0);
    // Far above any passivity bound for a 1 kHz loop.
    refused(
        &server,
        "/api/wall",
        r#"{"enabled": true, "stiffness": 1e7}"#,
        "stiffness",
    );
    refused(&server, "/api/wall", r#"{"enabled": true, "z": 3.0}"#, "z");
}

#[test]
fn trajectories_start_and_stop() {
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    ok(
        &server,
        "/api/trajectory",
        r#"{"kind": "circle", "radius": 0.004, "period": 4}"#,
    );
    // Answered after the loop published the cycle that started it.
    assert_eq!(server.state()["trajectory"]["kind"], "circle");
    // The circle runs on (the target moves with it); the refusals change nothing else.
    let keep = ["mode", "compliance", "wall", "gains"];
    refused_keeping(
        &server,
        "/api/trajectory",
        r#"{"kind": "circle", "radius": 0.5, "period": 4}"#,
        "radius",
        &keep,
    );
    refused_keeping(
        &server,
        "/api/trajectory",
        r#"{"kind": "line", "to": [0, 0, 0.5]}"#,
        "unreachable",
        &keep,
    );
    refused_keeping(
        &server,
        "/api/trajectory",
        r#"{"kind": "spiral"}"#,
        "spiral",
        &keep,
    );
    assert_eq!(
        server.state()["trajectory"]["kind"],
        "circle",
        "still circling"
    );
    ok(&server, "/api/trajectory", r#"{"kind": "stop"}"#);
    assert_eq!(server.state()["trajectory"]["kind"], "none");
    ok(&server, "/api/trajectory", r#"{"kind": "home"}"#);
}

#[test]
fn a_continuous_jog_needs_refreshing() {
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    let start = vec3(&server.state()["ee"]);
    // Refreshed at 10 Hz, well inside the deadman's 200 ms.
    let mut refresh = Ticker::every(Duration::from_millis(100));
    for _ in 0..4 {
        refresh.tick();
        ok(&server, "/api/jog_velocity", r#"{"vx": 0.01}"#);
        assert_eq!(server.state()["trajectory"]["kind"], "velocity");
    }
    // Stop refreshing: the deadman (200 ms) brakes it to a stop, and the jog ends.
    let stopped = server.wait_state("the deadman to end the continuous jog", |s| {
        s["trajectory"]["kind"] == "none"
    });
    let a = vec3(&stopped["setpoint"]);
    assert!(a[0] > start[0] + 2e-3, "it moved: {a:?} from {start:?}");
    // And it stays stopped: 300 ms later by the robot's clock, the same setpoint.
    let later = server.wait_loop_time(loop_time(&stopped) + 0.3);
    assert_eq!(vec3(&later["setpoint"]), a, "and stopped");
    // Within what any robot's velocity may be (±1 m/s per axis) but beyond this one's 20 mm/s.
    refused(&server, "/api/jog_velocity", r#"{"vx": 0.5}"#, "speed");
}
