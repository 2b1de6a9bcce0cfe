//! Recording to MCAP and replaying it, and shutting down safely, with the real server binary.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::ws::{Socket, connect, next, next_of, send};
use crate::common::{Server, TIMEOUT, holds_for, loop_time, machine, seq, wait_for, wait_until};
use foxglove::Decode;
use foxglove::schemas::{PoseInFrame, SceneUpdate};
use serde_json::Value;

fn temp(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("delta-{}-{name}", std::process::id()));
    let _ = std::fs::remove_file(&path);
    path
}

/// Every message of a recording (a file cut short reads up to where it ends), by topic.
fn read(path: &Path) -> (Vec<Value>, Vec<Value>) {
    read_so_far(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// What a recording being written holds so far, or why it cannot be read yet.
fn read_so_far(path: &Path) -> Result<(Vec<Value>, Vec<Value>), String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let stream =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| e.to_string())?;
    let (mut states, mut commands) = (Vec::new(), Vec::new());
    for message in stream {
        let Ok(message) = message else { break };
        // The robot drawn, in Foxglove's protobuf schemas: `foxglove_channels` reads them.
        if ["/delta/scene", "/delta/ee"].contains(&message.channel.topic.as_str()) {
            continue;
        }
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
    Ok((states, commands))
}

/// A finished recording's Foxglove channels: the scenes (decoded) and poses, with the loop times
/// of the states, after checking each channel's schema and encoding.
fn foxglove_channels(path: &Path) -> (Vec<SceneUpdate>, Vec<PoseInFrame>) {
    let bytes = std::fs::read(path).expect("read");
    let (mut scenes, mut poses) = (Vec::new(), Vec::new());
    for message in mcap::MessageStream::new(&bytes).expect("a finished MCAP file") {
        let message = message.expect("a message");
        let schema = message
            .channel
            .schema
            .as_ref()
            .map(|s| (s.name.as_str(), s.encoding.as_str()));
        match message.channel.topic.as_str() {
            "/delta/scene" => {
                assert_eq!(schema, Some(("foxglove.SceneUpdate", "protobuf")));
                assert_eq!(message.channel.message_encoding, "protobuf");
                scenes.push(SceneUpdate::decode(&message.data[..]).expect("a SceneUpdate"));
            }
            "/delta/ee" => {
                assert_eq!(schema, Some(("foxglove.PoseInFrame", "protobuf")));
                poses.push(PoseInFrame::decode(&message.data[..]).expect("a PoseInFrame"));
            }
            _ => {}
        }
    }
    (scenes, poses)
}

/// The robot description a recording carries: the attachment's TOML (with its media type) and the
/// metadata record's, each where found among the top-level records.
fn robot_in(path: &Path) -> (Option<(String, String)>, Option<String>) {
    use mcap::records::Record;
    let bytes = std::fs::read(path).expect("read");
    let records = mcap::read::LinearReader::new_with_options(
        &bytes,
        mcap::read::Options::IgnoreEndMagic.into(),
    )
    .expect("an MCAP file");
    let (mut attachment, mut metadata) = (None, None);
    for record in records.map_while(Result::ok) {
        match record {
            Record::Attachment { header, data, .. } if header.name == "robot.toml" => {
                let text = String::from_utf8(data.into_owned()).expect("utf-8");
                attachment = Some((header.media_type, text));
            }
            Record::Metadata(m) if m.name == "delta.robot" => {
                metadata = m.metadata.get("toml").cloned();
            }
            _ => {}
        }
    }
    (attachment, metadata)
}

/// `delta-server replay` of the recording at `path`, a WebSocket client on it, and the hello it
/// got, whose driver is checked to be the replay.
fn replay(path: &Path) -> (Server, Socket, Value) {
    let replay = Server::spawn(&[
        "replay",
        path.to_str().expect("utf-8"),
        "--addr",
        "127.0.0.1:0",
    ]);
    let mut client = connect(&replay.ws_url());
    let hello = next(&mut client);
    assert_eq!(hello["driver"], "replay");
    (replay, client, hello)
}

/// The loop's period, s.
const PERIOD: f64 = 1e-3;

/// Checks what a recording of loop samples must be on any machine: one sample for every cycle,
/// in order, each a whole number of periods after the last by the loop's clock (a cycle skipped
/// on a busy machine is no sample, and the next one's time covers it), stamped with the wall clock.
fn assert_every_cycle(states: &[Value]) {
    assert!(!states.is_empty(), "no samples");
    for w in states.windows(2) {
        assert_eq!(seq(&w[1]), seq(&w[0]) + 1, "a gap in the samples");
        let periods = (loop_time(&w[1]) - loop_time(&w[0])) / PERIOD;
        assert!(
            periods > 0.5 && (periods - periods.round()).abs() < 1e-3,
            "samples {} and {} are {periods} periods apart",
            seq(&w[0]),
            seq(&w[1])
        );
    }
    assert!(
        states.iter().all(|s| s["t_ns"]
            .as_u64()
            .is_some_and(|t| t > 1_600_000_000_000_000_000)),
        "wall-clock stamps"
    );
}

#[test]
fn a_killed_server_leaves_a_recording_that_reads_back() {
    let path = temp("killed.mcap");
    let mut server = Server::start_with(&["--record", path.to_str().expect("utf-8")]);
    let (status, _) = server.post("/api/jog", r#"{"dz": 0.001}"#);
    assert_eq!(status, 200);
    // The jog on disk, then 1.5 s more by the robot's clock (three of the recorder's 500 ms
    // flushes), killed at a moment that has nothing to do with when the recorder last flushed.
    wait_for(TIMEOUT, "the jog recorded on disk", || {
        let (_, commands) = read_so_far(&path)?;
        if commands.iter().any(|c| c["command"]["type"] == "jog") {
            Ok(())
        } else {
            Err(format!("{} commands", commands.len()))
        }
    });
    server.wait_loop_time(loop_time(&server.state()) + 1.5);
    let before_kill = server.state();
    server.signal("KILL");
    server.wait_exit(Duration::from_secs(5));

    let (states, commands) = read(&path);
    assert_every_cycle(&states);
    // From the start, and up to within a second of the kill (what was flushed, at least every
    // 500 ms), by the loop's own clock.
    let first = loop_time(&states[0]);
    let last = loop_time(&states[states.len() - 1]);
    assert!(
        first < 1.0,
        "the recording starts {first:.3} s into the run"
    );
    assert!(
        last >= loop_time(&before_kill) - 1.0,
        "the recording ends at {last:.3} s, the loop was at {:.3} s when killed",
        loop_time(&before_kill)
    );
    assert!(
        commands.iter().any(|c| c["command"]["type"] == "jog"),
        "the jog is recorded: {commands:?}"
    );
    // Written before any message, the robot is in a file cut short too.
    let (attachment, metadata) = robot_in(&path);
    let (media_type, toml) = attachment.expect("the robot.toml attachment");
    assert_eq!(media_type, "application/toml");
    assert!(toml.contains("name = \"vca-delta\""), "{toml}");
    assert_eq!(metadata.as_deref(), Some(toml.as_str()));
}

/// A recording of the haptic robot replays as that robot: the replay's hello carries the
/// description that was recorded, not the default one.
#[test]
fn a_recording_replays_the_robot_it_was_made_with() {
    let path = temp("haptic.mcap");
    let server = Server::start_with(&[
        "--robot",
        "haptic-delta",
        "--record",
        path.to_str().expect("utf-8"),
    ]);
    let recorded = server.get("/api/robot");
    // States on disk (the recorder flushes every 500 ms), then the server goes.
    wait_for(TIMEOUT, "states recorded on disk", || {
        let (states, _) = read_so_far(&path)?;
        if states.is_empty() {
            Err(String::from("no states yet"))
        } else {
            Ok(())
        }
    });
    drop(server);
    let (attachment, _) = robot_in(&path);
    let (_, toml) = attachment.expect("the robot.toml attachment");
    assert!(toml.contains("name = \"haptic-delta\""), "{toml}");

    let (replay, _client, hello) = replay(&path);
    assert_eq!(hello["robot"]["name"], "haptic-delta", "{}", hello["robot"]);
    let (status, body) = replay.get("/api/robot");
    assert_eq!(status, 200);
    assert_eq!(body, recorded.1, "the replay's robot is the recorded one");
}

#[test]
fn sigterm_exits_within_2s_with_the_coils_unpowered() {
    let _machine = machine::heavy();
    let path = temp("term.mcap");
    let mut server = Server::start_with(&["--record", path.to_str().expect("utf-8")]);
    let holding = server.wait_settled(0.2e-3, Duration::from_secs(10));
    assert!(
        holding["joints"][0]["current"].as_f64().expect("current") > 0.3,
        "holding home: {holding}"
    );
    let mut client = connect(&server.ws_url());
    assert_eq!(next(&mut client)["type"], "hello");
    let start = Instant::now();
    server.signal("TERM");
    let status = server.wait_exit(Duration::from_secs(3));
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
    let before_start = loop_time(&server.state());
    let (status, reply) = server.post("/api/record", &start);
    assert_eq!(status, 200, "{reply}");
    let started = loop_time(&server.state());
    let (status, _) = server.post("/api/record", &start);
    assert_eq!(status, 409, "one recording at a time");
    // 2.5 s of the robot's time.
    server.wait_loop_time(started + 2.5);
    let (status, reply) = server.post("/api/record", r#"{"action": "stop"}"#);
    assert_eq!(status, 200, "{reply}");
    let stopped = loop_time(&server.state());
    let (status, _) = server.post(
        "/api/record",
        r#"{"action": "start", "path": "no-extension"}"#,
    );
    assert_eq!(status, 409);
    drop(server);

    // Foxglove draws it with its own panels: the robot at 60 Hz of the loop's time, each scene
    // the base, three legs, platform, target and push.
    let (states, _) = read(&path);
    let span = loop_time(&states[states.len() - 1]) - loop_time(&states[0]);
    let (scenes, poses) = foxglove_channels(&path);
    assert!(
        (scenes.len() as f64) <= 60.0 * span + 2.0 && (scenes.len() as f64) >= 55.0 * span,
        "{} scenes in {span:.3} s of samples",
        scenes.len()
    );
    assert_eq!(poses.len(), scenes.len());
    let ids: Vec<&str> = scenes[0].entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "base", "leg0", "leg1", "leg2", "platform", "target", "force"
        ]
    );
    let z = poses[poses.len() - 1]
        .pose
        .as_ref()
        .and_then(|p| p.position.as_ref())
        .map(|p| p.z);
    assert!(
        z.is_some_and(|z| z > 0.1 && z < 0.25),
        "the end-effector's z: {z:?} m"
    );

    let (replay, mut client, _) = replay(&path);
    assert_eq!(
        next(&mut client)["type"],
        "state",
        "it streams like a live server"
    );
    let status = || replay.state()["replay"].clone();
    let position = |s: &Value| s["position"].as_f64().expect("position");
    let first = status();
    // The recording spans from its start to its stop, by the loop's clock, give or take the
    // recorder's 5 ms polls (0.1 s allowed for a recorder thread a busy machine holds back).
    let duration = first["duration"].as_f64().expect("duration");
    assert!(
        duration >= 2.5 - 0.1 && duration <= stopped - before_start + 0.1,
        "{duration:.3} s recorded between loop times {before_start:.3} s and {stopped:.3} s"
    );
    wait_until(TIMEOUT, "the replay to play on", || {
        position(&status()) > 0.1
    });

    assert_eq!(replay.post("/api/replay", r#"{"action": "pause"}"#).0, 200);
    let paused = wait_for(TIMEOUT, "the replay to pause", || {
        let s = status();
        if s["paused"] == true { Ok(s) } else { Err(s) }
    });
    holds_for(
        Duration::from_millis(300),
        "a paused replay stays put",
        || status()["position"] == paused["position"],
    );

    send(
        &mut client,
        r#"{"type": "replay", "action": "seek", "position": 2.0}"#,
    );
    next_of(&mut client, "ack");
    send(
        &mut client,
        r#"{"type": "replay", "action": "play", "speed": 4.0}"#,
    );
    next_of(&mut client, "ack");
    wait_for(TIMEOUT, "the seek and the 4x play to take", || {
        let s = status();
        if s["speed"] == 4.0 && s["paused"] == false && position(&s) >= 2.0 {
            Ok(s)
        } else {
            Err(s)
        }
    });
    assert_eq!(
        replay
            .post("/api/replay", r#"{"action": "play", "speed": 100}"#)
            .0,
        422
    );

    let (status, reply) = replay.post("/api/jog", r#"{"dx": 0.001}"#);
    assert_eq!(status, 409, "a replay cannot move the robot: {reply}");
}

/// Defect 6: `POST /api/sim/fault` used to go to the loop beside the command path, unrecorded. It
/// is a command like the others now: acknowledged the same way and written to the recording.
#[test]
fn a_simulated_fault_is_a_recorded_command() {
    let path = temp("sim-fault.mcap");
    let server = Server::start_with(&["--record", path.to_str().expect("utf-8")]);
    for kind in ["stall", "recover"] {
        let (status, reply) = server.post("/api/sim/fault", &format!(r#"{{"kind": "{kind}"}}"#));
        assert_eq!(status, 200, "{reply}");
    }
    // A bad kind is refused by the same path, and not recorded.
    let (status, reply) = server.post("/api/sim/fault", r#"{"kind": "melt"}"#);
    assert_eq!(status, 422, "{reply}");
    assert!(reply.to_string().contains("melt"), "says why: {reply}");
    let faults = wait_for(TIMEOUT, "both faults recorded on disk", || {
        let (_, commands) = read_so_far(&path)?;
        let faults: Vec<Value> = commands
            .into_iter()
            .filter(|c| c["command"]["type"] == "sim_fault")
            .collect();
        if faults.len() >= 2 {
            Ok(faults)
        } else {
            Err(format!("{} sim_fault commands", faults.len()))
        }
    });
    let kinds: Vec<&str> = faults
        .iter()
        .filter_map(|c| c["command"]["kind"].as_str())
        .collect();
    assert_eq!(kinds, ["stall", "recover"], "{faults:?}");
    assert!(
        faults
            .iter()
            .all(|c| c["client"].as_str().is_some_and(|n| !n.is_empty())),
        "each names its client: {faults:?}"
    );
}
