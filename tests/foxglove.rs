//! `serve --foxglove ADDR`: the real server speaking the Foxglove WebSocket protocol, read as the
//! Foxglove app reads it (subprotocol `foxglove.sdk.v1`: `serverInfo`, `advertise`, `subscribe`,
//! then binary message-data frames), and its refusal of an address it could not guard.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use foxglove::Decode;
use foxglove::schemas::{Log, PoseInFrame, SceneUpdate};
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::stream::MaybeTlsStream;

use crate::common::ws::Socket;
use crate::common::{Server, TIMEOUT, run};

/// The subprotocol of the SDK's server (0.30 names it `foxglove.sdk.v1`; it also speaks
/// `foxglove.sdk.v1.1`, whose `advertise` refers to a schema table instead of carrying schemas).
const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// Each channel: topic → (message encoding, schema name, schema encoding).
const CHANNELS: [(&str, (&str, &str, &str)); 4] = [
    ("/delta/state", ("json", "delta.State", "jsonschema")),
    (
        "/delta/scene",
        ("protobuf", "foxglove.SceneUpdate", "protobuf"),
    ),
    (
        "/delta/ee",
        ("protobuf", "foxglove.PoseInFrame", "protobuf"),
    ),
    ("/delta/log", ("protobuf", "foxglove.Log", "protobuf")),
];

/// Starts the simulator with `--foxglove 127.0.0.1:0`; the server and the Foxglove address it
/// printed (`127.0.0.1:PORT`).
fn start() -> (Server, String) {
    let (server, lines) = Server::spawn_reading(
        &[
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--foxglove",
            "127.0.0.1:0",
        ],
        1,
    );
    let addr = lines[0]
        .strip_prefix("delta-server: foxglove on ws://")
        .unwrap_or_else(|| panic!("unexpected line: {:?}", lines[0]))
        .to_owned();
    (server, addr)
}

fn connect(addr: &str) -> Socket {
    let mut request = format!("ws://{addr}")
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "sec-websocket-protocol",
        HeaderValue::from_static(SUBPROTOCOL),
    );
    let (socket, response) = tungstenite::connect(request).expect("connect to Foxglove");
    assert_eq!(
        response.headers().get("sec-websocket-protocol"),
        Some(&HeaderValue::from_static(SUBPROTOCOL))
    );
    if let MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        // A read never blocks past the test's deadline.
        tcp.set_read_timeout(Some(TIMEOUT)).expect("timeout");
    }
    socket
}

/// One message data frame: subscription id, log time (ns), payload.
fn message_data(frame: &[u8]) -> Option<(u32, u64, &[u8])> {
    let (&opcode, rest) = frame.split_first()?;
    if opcode != 0x01 || rest.len() < 12 {
        return None;
    }
    let id = u32::from_le_bytes(rest[0..4].try_into().ok()?);
    let t = u64::from_le_bytes(rest[4..12].try_into().ok()?);
    Some((id, t, &rest[12..]))
}

/// A frame from the server: a text frame (JSON) or a binary one.
enum Frame<'a> {
    Json(&'a Value),
    Binary(&'a [u8]),
}

/// Frames until `done` has what it wants from a text (JSON) or binary frame; fails after
/// [`TIMEOUT`] saying `what` never came.
fn read_until(socket: &mut Socket, what: &str, mut done: impl FnMut(Frame<'_>) -> bool) {
    let deadline = Instant::now() + TIMEOUT;
    loop {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        let finished = match socket
            .read()
            .unwrap_or_else(|e| panic!("reading ({what}): {e}"))
        {
            Message::Text(text) => {
                let value: Value = serde_json::from_str(&text).expect("JSON");
                done(Frame::Json(&value))
            }
            Message::Binary(data) => done(Frame::Binary(&data)),
            _ => false,
        };
        if finished {
            return;
        }
    }
}

/// Reads `serverInfo` and the advertisements of our four channels; topic → channel id.
fn handshake(socket: &mut Socket) -> BTreeMap<String, u64> {
    let mut info = None;
    let mut ids = BTreeMap::new();
    read_until(socket, "serverInfo and the four channels", |frame| {
        let Frame::Json(message) = frame else {
            return false;
        };
        match message["op"].as_str() {
            Some("serverInfo") => info = Some(message.clone()),
            Some("advertise") => {
                for channel in message["channels"].as_array().expect("channels") {
                    let topic = channel["topic"].as_str().expect("topic");
                    let Some((_, (encoding, schema, schema_encoding))) =
                        CHANNELS.iter().find(|(t, _)| *t == topic)
                    else {
                        continue;
                    };
                    assert_eq!(channel["encoding"], *encoding, "{channel}");
                    assert_eq!(channel["schemaName"], *schema, "{channel}");
                    assert_eq!(channel["schemaEncoding"], *schema_encoding, "{channel}");
                    assert!(
                        !channel["schema"].as_str().unwrap_or_default().is_empty(),
                        "{topic} has no schema"
                    );
                    if *schema_encoding == "jsonschema" {
                        // Foxglove follows no `$ref`: the SDK inlines every definition.
                        let text = channel["schema"].as_str().unwrap_or_default();
                        assert!(!text.contains("$ref"), "{topic}'s schema has a $ref");
                    }
                    ids.insert(topic.to_owned(), channel["id"].as_u64().expect("id"));
                }
            }
            _ => {}
        }
        info.is_some() && ids.len() == CHANNELS.len()
    });
    let info = info.expect("serverInfo");
    assert!(
        info["name"]
            .as_str()
            .is_some_and(|n| n.starts_with("delta-server")),
        "{info}"
    );
    ids
}

fn subscribe(socket: &mut Socket, subscriptions: &[(u32, u64)]) {
    let list: Vec<Value> = subscriptions
        .iter()
        .map(|(id, channel)| json!({"id": id, "channelId": channel}))
        .collect();
    let message = json!({"op": "subscribe", "subscriptions": list});
    socket
        .send(Message::text(message.to_string()))
        .expect("subscribe");
}

/// Closes `socket` as a client should, reading until the server's close frame comes back.
fn close(mut socket: Socket) {
    socket.close(None).expect("close");
    read_to_end(&mut socket);
}

/// Reads until the connection ends, as it must within [`TIMEOUT`].
fn read_to_end(socket: &mut Socket) {
    let deadline = Instant::now() + TIMEOUT;
    while socket.read().is_ok() {
        assert!(Instant::now() < deadline, "the connection stayed open");
    }
}

#[test]
fn foxglove_serves_the_state_scene_and_pose() {
    let (mut server, addr) = start();
    let mut socket = connect(&addr);
    let ids = handshake(&mut socket);
    subscribe(
        &mut socket,
        &[
            (1, ids["/delta/state"]),
            (2, ids["/delta/scene"]),
            (3, ids["/delta/ee"]),
        ],
    );
    let mut seen = BTreeSet::new();
    read_until(&mut socket, "a state, a scene and a pose", |frame| {
        let Frame::Binary(data) = frame else {
            return false;
        };
        let Some((id, t, payload)) = message_data(data) else {
            return false;
        };
        assert!(t > 0, "a log time");
        match id {
            1 => {
                let state: Value = serde_json::from_slice(payload).expect("state JSON");
                let joints = state["joints"].as_array().expect("joints");
                assert_eq!(joints.len(), 3);
                for j in joints {
                    let theta = j["theta"].as_f64().expect("theta");
                    assert!(theta.is_finite(), "{state}");
                    assert!(j["current"].as_f64().is_some_and(f64::is_finite));
                    assert!(j["current_expected"].as_f64().is_some_and(f64::is_finite));
                }
                assert_eq!(state["mode"], "position");
            }
            2 => {
                let scene = SceneUpdate::decode(payload).expect("SceneUpdate");
                let entities: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
                assert_eq!(
                    entities,
                    [
                        "base", "leg0", "leg1", "leg2", "platform", "target", "force"
                    ]
                );
                for leg in &scene.entities[1..4] {
                    // Upper arm and forearm, both of finite points in frame `base`.
                    assert_eq!(leg.lines.len(), 2, "{leg:?}");
                    assert_eq!(leg.frame_id, "base");
                    for p in leg.lines.iter().flat_map(|l| &l.points) {
                        assert!(p.x.is_finite() && p.y.is_finite() && p.z.is_finite());
                    }
                }
            }
            3 => {
                let pose = PoseInFrame::decode(payload).expect("PoseInFrame");
                assert_eq!(pose.frame_id, "base");
                let p = pose.pose.and_then(|p| p.position).expect("position");
                // The platform at home: above the base (+Z), tens of centimetres at most.
                assert!(p.z > 0.0 && p.z < 1.0, "{p:?}");
            }
            other => panic!("a message for subscription {other}"),
        }
        seen.insert(id);
        seen.len() == 3
    });
    // Shutdown takes the Foxglove clients with it, within the usual two seconds.
    let start = Instant::now();
    server.signal("TERM");
    let status = server.wait_exit(Duration::from_secs(3));
    let took = start.elapsed();
    assert!(took < Duration::from_secs(2), "took {took:?}");
    assert!(status.success(), "{status}");
    read_to_end(&mut socket);
}

#[test]
fn foxglove_scene_goes_at_most_60_hz() {
    let (_server, addr) = start();
    let mut socket = connect(&addr);
    let ids = handshake(&mut socket);
    subscribe(&mut socket, &[(4, ids["/delta/scene"])]);
    // Log times are the samples' `t_ns`: the loop's clock, whatever the socket's delays.
    let mut times = Vec::new();
    read_until(&mut socket, "31 scenes", |frame| {
        if let Frame::Binary(data) = frame
            && let Some((4, t, _)) = message_data(data)
        {
            times.push(t);
        }
        times.len() == 31
    });
    let mean_s = (times[30] - times[0]) as f64 / 30.0 / 1e9;
    // 1/60 s on average; a little slack for the first one, which may come a wake-up early.
    assert!(mean_s > 0.95 / 60.0, "{:.1} Hz", 1.0 / mean_s);
    close(socket);
}

#[test]
fn foxglove_answers_the_old_subprotocol_name_400() {
    // `foxglove.websocket.v1` is the protocol's name before the SDK's 0.30 server renamed it.
    let (_server, addr) = start();
    let mut request = format!("ws://{addr}")
        .into_client_request()
        .expect("request");
    request.headers_mut().insert(
        "sec-websocket-protocol",
        HeaderValue::from_static("foxglove.websocket.v1"),
    );
    match tungstenite::connect(request) {
        Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 400),
        Err(other) => panic!("refused otherwise: {other}"),
        Ok(_) => panic!("accepted the old subprotocol name"),
    }
}

#[test]
fn foxglove_logs_the_estop() {
    let (server, addr) = start();
    let mut socket = connect(&addr);
    let ids = handshake(&mut socket);
    subscribe(&mut socket, &[(7, ids["/delta/log"])]);
    // The log says what changes; a client connecting later hears of the next change. The e-stop is
    // latched only once the subscription is in: a `subscribe` is answered by nothing, so the state
    // channel's first message says it is in.
    subscribe(&mut socket, &[(8, ids["/delta/state"])]);
    read_until(
        &mut socket,
        "the first state",
        |frame| matches!(frame, Frame::Binary(data) if message_data(data).is_some_and(|(id, _, _)| id == 8)),
    );
    let (status, _) = server.post("/api/estop", "");
    assert_eq!(status, 200);
    read_until(&mut socket, "the e-stop in /delta/log", |frame| {
        let Frame::Binary(data) = frame else {
            return false;
        };
        let Some((7, _, payload)) = message_data(data) else {
            return false;
        };
        let log = Log::decode(payload).expect("Log");
        log.message.contains("e-stop latched")
    });
    close(socket);
}

#[test]
fn foxglove_off_loopback_is_refused_saying_why() {
    let output = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--foxglove",
        "0.0.0.0:8765",
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("loopback"), "{stderr}");
    assert!(stderr.contains("token"), "{stderr}");
}

#[test]
fn foxglove_with_private_is_refused_saying_why() {
    let output = run(&[
        "serve",
        "--addr",
        "127.0.0.1:0",
        "--private",
        "--foxglove",
        "127.0.0.1:0",
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("--private"), "{stderr}");
}
