//! Running a robot with people around it: one operator, tokens off loopback, origins, watchdogs,
//! metrics, traces and the command rate limit, against the real server binary.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::common::wait::Ticker;
use crate::common::ws::{connect, connect_with, next, next_of, send};
use crate::common::{Server, TIMEOUT, fault_message, loop_time, machine, seq, vec3};

#[test]
fn one_operator_at_a_time() {
    let server = Server::start();
    let mut alice = connect(&server.ws_url());
    let mut bob = connect(&server.ws_url());
    send(&mut alice, r#"{"type": "claim", "name": "alice"}"#);
    next_of(&mut alice, "ack");
    // Acknowledged once the claim holds.
    assert_eq!(server.state()["operator"], "alice");

    send(&mut bob, r#"{"type": "jog", "dx": 0.001}"#);
    let refused = next_of(&mut bob, "error");
    assert!(
        refused["message"]
            .as_str()
            .is_some_and(|m| m.contains("alice")),
        "{refused}"
    );
    let (status, reply) = server.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 403, "{reply}");
    assert!(
        reply["error"].as_str().is_some_and(|m| m.contains("alice")),
        "{reply}"
    );
    // The e-stop stays open to clients on this machine.
    let (status, _) = server.post("/api/estop", "");
    assert_eq!(status, 200);
    send(&mut alice, r#"{"type": "reset"}"#);
    next_of(&mut alice, "ack");

    send(&mut alice, r#"{"type": "release"}"#);
    next_of(&mut alice, "ack");
    send(&mut bob, r#"{"type": "jog", "dx": 0.001}"#);
    next_of(&mut bob, "ack");

    // An HTTP client holds control by lease.
    let (status, claim) = server.post("/api/claim", r#"{"name": "script"}"#);
    assert_eq!(status, 200, "{claim}");
    let lease = claim["lease"].as_str().expect("lease").to_owned();
    let (status, _) =
        server.post_with("/api/jog", r#"{"dy": 0.001}"#, &[("x-delta-lease", &lease)]);
    assert_eq!(status, 200);
    send(&mut bob, r#"{"type": "jog", "dx": 0.001}"#);
    assert!(
        next_of(&mut bob, "error")["message"]
            .as_str()
            .is_some_and(|m| m.contains("script"))
    );
}

#[test]
fn the_operator_leaving_stops_the_robot() {
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    let mut alice = connect(&server.ws_url());
    send(&mut alice, r#"{"type": "claim"}"#);
    next_of(&mut alice, "ack");
    send(
        &mut alice,
        r#"{"type": "trajectory", "kind": "circle", "radius": 0.004, "period": 4}"#,
    );
    next_of(&mut alice, "ack");
    assert_eq!(server.state()["trajectory"]["kind"], "circle");
    drop(alice);
    // Control released, then the motion stopped.
    let left = server.wait_state("the robot to stop once the operator left", |s| {
        s.get("operator").is_none_or(|o| o.is_null()) && s["trajectory"]["kind"] == "none"
    });
    // It brakes to the stopping point within the acceleration limit, then holds there.
    let a = vec3(&server.wait_loop_time(loop_time(&left) + 0.3)["setpoint"]);
    let b = vec3(&server.wait_loop_time(loop_time(&left) + 0.5)["setpoint"]);
    assert_eq!(b, a, "holding");
}

#[test]
fn off_loopback_a_token_is_required() {
    let server = Server::spawn(&["serve", "--addr", "127.0.0.2:0"]);
    let token = server.token.clone().expect("a token is printed");
    assert_eq!(token.len(), 32);
    // Viewing is open; commanding is not.
    assert_eq!(server.get("/api/state").0, 200);
    let (status, reply) = server.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 401, "{reply}");
    let (status, _) = server.post_with(
        "/api/jog",
        r#"{"dx": 0.001}"#,
        &[("authorization", "Bearer wrong")],
    );
    assert_eq!(status, 401);
    let bearer = format!("Bearer {token}");
    let (status, reply) = server.post_with(
        "/api/jog",
        r#"{"dx": 0.001}"#,
        &[("authorization", &bearer)],
    );
    assert_eq!(status, 200, "{reply}");
    // A WebSocket without the token watches but cannot command; with it as a subprotocol it can.
    let mut viewer = connect(&server.ws_url());
    send(&mut viewer, r#"{"type": "home"}"#);
    assert!(
        next_of(&mut viewer, "error")["message"]
            .as_str()
            .is_some_and(|m| m.contains("token"))
    );
    let protocol = format!("delta-token.{token}");
    let mut operator =
        connect_with(&server.ws_url(), &[("sec-websocket-protocol", &protocol)]).expect("connect");
    send(&mut operator, r#"{"type": "home"}"#);
    next_of(&mut operator, "ack");
    // Browsers keep it in a cookie set from /?token=.
    let (status, _) = server.get_with(&format!("/?token={token}"), &[]);
    assert!(status == 200 || status == 303, "{status}");
    let cookie = format!("delta_token={token}");
    assert_eq!(
        server.post_with("/api/home", "", &[("cookie", &cookie)]).0,
        200
    );

    let private = Server::spawn(&[
        "serve",
        "--addr",
        "127.0.0.2:0",
        "--private",
        "--token",
        "letmein",
    ]);
    assert_eq!(private.token.as_deref(), Some("letmein"));
    assert_eq!(private.get("/api/state").0, 401);
    assert_eq!(
        private
            .get_with("/api/state", &[("authorization", "Bearer letmein")])
            .0,
        200
    );
    assert!(
        connect_with(&private.ws_url(), &[]).is_err(),
        "private: no stream without the token"
    );
}

#[test]
fn a_wrong_origin_is_refused() {
    let server = Server::start();
    let host = server.base.trim_start_matches("http://").to_owned();
    let own = format!("http://{host}");
    assert!(connect_with(&server.ws_url(), &[("origin", &own)]).is_ok());
    let err =
        connect_with(&server.ws_url(), &[("origin", "http://evil.example")]).expect_err("refused");
    assert!(err.to_string().contains("403"), "{err}");
    let allowed = Server::start_with(&["--allow-origin", "http://lab.example:3000"]);
    assert!(connect_with(&allowed.ws_url(), &[("origin", "http://lab.example:3000")]).is_ok());
}

#[test]
fn a_jog_stream_that_stops_stops_the_motion_within_250ms() {
    let _machine = machine::heavy();
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    let mut client = connect(&format!("{}?hz=500", server.ws_url()));
    let mut last_sent_ns = 0;
    let mut last_taken_ns = 0;
    // A jog stream at 10 Hz for 0.6 s, then silence.
    let mut stream = Ticker::every(Duration::from_millis(100));
    for _ in 0..6 {
        stream.tick();
        last_sent_ns = wall_ns();
        send(&mut client, r#"{"type": "jog_velocity", "vx": 0.01}"#);
    }
    // Times come from the frames (the loop's clock when it took each sample), so a test thread that
    // reads its frames late on a busy machine does not count its own lag against the server.
    let give_up = Instant::now() + Duration::from_secs(5);
    let mut after = Vec::new();
    loop {
        assert!(
            Instant::now() < give_up,
            "no samples 600 ms after the last jog"
        );
        let frame = next(&mut client);
        if frame["type"] != "state" {
            continue;
        }
        let t_ns = frame["t_ns"].as_u64().expect("t_ns");
        if frame["trajectory"]["kind"] == "velocity" {
            // While the jog lasts, the frame says how long ago the loop last took a jog in.
            let elapsed = frame["trajectory"]["elapsed"].as_f64().expect("elapsed");
            let taken_ns = t_ns.saturating_sub((elapsed * 1e9) as u64);
            last_taken_ns = last_taken_ns.max(taken_ns);
        }
        if t_ns < last_sent_ns {
            // Taken while the jogs were still coming, read late.
            continue;
        }
        after.push((t_ns, encoder_counts(&frame)));
        if t_ns > last_sent_ns + 600_000_000 {
            break;
        }
    }
    // The measured position moves in whole encoder counts (66-80 µm of platform motion each around
    // here, depending on the pose; the fastest joint crosses one every 10 ms at this jog) and may
    // dither by one at rest, or settle a count past its rest and back after the brake. The motion
    // stopped at the first sample from which no joint is ever more than one count from where it
    // comes to rest (the last sample, 600 ms after the last jog): a platform still moving, or
    // creeping, is more than a count from there.
    let (_, rest) = *after.last().expect("samples");
    let near_rest = |counts: &[i64; 3]| (0..3).all(|j| (counts[j] - rest[j]).abs() <= 1);
    let i = after
        .iter()
        .rposition(|(_, counts)| !near_rest(counts))
        .map_or(0, |last_away| last_away + 1);
    let stopped_at_ns = after[i].0;
    // From the loop taking in the last message of the stream: the deadman's 200 ms, then the brake.
    // The time the message spent between this test and the loop (the socket, the WebSocket task, the
    // command queue) is the machine's, not the deadman's: it is printed but not counted. (A loaded
    // 2-core CI runner once made the old count, from the send, 250.01 ms.) The loop's stamp can be up
    // to a cycle early, hence the floor at the send.
    assert!(last_taken_ns > 0, "no state frame showed the jog");
    let last_taken_ns = last_taken_ns.max(last_sent_ns);
    let transit = Duration::from_nanos(last_taken_ns - last_sent_ns);
    let stopped_after = Duration::from_nanos(stopped_at_ns - last_taken_ns);
    eprintln!(
        "stopped {stopped_after:?} after the loop took in the last jog ({transit:?} in transit)"
    );
    assert!(
        stopped_after <= Duration::from_millis(250),
        "stopped {stopped_after:?} after the loop took in the last jog"
    );
}

/// The three joints' encoder counts of a state frame.
fn encoder_counts(frame: &serde_json::Value) -> [i64; 3] {
    [0, 1, 2].map(|j| {
        frame["joints"][j]["encoder_counts"]
            .as_i64()
            .expect("encoder_counts")
    })
}

/// Now, ns since the Unix epoch: the clock the loop stamps its samples with (`t_ns`).
fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

#[test]
fn a_stalled_driver_faults_and_unpowers() {
    let server = Server::start();
    server.wait_settled(0.2e-3, Duration::from_secs(5));
    let (status, reply) = server.post("/api/sim/fault", r#"{"kind": "stall"}"#);
    assert_eq!(status, 200, "{reply}");
    let stalled_at = loop_time(&server.state());
    let state = server.wait_state("the stall to latch a fault", |s| fault_message(s).is_some());
    // Detected within half a second of the robot's time.
    let detected = loop_time(&state) - stalled_at;
    assert!(
        detected < 0.5,
        "the fault latched {detected:.3} s after the stall"
    );
    assert!(
        fault_message(&state).is_some_and(|f| f.contains("did not answer")),
        "{state}"
    );
    assert_eq!(state["fault"]["kind"], "driver_timeout", "{state}");
    for j in state["joints"].as_array().expect("joints") {
        assert_eq!(j["status"], "fault");
        assert_eq!(j["pwm"], 0, "zero current commanded");
    }
    // Latched: refused until reset, even with the link back; and the coils carry nothing.
    let (status, _) = server.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 409);
    let (status, reply) = server.post("/api/sim/fault", r#"{"kind": "recover"}"#);
    assert_eq!(status, 200, "{reply}");
    let recovered = server.state();
    // 100 ms of the link answering again, by the robot's clock.
    let still = server.wait_loop_time(loop_time(&recovered) + 0.1);
    assert!(
        fault_message(&still).is_some(),
        "latched until reset: {still}"
    );
    // The link answers again: the measured currents show the coils unpowered.
    for j in still["joints"].as_array().expect("joints") {
        assert!(
            j["current"].as_f64().expect("current").abs() < 0.1,
            "unpowered: {j}"
        );
        assert_eq!(j["pwm"], 0);
    }
    let (status, _) = server.post("/api/reset", "");
    assert_eq!(status, 200);
    let reset = server.state();
    assert_eq!(fault_message(&reset), None, "{reset}");
    assert!(
        reset.get("fault").is_some_and(serde_json::Value::is_null),
        "present and null: {reset}"
    );
}

#[test]
fn metrics_json_and_prometheus() {
    let server = Server::start();
    let mut viewer = connect(&server.ws_url());
    // The hello comes once the server has counted the client.
    assert_eq!(next(&mut viewer)["type"], "hello");
    // The loop publishes its timing every 250 ms.
    let m = wait_for_metrics(&server, "the loop's timing over 100 cycles", |m| {
        m["loop"]["cycles"].as_u64().is_some_and(|c| c >= 100)
    });
    let q = |key: &str| {
        m["loop"][key]
            .as_f64()
            .unwrap_or_else(|| panic!("loop.{key}: {m}"))
    };
    // What the period is on this machine is the serve bench's to say; here, that they are the
    // quantiles of one loop's periods, and of the 1 kHz loop asked for.
    let quantiles = ["p50_us", "p99_us", "p999_us", "max_us"].map(q);
    assert!(
        quantiles[0] > 0.0 && quantiles.windows(2).all(|w| w[0] <= w[1]),
        "period quantiles in order: {quantiles:?}"
    );
    assert_eq!(q("nominal_us"), 1000.0);
    assert!(m["loop"]["overruns"].is_u64(), "loop.overruns: {m}");
    assert_eq!(m["clients"]["connected"], 1);
    let (status, text) = server.get("/metrics");
    assert_eq!(status, 200);
    assert!(
        text.contains("delta_loop_period_seconds{quantile=\"0.99\"}"),
        "{text}"
    );
    assert!(text.contains("delta_loop_overruns_total"), "{text}");
    assert!(text.contains("delta_clients_connected 1"), "{text}");
}

/// The first `/api/metrics` for which `condition` holds.
fn wait_for_metrics(
    server: &Server,
    what: &str,
    condition: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    crate::common::wait_for(TIMEOUT, what, || {
        let m = server.metrics();
        if condition(&m) { Ok(m) } else { Err(m) }
    })
}

#[test]
fn traces_carry_every_loop_sample() {
    let server = Server::start();
    let mut client = connect(&server.ws_url());
    send(&mut client, r#"{"type": "traces", "enabled": true}"#);
    next_of(&mut client, "ack");
    // A second's worth of samples, however long a busy machine takes to send them: every one, in
    // order, each a whole number of loop periods after the last (a skipped cycle is no sample).
    let mut samples = Vec::new();
    let deadline = Instant::now() + TIMEOUT;
    while samples.len() < 1000 {
        assert!(
            Instant::now() < deadline,
            "{} trace samples in {TIMEOUT:?}",
            samples.len()
        );
        let frame = next(&mut client);
        if frame["type"] == "trace" {
            samples.extend(
                frame["samples"]
                    .as_array()
                    .expect("samples")
                    .iter()
                    .map(|s| (seq(s), loop_time(s))),
            );
        }
    }
    for w in samples.windows(2) {
        let ((seq_a, t_a), (seq_b, t_b)) = (w[0], w[1]);
        assert_eq!(seq_b, seq_a + 1, "consecutive");
        let periods = (t_b - t_a) / 1e-3;
        assert!(
            periods > 0.5 && (periods - periods.round()).abs() < 1e-3,
            "samples {seq_a} and {seq_b} are {periods} periods apart"
        );
    }
}

#[test]
fn a_flood_of_commands_is_rate_limited() {
    let server = Server::start();
    let mut client = connect(&server.ws_url());
    let start = Instant::now();
    for _ in 0..400 {
        send(&mut client, r#"{"type": "compliance", "enabled": true}"#);
    }
    let mut limited = 0;
    for _ in 0..400 {
        let reply = next_of_any(&mut client);
        if reply["type"] == "error"
            && reply["message"]
                .as_str()
                .is_some_and(|m| m.contains("too many"))
        {
            limited += 1;
        }
    }
    // The server took the 400 within this window, so it may have let through at most its burst
    // (100) and its sustained rate (200 a second) over the window, docs/SERVER.md's budget: some are
    // refused on any machine that gets them through in under 1.5 s.
    let window = start.elapsed().as_secs_f64();
    let accepted = 400 - limited;
    assert!(
        f64::from(accepted) <= 100.0 + 200.0 * window + 1.0,
        "{accepted} accepted in {window:.3} s"
    );
}

fn next_of_any(socket: &mut crate::common::ws::Socket) -> serde_json::Value {
    loop {
        let frame = next(socket);
        if frame["type"] == "ack" || frame["type"] == "error" {
            return frame;
        }
    }
}
