//! The REST API of the real server binary, as a user's script would use it.

use std::time::Duration;

use crate::common::{Server, distance, loop_time, seq, vec3};

#[test]
fn state_has_the_documented_fields() {
    let server = Server::start();
    let state = server.state();
    for key in [
        "seq",
        "t",
        "mode",
        "ee",
        "target",
        "estop",
        "joints",
        "force_ext",
    ] {
        assert!(state.get(key).is_some(), "missing {key}: {state}");
    }
    assert_eq!(state["mode"], "position");
    // The shapes every driver reports (issue 10): the simulator is ready at once, with no fault.
    assert_eq!(
        state["driver"],
        serde_json::json!({"kind": "sim"}),
        "{state}"
    );
    assert_eq!(state["startup"], "ready", "{state}");
    assert!(state["fault"].is_null(), "{state}");
    let metrics = server.metrics();
    assert!(
        metrics["link"].is_null(),
        "no link on the simulator: {metrics}"
    );
    let joints = state["joints"].as_array().expect("joints");
    assert_eq!(joints.len(), 3);
    for j in joints {
        for key in [
            "theta",
            "theta_target",
            "current",
            "current_limit",
            "status",
        ] {
            assert!(j.get(key).is_some(), "missing joints[].{key}: {j}");
        }
    }
    let first = seq(&state);
    let later = server.wait_state("seq to increase", |s| seq(s) > first);
    assert!(
        loop_time(&later) > loop_time(&state),
        "the loop's clock runs with its cycles: {later}"
    );
}

#[test]
fn a_1mm_jog_settles_within_0_2mm_after_2s() {
    let server = Server::start();
    // Settled at home: within two counts' worth. Stiction lets each joint rest on whichever count
    // next to its target it lands (eq. 12's dead band), so all three may sit a count off: 0.1 mm.
    let before = server.wait_settled(0.15e-3, Duration::from_secs(5));
    let (status, reply) = server.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["ok"], true);
    assert_eq!(reply["clamped"], false);
    let target = vec3(&reply["target"]);
    let old = vec3(&before["target"]);
    assert!(
        (target[0] - old[0] - 0.001).abs() < 1e-12 && target[1] == old[1] && target[2] == old[2]
    );

    // 2 s by the robot's clock from the state that first shows the jog.
    let jogged = server.state();
    let after = server.wait_loop_time(loop_time(&jogged) + 2.0);
    assert_eq!(vec3(&after["target"]), target);
    let error = distance(&after["ee"], &after["target"]);
    assert!(
        error < 0.2e-3,
        "end-effector {:.3} mm from target",
        error * 1e3
    );
    // The robot really moved, by about the jog.
    let moved = distance(&after["ee"], &before["ee"]);
    assert!((moved - 1e-3).abs() < 0.2e-3, "moved {:.3} mm", moved * 1e3);
}

#[test]
fn absolute_targets_and_home() {
    let server = Server::start();
    let home = vec3(&server.state()["target"]);
    let body = format!(r#"{{"x": 0.002, "y": -0.001, "z": {}}}"#, home[2] + 0.002);
    let (status, reply) = server.post("/api/target", &body);
    assert_eq!(status, 200, "{reply}");
    assert_eq!(vec3(&server.state()["target"]), vec3(&reply["target"]));

    let (status, reply) = server.post("/api/target", r#"{"x": 0.0, "y": 0.0, "z": 1.0}"#);
    assert_eq!(status, 422, "{reply}");
    assert!(
        reply["error"]
            .as_str()
            .is_some_and(|e| e.contains("unreachable")),
        "{reply}"
    );
    let (status, reply) = server.post("/api/home", "");
    assert_eq!(status, 200, "{reply}");
    assert_eq!(vec3(&reply["target"]), home);
}

#[test]
fn jogs_past_the_workspace_are_clamped() {
    let server = Server::start();
    let (status, reply) = server.post("/api/jog", r#"{"dx": 0.5}"#);
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["clamped"], true);
    let x = vec3(&reply["target"])[0];
    assert!(x > 0.001 && x < 0.5, "clamped at the edge, x = {x}");
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let server = Server::start();
    let target = server.state()["target"].clone();
    let big = format!(r#"{{"dx": 0.001, "pad": "{}"}}"#, "x".repeat(100 * 1024));
    let cases: &[(&str, &str, &[u16])] = &[
        ("/api/jog", r#"{"dx": 0.001"#, &[400]),
        ("/api/jog", "not json", &[400]),
        ("/api/jog", "", &[400]),
        ("/api/jog", r#"{"dx": "0.001"}"#, &[400, 422]),
        ("/api/jog", r#"{"dx": [1]}"#, &[400, 422]),
        ("/api/jog", r#"{"dX": 0.001}"#, &[400, 422]),
        ("/api/jog", r#"{"dx": 1e999}"#, &[400, 422]),
        ("/api/jog", r#"{"dx": NaN}"#, &[400, 422]),
        ("/api/jog", &big, &[413]),
        ("/api/target", r#"{"x": 0.0, "y": 0.0}"#, &[400, 422]),
        (
            "/api/target",
            r#"{"x": 0.0, "y": 0.0, "z": -Infinity}"#,
            &[400, 422],
        ),
        ("/api/target", r#"[0, 0, 0.1]"#, &[400, 422]),
    ];
    for (path, body, allowed) in cases {
        let (status, reply) = server.post(path, body);
        let shown = &body[..body.len().min(40)];
        assert!(
            allowed.contains(&status),
            "{path} {shown}: got {status} {reply}"
        );
        assert!(
            reply["error"].as_str().is_some_and(|e| !e.is_empty()),
            "{path} {shown}: no message: {reply}"
        );
        assert_eq!(
            server.state()["target"],
            target,
            "{path} {shown} changed the target"
        );
    }
    let (status, _) = server.get("/api/nothing-here");
    assert_eq!(status, 404);
}

#[test]
fn estop_latches_until_reset() {
    let server = Server::start();
    server.wait_settled(0.15e-3, Duration::from_secs(5));
    let (status, _) = server.post("/api/estop", "");
    assert_eq!(status, 200);
    // Answered once the loop has published a state with the latch: at once, no current commanded.
    let latched = server.state();
    assert_eq!(latched["estop"], true, "{latched}");
    for j in latched["joints"].as_array().expect("joints") {
        assert_eq!(j["status"], "estop");
        assert_eq!(j["pwm"], 0, "{j}");
    }
    // 200 ms on, by the robot's clock, no current flows; the sensor reads its noise, a few ADC
    // counts (26 mA each) around zero.
    let state = server.wait_loop_time(loop_time(&latched) + 0.2);
    assert_eq!(state["estop"], true);
    for j in state["joints"].as_array().expect("joints") {
        assert_eq!(j["status"], "estop");
        assert!(j["current"].as_f64().expect("current").abs() < 0.1, "{j}");
    }
    let (status, reply) = server.post("/api/jog", r#"{"dz": 0.001}"#);
    assert_eq!(status, 409, "{reply}");
    assert!(
        reply["error"].as_str().is_some_and(|e| e.contains("reset")),
        "{reply}"
    );
    let (status, _) = server.post("/api/reset", "");
    assert_eq!(status, 200);
    assert_eq!(server.state()["estop"], false);
    let (status, _) = server.post("/api/home", "");
    assert_eq!(status, 200);
    server.wait_settled(0.2e-3, Duration::from_secs(3));
}

#[test]
fn the_page_says_how_to_build_the_front_end_when_it_is_missing() {
    let empty = std::env::temp_dir().join(format!("delta-no-web-{}", std::process::id()));
    std::fs::create_dir_all(&empty).expect("temp dir");
    let server = Server::start_with(&["--web-dir", empty.to_str().expect("utf-8 path")]);
    let (status, body) = server.get("/");
    assert_eq!(status, 200);
    assert!(body.contains("cargo xtask web"), "{body}");
}

#[test]
fn a_push_deflects_the_platform_and_shows_in_the_state() {
    let server = Server::start();
    let settled = server.wait_settled(0.15e-3, Duration::from_secs(5));
    let expected_before: Vec<f64> = settled["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| j["current_expected"].as_f64().expect("current_expected"))
        .collect();
    assert!(
        expected_before.iter().all(|i| *i > 0.5 && *i < 2.0),
        "{expected_before:?}"
    );

    let (status, reply) = server.post("/api/push", r#"{"fx": 2.0}"#);
    assert_eq!(status, 200, "{reply}");
    let applied = server.state();
    assert_eq!(vec3(&applied["force_ext"]), [2.0, 0.0, 0.0], "{applied}");
    // Half a second into the push by the robot's clock.
    let pushed = server.wait_loop_time(loop_time(&applied) + 0.5);
    assert_eq!(vec3(&pushed["force_ext"]), [2.0, 0.0, 0.0]);
    // The joints work harder against the push: measured current departs from the model's, which
    // knows nothing of the hand.
    let departed = pushed["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| {
            (j["current"].as_f64().expect("i") - j["current_expected"].as_f64().expect("e")).abs()
        })
        .fold(0.0, f64::max);
    assert!(departed > 0.1, "currents follow the push: {pushed}");

    for bad in [
        r#"{"fx": 1e999}"#,
        r#"{"fx": 500}"#,
        r#"{"fx": "hard"}"#,
        r#"{"f": 1}"#,
    ] {
        let (status, reply) = server.post("/api/push", bad);
        assert!(status == 400 || status == 422, "{bad}: {status} {reply}");
        assert_eq!(
            vec3(&server.state()["force_ext"]),
            [2.0, 0.0, 0.0],
            "{bad} changed the push"
        );
    }
    let (status, _) = server.post("/api/push", r#"{"fx": 0, "fy": 0, "fz": 0}"#);
    assert_eq!(status, 200);
    assert_eq!(vec3(&server.state()["force_ext"]), [0.0; 3]);
}
