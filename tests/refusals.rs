//! Every command, every way in, refused to those who may not give it: the real server off the
//! local-only address (127.0.0.2, so a token is in force), every command route of the router's
//! table (found by asking each guarded route, so a new one cannot be forgotten) and every
//! WebSocket message type (from the protocol's schema), tried without the token, from another
//! origin's page, and by a viewer while someone else holds control.

use std::collections::BTreeSet;

use delta_core::protocol::ClientMessage;
use serde_json::Value;

use crate::common::Server;
use crate::common::ws::{connect_with, next_of, send};

const TOKEN: &str = "t0ken-only-for-refusal-tests";

/// A body each command route accepts. A new command route needs one here: the test names it.
const BODIES: &[(&str, &str)] = &[
    ("/api/gains", r#"{"kp": 1.0}"#),
    ("/api/jog", r#"{"dx": 0.0005}"#),
    ("/api/target", r#"{"x": 0.0, "y": 0.0, "z": -0.2}"#),
    ("/api/push", r#"{"fx": 0.0}"#),
    ("/api/mode", r#"{"mode": "position"}"#),
    ("/api/compliance", r#"{"enabled": true}"#),
    ("/api/wall", r#"{"enabled": false}"#),
    ("/api/trajectory", r#"{"kind": "stop"}"#),
    ("/api/jog_velocity", r#"{"vx": 0.0}"#),
    ("/api/replay", r#"{"action": "pause"}"#),
    ("/api/home", ""),
    ("/api/estop", ""),
    ("/api/reset", ""),
    ("/api/release", ""),
    ("/api/claim", ""),
    ("/api/record", r#"{"action": "stop"}"#),
    ("/api/sim/fault", r#"{"kind": "recover"}"#),
    ("/api/faults", r#"{"kind": "link_stall"}"#),
];

/// Command routes taken with DELETE, and their WebSocket message.
const DELETES: &[(&str, &str)] = &[("/api/faults", "clear_faults")];

/// Command routes with no WebSocket message: recording is steered over HTTP only.
const REST_ONLY: &[&str] = &["/api/record"];

/// The command routes that are also WebSocket messages.
fn messages() -> impl Iterator<Item = &'static (&'static str, &'static str)> {
    BODIES
        .iter()
        .filter(|(route, _)| !REST_ONLY.contains(route))
}

/// Messages that command nothing: `traces` only changes what the sender's own stream carries.
const NOT_COMMANDS: &[&str] = &["traces"];

/// Every `"type"` the protocol's schema gives a client message.
fn message_types() -> BTreeSet<String> {
    fn walk(v: &Value, out: &mut BTreeSet<String>) {
        match v {
            Value::Object(map) => {
                if let Some(t) = map.get("properties").and_then(|p| p.get("type")) {
                    if let Some(c) = t.get("const").and_then(Value::as_str) {
                        out.insert(c.to_owned());
                    }
                    for e in t
                        .get("enum")
                        .and_then(Value::as_array)
                        .into_iter()
                        .flatten()
                    {
                        if let Some(e) = e.as_str() {
                            out.insert(e.to_owned());
                        }
                    }
                }
                map.values().for_each(|v| walk(v, out));
            }
            Value::Array(items) => items.iter().for_each(|v| walk(v, out)),
            _ => {}
        }
    }
    let schema = serde_json::to_value(schemars::schema_for!(ClientMessage)).expect("schema");
    let mut out = BTreeSet::new();
    walk(&schema, &mut out);
    out
}

/// The WebSocket message type of a POST command route: `/api/sim/fault` is `sim_fault`; injecting
/// a fault is `inject_fault` (its route's DELETE is `clear_faults`).
fn message_type(route: &str) -> String {
    match route {
        "/api/faults" => "inject_fault".to_owned(),
        _ => route.trim_start_matches("/api/").replace('/', "_"),
    }
}

/// The WebSocket message of a command route: `/api/sim/fault` is `{"type": "sim_fault", ...}`.
fn message(route: &str, body: &str) -> String {
    let kind = message_type(route);
    let mut value: Value = if body.is_empty() {
        serde_json::json!({})
    } else {
        serde_json::from_str(body).expect("a JSON body")
    };
    value["type"] = Value::String(kind);
    value.to_string()
}

#[test]
fn every_command_route_and_message_is_refused_without_the_right() {
    let server = Server::spawn(&["serve", "--addr", "127.0.0.2:0", "--token", TOKEN]);
    let bearer = format!("Bearer {TOKEN}");
    let with_token = [("authorization", bearer.as_str())];

    // The command routes, found in the router's table: those that take a POST (with the token and
    // a body no route parses, so nothing but the four bodiless commands runs).
    let found: BTreeSet<&str> = delta_server::router::guarded_paths()
        .into_iter()
        .filter(|p| !p.contains('{') && *p != "/api")
        .filter(|p| server.post_with(p, "not json", &with_token).0 != 405)
        .collect();
    let listed: BTreeSet<&str> = BODIES.iter().map(|(p, _)| *p).collect();
    assert_eq!(found, listed, "command routes vs the bodies of this test");
    let types = message_types();
    let expected: BTreeSet<String> = messages()
        .map(|(route, _)| message_type(route))
        .chain(DELETES.iter().map(|(_, t)| (*t).to_owned()))
        .chain(NOT_COMMANDS.iter().map(|t| (*t).to_owned()))
        .collect();
    assert_eq!(types, expected, "message types vs command routes");

    let mut open = Vec::new();
    // Without the token, and from another origin's page with it.
    for (route, body) in BODIES {
        let (status, reply) = server.post_with(route, body, &[]);
        if status != 401 {
            open.push(format!("POST {route} without the token: {status} {reply}"));
        }
        let evil = [
            ("authorization", bearer.as_str()),
            ("origin", "http://evil.example"),
        ];
        let (status, reply) = server.post_with(route, body, &evil);
        if status != 403 {
            open.push(format!(
                "POST {route} from another origin: {status} {reply}"
            ));
        }
    }
    for (route, _) in DELETES {
        let (status, reply) = server.delete_with(route, &[]);
        if status != 401 {
            open.push(format!(
                "DELETE {route} without the token: {status} {reply}"
            ));
        }
        let evil = [
            ("authorization", bearer.as_str()),
            ("origin", "http://evil.example"),
        ];
        let (status, reply) = server.delete_with(route, &evil);
        if status != 403 {
            open.push(format!(
                "DELETE {route} from another origin: {status} {reply}"
            ));
        }
    }
    // Over a WebSocket without the token (viewing needs none here), each message's error frame.
    let mut viewer = connect_with(&server.ws_url(), &[]).expect("a viewer's stream");
    let texts: Vec<String> = messages()
        .map(|(route, body)| message(route, body))
        .chain(DELETES.iter().map(|(_, t)| format!(r#"{{"type": "{t}"}}"#)))
        .collect();
    for text in &texts {
        send(&mut viewer, text);
        let reply = next_of(&mut viewer, "error");
        if !reply["message"]
            .as_str()
            .unwrap_or_default()
            .contains("token")
        {
            open.push(format!("{text} without the token: {reply}"));
        }
    }
    // A stream from another origin's page is not opened at all.
    match connect_with(&server.ws_url(), &[("origin", "http://evil.example")]) {
        Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 403),
        other => panic!("a stream from another origin: {:?}", other.map(|_| ())),
    }

    // A viewer with the token while an operator holds control: refused, but for the e-stop, which
    // a client on this machine may always press.
    let protocol = format!("delta-token.{TOKEN}");
    let mut operator = connect_with(&server.ws_url(), &[("sec-websocket-protocol", &protocol)])
        .expect("the operator's stream");
    send(&mut operator, r#"{"type": "claim", "name": "operator"}"#);
    assert_eq!(next_of(&mut operator, "ack")["command"], "claim");
    let mut bystander = connect_with(&server.ws_url(), &[("sec-websocket-protocol", &protocol)])
        .expect("a viewer's stream with the token");
    for (route, body) in BODIES {
        let (status, reply) = server.post_with(route, body, &with_token);
        let allowed = *route == "/api/estop";
        if allowed != (status == 200) || (!allowed && status != 403) {
            open.push(format!("POST {route} by a viewer: {status} {reply}"));
        }
        if REST_ONLY.contains(route) {
            continue;
        }
        send(&mut bystander, &message(route, body));
        let reply = next_of(&mut bystander, if allowed { "ack" } else { "error" });
        if !allowed
            && !reply["message"]
                .as_str()
                .is_some_and(|m| m.contains("operator") || m.contains("control"))
        {
            open.push(format!("{} by a viewer: {reply}", message(route, body)));
        }
    }
    for (route, kind) in DELETES {
        let (status, reply) = server.delete_with(route, &with_token);
        if status != 403 {
            open.push(format!("DELETE {route} by a viewer: {status} {reply}"));
        }
        send(&mut bystander, &format!(r#"{{"type": "{kind}"}}"#));
        let reply = next_of(&mut bystander, "error");
        if !reply["message"]
            .as_str()
            .is_some_and(|m| m.contains("operator") || m.contains("control"))
        {
            open.push(format!("{kind} by a viewer: {reply}"));
        }
    }
    assert!(open.is_empty(), "not refused:\n{}", open.join("\n"));
    // Nobody took control from the operator.
    let operator = &server.state()["operator"];
    assert!(operator.to_string().contains("operator"), "{operator}");
}
