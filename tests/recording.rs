//! Recording to MCAP and replaying it, and shutting down safely, with the real server binary.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::ws::{connect, next, send};
use crate::common::{Server, machine};
use serde_json::Value;

fn temp(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("delta-{}-{name}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    path
}

/// Every message of a recording (a file cut short reads up to where it ends), by topic.
fn read(path: &Path) -> (Vec<Value>, Vec<Value>) {
    let bytes = std::fs::read(path).expect("read the recording");
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .expect("mcap");
    let (mut states, mut commands) = (Vec::new(), Vec::new());
    for message in stream {
        let Ok(message) = message else { break };
        let value: Value = serde_json::from_slice(&message.data).expect("json message");
        match message.channel.topic.as_str() {
            "/delta/state" => {
                assert_eq!(
                    message.channel.schema.as_ref().map(|s| s.encoding.as_str()),
                    Some("jsonschema")
                );
                states.push(value);
            }
            "/delta/command" => commands.push(value),
            other => panic!("unexpected topic {other}"),
        }
    }
    (states, commands)
}

#[test]
fn a_killed_server_leaves_a_recording_that_reads_back() {
    let path = temp("killed.mcap");
    let mut server = Server::start_with(&["--record", path.to_str().expect("utf-8")]);
    std::thread::sleep(Duration::from_millis(500));
    let (status, _) = server.post("/api/jog", r#"{"dz": 0.001}"#);
    assert_eq!(status, 200);
    std::thread::sleep(Duration::from_millis(10_000));
    server.signal("KILL");
    server.wait_exit(Duration::from_secs(5)).expect("killed");

    let (states, commands) = read(&path);
    let seqs: Vec<u64> = states
        .iter()
        .map(|s| s["seq"].as_u64().expect("seq"))
        .collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "no gaps");
    let t = |s: &Value| s["t"].as_f64().expect("t");
    let span = t(states.last().expect("samples")) - t(&states[0]);
    assert!(span >= 9.0, "{span:.2} s recorded");
    assert!(
        states.len() as f64 >= 0.95 * span * 1000.0,
        "at the loop rate: {} samples in {span:.2} s",
        states.len()
    );
    assert!(
        states.iter().all(|s| s["t_ns"]
            .as_u64()
            .is_some_and(|t| t > 1_600_000_000_000_000_000)),
        "wall-clock stamps"
    );
    assert!(
        commands.iter().any(|c| c["command"]["type"] == "jog"),
        "the jog is recorded: {commands:?}"
    );
}

#[test]
fn sigterm_exits_within_2s_with_the_coils_unpowered() {
    let _machine = machine::alone();
    let path = temp("term.mcap");
    let mut server = Server::start_with(&["--record", path.to_str().expect("utf-8")]);
    std::thread::sleep(Duration::from_millis(1500));
    let mut client = connect(&server.ws_url());
    next(&mut client);
    assert!(
        server.state()["joints"][0]["current"]
            .as_f64()
            .expect("current")
            > 0.3,
        "holding home"
    );
    let start = Instant::now();
    server.signal("TERM");
    let status = server.wait_exit(Duration::from_secs(3)).expect("it exits");
    let took = start.elapsed();
    assert!(took < Duration::from_secs(2), "took {took:?}");
    assert!(status.success(), "{status}");

    // The client got a close frame.
    let closed = (0..200).any(|_| match client.read() {
        Ok(tungstenite::Message::Close(_)) | Err(_) => true,
        Ok(_) => false,
    });
    assert!(closed, "no close frame");
    // The recording is complete (it has its footer) and ends with the coils off.
    let bytes = std::fs::read(&path).expect("recording");
    let states: Vec<Value> = mcap::MessageStream::new(&bytes)
        .expect("a finished MCAP")
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/delta/state")
        .map(|m| serde_json::from_slice(&m.data).expect("json"))
        .collect();
    let last = states.last().expect("samples");
    assert_eq!(last["estop"], true, "{last}");
    for j in last["joints"].as_array().expect("joints") {
        assert_eq!(j["pwm"], 0, "{j}");
        assert!(j["current"].as_f64().expect("current").abs() < 0.1, "{j}");
    }
}

#[test]
fn record_on_demand_then_replay_with_pause_speed_and_seek() {
    let path = temp("demand.mcap");
    let server = Server::start();
    let start = format!(r#"{{"action": "start", "path": "{}"}}"#, path.display());
    let (status, reply) = server.post("/api/record", &start);
    assert_eq!(status, 200, "{reply}");
    let (status, _) = server.post("/api/record", &start);
    assert_eq!(status, 409, "one recording at a time");
    std::thread::sleep(Duration::from_millis(2500));
    let (status, reply) = server.post("/api/record", r#"{"action": "stop"}"#);
    assert_eq!(status, 200, "{reply}");
    let (status, _) = server.post(
        "/api/record",
        r#"{"action": "start", "path": "no-extension"}"#,
    );
    assert_eq!(status, 409);
    drop(server);

    let replay = Server::spawn(&[
        "replay",
        path.to_str().expect("utf-8"),
        "--addr",
        "127.0.0.1:0",
    ]);
    let mut client = connect(&replay.ws_url());
    let hello = next(&mut client);
    assert_eq!(hello["driver"], "replay");
    assert_eq!(
        next(&mut client)["type"],
        "state",
        "it streams like a live server"
    );
    let status = || replay.state()["replay"].clone();
    let first = status();
    let duration = first["duration"].as_f64().expect("duration");
    assert!((2.0..3.0).contains(&duration), "{first}");
    std::thread::sleep(Duration::from_millis(300));
    let playing = status()["position"].as_f64().expect("position");
    assert!(playing > 0.1, "it plays: {playing}");

    assert_eq!(replay.post("/api/replay", r#"{"action": "pause"}"#).0, 200);
    std::thread::sleep(Duration::from_millis(100));
    let a = status();
    std::thread::sleep(Duration::from_millis(200));
    let b = status();
    assert_eq!(a["position"], b["position"], "paused");
    assert_eq!(b["paused"], true);

    send(
        &mut client,
        r#"{"type": "replay", "action": "seek", "position": 2.0}"#,
    );
    send(
        &mut client,
        r#"{"type": "replay", "action": "play", "speed": 4.0}"#,
    );
    std::thread::sleep(Duration::from_millis(100));
    let c = status();
    assert_eq!(c["speed"], 4.0);
    assert!(c["position"].as_f64().expect("position") >= 2.0, "{c}");
    assert_eq!(
        replay
            .post("/api/replay", r#"{"action": "play", "speed": 100}"#)
            .0,
        422
    );

    let (status, reply) = replay.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 409, "a replay cannot move the robot: {reply}");
}
