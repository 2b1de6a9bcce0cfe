//! The WebSocket of the real server binary, with a real WebSocket client.

use std::time::{Duration, Instant};

use crate::common::ws::{Socket, next, next_of, next_state_where, send};
use crate::common::{Server, distance, loop_time, seq, vec3};
use serde_json::json;
use tungstenite::Message;

fn connect(server: &Server) -> Socket {
    crate::common::ws::connect(&server.ws_url())
}

#[test]
fn hello_then_state_frames_at_the_stream_rate() {
    let server = Server::start();
    let mut socket = connect(&server);
    let hello = next(&mut socket);
    assert_eq!(hello["type"], "hello", "{hello}");
    assert_eq!(hello["robot"]["name"], "vca-delta");
    assert_eq!(hello["driver"], "sim");

    // A second of frames, timed by the loop's clock they carry (not this test's, which a busy
    // machine stretches): the stream takes a sample every 1/60 s of loop time.
    let first = next_of(&mut socket, "state");
    let (t0, mut last_seq) = (loop_time(&first), seq(&first));
    let (mut frames, mut dropped) = (1u64, 0u64);
    let t1 = loop {
        let frame = next(&mut socket);
        match frame["type"].as_str() {
            Some("state") => {}
            // Frames this client was too slow to take: they count as sent.
            Some("dropped") => {
                dropped += frame["frames"].as_u64().expect("frames");
                continue;
            }
            _ => panic!("unexpected frame {frame}"),
        }
        let s = seq(&frame);
        assert!(s > last_seq, "seq {s} after {last_seq}");
        last_seq = s;
        assert_eq!(frame["joints"].as_array().map(Vec::len), Some(3));
        frames += 1;
        let t = loop_time(&frame);
        if t - t0 >= 1.0 {
            break t;
        }
    };
    // At most one frame per 1/60 s of loop time, and at least half that: cycles the loop skips on
    // a busy machine can cost a frame now and then, but a stream at another rate (a 30 Hz one, or
    // every 1 kHz sample) is far outside.
    let sent = frames + dropped;
    let span = t1 - t0;
    assert!(
        sent as f64 <= 60.0 * span + 2.0 && sent as f64 >= 0.5 * 60.0 * span,
        "{sent} frames ({dropped} dropped) in {span:.3} s of loop time, at 60 Hz"
    );
}

#[test]
fn jog_over_the_websocket_moves_the_robot() {
    let server = Server::start();
    // Settled at home: within two counts' worth. Stiction lets each joint rest on whichever count
    // next to its target it lands (eq. 12's dead band), so all three may sit a count off: 0.1 mm.
    server.wait_settled(0.15e-3, Duration::from_secs(5));
    let mut socket = connect(&server);
    let before = next_of(&mut socket, "state");
    send(&mut socket, r#"{"type": "jog", "dy": -0.001}"#);
    let ack = next_of(&mut socket, "ack");
    assert_eq!(ack["command"], "jog");
    assert_eq!(ack["clamped"], false);
    let target = vec3(&ack["target"]);
    assert!(
        (target[1] - vec3(&before["target"])[1] + 0.001).abs() < 1e-12,
        "{ack}"
    );

    // The stream shows the new target, and 2 s by the robot's clock from that frame the robot is
    // there.
    let jogged = next_state_where(&mut socket, "the jogged target", |s| {
        vec3(&s["target"]) == target
    });
    let t = loop_time(&jogged) + 2.0;
    let state = next_state_where(&mut socket, &format!("loop time {t:.3} s"), |s| {
        loop_time(s) >= t
    });
    let error = distance(&state["ee"], &state["target"]);
    assert!(
        error < 0.2e-3,
        "end-effector {:.3} mm from target",
        error * 1e3
    );
    assert_eq!(vec3(&state["target"]), target);
    assert_eq!(vec3(&server.state()["target"]), target);
}

#[test]
fn garbage_gets_an_error_frame_and_the_stream_goes_on() {
    let server = Server::start();
    let mut socket = connect(&server);
    next_of(&mut socket, "hello");
    let target = next_of(&mut socket, "state")["target"].clone();
    let garbage = [
        "not json at all",
        "{\"type\": \"jog\", \"dx\": ",
        r#"{"type": "fly"}"#,
        r#"{"type": "jog", "dx": "far"}"#,
        r#"{"type": "jog", "dx": 1e999}"#,
        r#"{"type": "target", "x": 0, "y": 0, "z": 5}"#,
        r#"{"dx": 0.001}"#,
        "[]",
    ];
    for message in garbage {
        send(&mut socket, message);
        let error = next_of(&mut socket, "error");
        assert!(
            error["message"].as_str().is_some_and(|m| !m.is_empty()),
            "{message}: {error}"
        );
    }
    socket
        .send(Message::binary(vec![1u8, 2, 3]))
        .expect("send binary");
    next_of(&mut socket, "error");

    // Still streaming, nothing changed.
    let state = next_of(&mut socket, "state");
    assert_eq!(state["target"], target);
    assert_eq!(server.state()["target"], target);
}

#[test]
fn estop_home_and_reset_over_the_websocket() {
    let server = Server::start();
    let mut socket = connect(&server);
    for (message, kind) in [("estop", "estop"), ("reset", "reset"), ("home", "home")] {
        send(&mut socket, &json!({"type": message}).to_string());
        let ack = next_of(&mut socket, "ack");
        assert_eq!(ack["command"], kind, "{ack}");
        if kind == "estop" {
            // The frame already on its way may predate the command by a cycle; one of the next few
            // shows the latch.
            let latched = (0..10).any(|_| next_of(&mut socket, "state")["estop"] == true);
            assert!(latched, "no state frame shows the e-stop");
        }
    }
    send(&mut socket, r#"{"type": "estop"}"#);
    next_of(&mut socket, "ack");
    send(&mut socket, r#"{"type": "jog", "dx": 0.001}"#);
    let error = next_of(&mut socket, "error");
    assert_eq!(error["command"], "jog");
    assert!(
        error["message"]
            .as_str()
            .is_some_and(|m| m.contains("e-stop")),
        "{error}"
    );
}

/// A client too slow for its stream is still heard: while the server's writes to a client that has
/// stopped reading wait on its full socket, each jog it sends moves the robot at once, until the
/// server gives the socket up as stalled. (One task used to read and write in turn: a jog lay
/// unread behind the waiting write and was lost with the socket. That is how the browser test's
/// key press went missing on slow machines.)
#[test]
fn a_client_that_does_not_read_is_still_heard() {
    const STEP: f64 = 1e-5;
    let server = Server::start();
    let x0 = vec3(&server.wait_settled(0.15e-3, Duration::from_secs(10))["target"])[0];
    // Every sample and the traces, never read: the socket's buffers fill within seconds, then the
    // server's writes wait, and after 3 s it closes the socket.
    let mut socket =
        crate::common::ws::connect(&format!("{}?hz=1000&traces=true", server.ws_url()));
    let connected = || {
        let (status, body) = server.get("/api/metrics");
        assert_eq!(status, 200, "{body}");
        let metrics: serde_json::Value = serde_json::from_str(&body).expect("metrics");
        metrics["clients"]["connected"].as_u64().expect("connected") > 0
    };
    let start = Instant::now();
    let mut jogs = 0;
    while connected() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the server never gave the socket up"
        );
        send(&mut socket, &format!(r#"{{"type": "jog", "dx": {STEP}}}"#));
        jogs += 1;
        let sent = Instant::now();
        loop {
            let x = vec3(&server.state()["target"])[0];
            if (x - x0 - f64::from(jogs) * STEP).abs() < 1e-9 {
                break;
            }
            // The jog is read at once, or the socket was given up just now with it unread.
            if !connected() {
                jogs -= 1;
                break;
            }
            assert!(
                sent.elapsed() < Duration::from_secs(1),
                "jog {jogs} was not read within 1 s: target x {x} m, {x0} m at first"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        // Within the rate limit (200 commands a second).
        std::thread::sleep(Duration::from_millis(20));
    }
    eprintln!(
        "{jogs} jogs applied in {:.1} s before the server gave the socket up",
        start.elapsed().as_secs_f64()
    );
    drop(socket);
}

/// `?encoding=msgpack`: every frame the server sends is binary MessagePack with the JSON's fields,
/// and JSON commands are answered in it.
#[test]
fn msgpack_frames_carry_the_json_fields_and_commands_are_answered_in_it() {
    use delta_core::protocol::{Encoding, ServerMessage};

    let server = Server::start();
    let mut packed = crate::common::ws::connect(&format!("{}?encoding=msgpack", server.ws_url()));
    let binary = |socket: &mut Socket| loop {
        match socket.read().expect("read") {
            Message::Binary(bytes) => return Encoding::Msgpack.decode(&bytes).expect("decodes"),
            Message::Ping(_) | Message::Pong(_) => continue,
            other => panic!("not a binary frame: {other:?}"),
        }
    };
    let ServerMessage::Hello(hello) = binary(&mut packed) else {
        panic!("no hello first");
    };
    assert_eq!(hello.robot.name, "vca-delta");
    let state = loop {
        if let ServerMessage::State(state) = binary(&mut packed) {
            break state;
        }
    };
    assert!(state.joints.iter().all(|j| j.theta.is_finite()));

    // The same fields as a JSON client's state frame.
    let mut text = connect(&server);
    let json = next_of(&mut text, "state");
    let generic = next_of(&mut packed, "state");
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().expect("object").keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&generic), keys(&json));
    assert_eq!(keys(&generic["joints"][0]), keys(&json["joints"][0]));

    send(&mut packed, r#"{"type": "jog", "dz": 0.001}"#);
    let ack = next_of(&mut packed, "ack");
    assert_eq!(ack["command"], "jog", "{ack}");
    send(&mut packed, "not json");
    let error = next_of(&mut packed, "error");
    assert!(error["message"].as_str().is_some_and(|m| !m.is_empty()));
}

#[test]
fn an_unknown_encoding_is_refused_naming_the_ones_there_are() {
    let server = Server::start();
    let refused =
        crate::common::ws::connect_with(&format!("{}?encoding=xml", server.ws_url()), &[]);
    let Err(tungstenite::Error::Http(response)) = refused else {
        panic!("connected: {refused:?}");
    };
    assert_eq!(response.status().as_u16(), 400);
    let body = String::from_utf8_lossy(response.body().as_deref().unwrap_or_default()).to_string();
    assert!(body.contains("json") && body.contains("msgpack"), "{body}");
}
