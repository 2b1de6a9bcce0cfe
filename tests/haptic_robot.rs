//! The force-feedback paper's robot in the real server binary: `delta-server --robot haptic-delta`
//! starts, serves that robot, rises to home on its geared motors, and takes the haptic modes, a push
//! moving it in admittance.

use std::time::Duration;

use crate::common::{Server, distance, run, vec3};
use serde_json::Value;

fn ok(server: &Server, path: &str, body: &str) -> Value {
    let (status, reply) = server.post(path, body);
    assert_eq!(status, 200, "{path} {body}: {reply}");
    reply
}

#[test]
fn the_server_runs_the_haptic_robot() {
    let server = Server::start_with(&["--robot", "haptic-delta"]);
    let (status, robot) = server.get("/api/robot");
    assert_eq!(status, 200, "{robot}");
    let robot: Value = serde_json::from_str(&robot).expect("robot JSON");
    assert_eq!(robot["name"], "haptic-delta", "{robot}");
    assert_eq!(robot["actuator"]["kind"], "geared_dc", "{robot}");
    assert_eq!(robot["actuator"]["gear_ratio"], 10.0, "{robot}");
    // From its stops to home, through the position loops.
    let settled = server.wait_settled(0.3e-3, Duration::from_secs(20));
    let home = vec3(&settled["ee"]);

    // Admittance: a push along +Y on the force sensor moves the platform that way.
    ok(&server, "/api/mode", r#"{"mode": "admittance"}"#);
    ok(&server, "/api/push", r#"{"fx": 0.0, "fy": 1.0, "fz": 0.0}"#);
    let moved = server.wait_state("the push to move the platform 3 mm along +Y", |s| {
        vec3(&s["ee"])[1] - home[1] > 3e-3
    });
    assert_eq!(moved["mode"], "admittance");
    ok(&server, "/api/push", r#"{"fx": 0.0, "fy": 0.0, "fz": 0.0}"#);

    // Impedance takes its spring; position mode holds where the platform is.
    ok(
        &server,
        "/api/mode",
        r#"{"mode": "impedance", "stiffness": 200}"#,
    );
    assert_eq!(server.state()["mode"], "impedance");
    ok(&server, "/api/mode", r#"{"mode": "position"}"#);
    ok(&server, "/api/home", "");
    let back = server.wait_settled(0.3e-3, Duration::from_secs(20));
    assert!(distance(&back["ee"], &settled["ee"]) < 0.5e-3, "{back}");
}

#[test]
fn info_names_the_haptic_robot() {
    let output = run(&["info", "--robot", "haptic-delta"]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let info: Value = serde_json::from_slice(&output.stdout).expect("JSON");
    assert_eq!(info["robot"], "haptic-delta", "{info}");
    let unknown = run(&["info", "--robot", "no-such-robot"]);
    let message = String::from_utf8_lossy(&unknown.stderr);
    assert!(
        message.contains("vca-delta") && message.contains("haptic-delta"),
        "lists both shipped robots: {message}"
    );
}
