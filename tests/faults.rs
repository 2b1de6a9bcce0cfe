//! `POST/GET/DELETE /api/faults` against the real server on the simulator: a fault injected while
//! the robot runs the 4 mm circle is caught by the plausibility monitor, the coils go to zero
//! current, Reset is refused until the fault is removed, and bad bodies change nothing. Run with
//! `--nocapture` to see the wall-clock detection time (the line starting `fault detection`).

use serde_json::Value;

use crate::common::Server;

fn fault(state: &Value) -> Option<String> {
    state["fault"]["kind"].as_str().map(str::to_owned)
}

fn t_ns(v: &Value) -> u64 {
    v["t_ns"].as_u64().unwrap_or_else(|| panic!("no t_ns: {v}"))
}

fn start_circle(server: &Server) {
    server.wait_state("the robot at home", |s| {
        s["startup"] == "ready" && s["setpoint"] == s["target"]
    });
    let (status, reply) = server.post(
        "/api/trajectory",
        r#"{"kind": "circle", "radius": 0.004, "period": 0.5}"#,
    );
    assert_eq!(status, 200, "{reply}");
    server.wait_loop_time(crate::common::loop_time(&server.state()) + 0.6);
}

#[test]
fn an_injected_fault_is_caught_unpowers_and_resets_only_once_removed() {
    let server = Server::start();
    start_circle(&server);
    let (status, reply) = server.post("/api/faults", r#"{"kind": "coil_open", "joint": 1}"#);
    assert_eq!(status, 200, "{reply}");
    let onset = t_ns(&reply);
    let (status, listed) = server.get("/api/faults");
    assert_eq!(status, 200);
    let listed: Value = serde_json::from_str(&listed).expect("json");
    assert_eq!(
        listed["faults"],
        serde_json::json!([{"kind": "coil_open", "joint": 1}])
    );
    let caught = server.wait_state("the monitor to latch a fault", |s| fault(s).is_some());
    assert_eq!(
        fault(&caught).as_deref(),
        Some("plausibility_current"),
        "{caught}"
    );
    assert_eq!(caught["fault"]["joint"], 1, "{caught}");
    let seen = t_ns(&caught);
    assert!(
        seen >= onset,
        "the fault is seen after it began: {seen} < {onset}"
    );
    println!(
        "fault detection (coil_open on the circle, server): onset t_ns {onset}, first polled \
         faulted state {:.1} ms later (an upper bound: the loop's own figure is in the state's \
         cycles; core tests assert <= 10 cycles)",
        (seen - onset) as f64 * 1e-6
    );
    // Zero current once the coil's time constant has passed.
    let later = server.wait_loop_time(crate::common::loop_time(&caught) + 0.02);
    for j in later["joints"].as_array().expect("joints") {
        assert_eq!(j["pwm"], 0, "{j}");
        assert!(j["current"].as_f64().expect("current").abs() < 0.1, "{j}");
    }
    // Reset is refused while the fault is still acted out.
    let (status, reply) = server.post("/api/reset", "");
    assert_eq!(status, 409, "{reply}");
    assert!(reply.to_string().contains("DELETE /api/faults"), "{reply}");
    assert!(fault(&server.state()).is_some());
    // Removed, Reset clears it.
    let (status, reply) = server.delete("/api/faults");
    assert_eq!(status, 200, "{reply}");
    assert_eq!(reply["faults"], serde_json::json!([]), "{reply}");
    // The monitor must not have seen it for 50 ms of loop time.
    server.wait_loop_time(crate::common::loop_time(&server.state()) + 0.06);
    let (status, reply) = server.post("/api/reset", "");
    assert_eq!(status, 200, "{reply}");
    let after = server.wait_loop_time(crate::common::loop_time(&server.state()) + 0.2);
    assert_eq!(fault(&after), None, "{after}");
}

#[test]
fn bad_fault_bodies_are_refused_and_change_nothing() {
    let server = Server::start();
    server.wait_state("start-up", |s| s["startup"] == "ready");
    for (body, want) in [
        (r#"{"kind": "melt", "joint": 0}"#, "unknown variant"),
        (r#"{"kind": "coil_open", "joint": 3}"#, "joint"),
        (r#"{"kind": "coil_open"}"#, "joint"),
        (r#"{"kind": "encoder_jump", "joint": 0}"#, "counts"),
        (
            r#"{"kind": "encoder_jump", "joint": 0, "counts": 1e400}"#,
            "",
        ),
        (
            r#"{"kind": "current_sensor_drift", "joint": 0}"#,
            "amps_per_s",
        ),
        (
            r#"{"kind": "current_sensor_drift", "joint": 0, "amps_per_s": 1e9}"#,
            "amps_per_s",
        ),
    ] {
        let (status, reply) = server.post("/api/faults", body);
        assert!((400..500).contains(&status), "{body}: {status} {reply}");
        assert!(reply.to_string().contains(want), "{body}: {reply}");
    }
    let (_, listed) = server.get("/api/faults");
    assert!(listed.contains(r#""faults":[]"#), "{listed}");
    let state = server.wait_loop_time(crate::common::loop_time(&server.state()) + 0.1);
    assert!(state["fault"].is_null(), "{state}");
    // The old route still acts out the link stall, and shows in the list.
    let (status, reply) = server.post("/api/sim/fault", r#"{"kind": "stall"}"#);
    assert_eq!(status, 200, "{reply}");
    let (_, listed) = server.get("/api/faults");
    assert!(listed.contains("link_stall"), "{listed}");
}
