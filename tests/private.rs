//! Secrets stay secret, with the real server binary on 127.0.0.2 (off the local-only address, so a
//! token is in force): a `--private` server answers nothing but its page and bundle without the
//! token, and a recording names who sent each command without holding a lease or the token.

use std::path::PathBuf;

use crate::common::Server;
use crate::common::ws::{connect_with, next};
use serde_json::Value;

const TOKEN: &str = "t0ken-only-for-tests";
/// In the page and the bundle file of the test's web directory.
const PAGE: &str = "<!doctype html><title>private test page</title>";
const BUNDLE: &str = "console.log('private test bundle');";

fn temp(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("delta-private-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&path);
    let _ = std::fs::remove_file(&path);
    path
}

/// A web directory with a page and one bundle file, as `cargo xtask web` leaves `web/dist/`.
fn web_dir() -> PathBuf {
    let dir = temp("web");
    std::fs::create_dir_all(&dir).expect("web dir");
    std::fs::write(dir.join("index.html"), PAGE).expect("page");
    std::fs::write(dir.join("delta_app.js"), BUNDLE).expect("bundle");
    dir
}

/// A route of the router's table as a path to request (`{*rest}` is any path below it).
fn concrete(route: &str) -> String {
    route.replace("{*rest}", "no-such-endpoint")
}

#[test]
fn a_private_server_answers_only_its_page_without_the_token() {
    let web = web_dir();
    let server = Server::spawn(&[
        "serve",
        "--addr",
        "127.0.0.2:0",
        "--private",
        "--token",
        TOKEN,
        "--token-lockout-s",
        "1",
        "--web-dir",
        web.to_str().expect("utf-8"),
    ]);
    assert_eq!(server.token.as_deref(), Some(TOKEN));
    let routes = delta_server::router::guarded_paths();
    for expected in ["/api/state", "/api/metrics", "/metrics", "/ws", "/api/jog"] {
        assert!(routes.contains(&expected), "{expected} in {routes:?}");
    }
    let bearer = format!("Bearer {TOKEN}");
    let with_token = [("authorization", bearer.as_str())];
    let wrong = [("authorization", "Bearer not-the-token")];
    // Every door is tried before judging, so a failure lists all the open ones. After five wrong
    // tokens this peer is locked out (security.rs): 429 is a refusal too.
    let mut open = Vec::new();
    for route in &routes {
        let path = concrete(route);
        for (who, headers) in [("no token", &[][..]), ("a wrong token", &wrong[..])] {
            let (status, body) = server.get_with(&path, headers);
            if status != 401 && status != 429 {
                open.push(format!("GET {path} with {who}: {status} {body:.80}"));
            }
            let (status, body) = server.post_with(&path, "", headers);
            if status != 401 && status != 429 {
                open.push(format!("POST {path} with {who}: {status} {body}"));
            }
        }
    }
    assert!(
        open.is_empty(),
        "open without the token:\n{}",
        open.join("\n")
    );
    // The 1 s lock-out the wrong tokens started ends.
    crate::common::wait_for(
        crate::common::TIMEOUT,
        "the lock-out to end",
        || match server.get_with("/api/state", &with_token).0 {
            429 => Err(429),
            _ => Ok(()),
        },
    );
    let mut refused = Vec::new();
    for route in &routes {
        let path = concrete(route);
        let (status, body) = server.get_with(&path, &with_token);
        if status == 401 {
            refused.push(format!("GET {path}: {body}"));
        }
        let (status, body) = server.post_with(&path, "", &with_token);
        if status == 401 {
            refused.push(format!("POST {path}: {body}"));
        }
    }
    assert!(
        refused.is_empty(),
        "refused with the token:\n{}",
        refused.join("\n")
    );
    // The metrics answer with the token (the routes of defect 4, by name).
    for path in ["/api/metrics", "/metrics"] {
        assert_eq!(server.get_with(path, &with_token).0, 200, "{path}");
    }

    // The stream: the upgrade is refused without the token, and streams with it.
    match connect_with(&server.ws_url(), &[]) {
        Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 401),
        other => panic!("a stream without the token: {other:?}"),
    }
    let protocol = format!("delta-token.{TOKEN}");
    let mut socket = connect_with(&server.ws_url(), &[("sec-websocket-protocol", &protocol)])
        .expect("a stream with the token");
    assert_eq!(next(&mut socket)["type"], "hello");

    // Public: the page, its bundle, and the landing that keeps the token in a cookie.
    let (status, body) = server.get("/");
    assert_eq!((status, body.as_str()), (200, PAGE));
    let (status, body) = server.get("/delta_app.js");
    assert_eq!((status, body.as_str()), (200, BUNDLE));
    let (status, _) = server.get_with(&format!("/?token={TOKEN}"), &[]);
    assert!(status == 200 || status == 303, "{status}");
    let _ = std::fs::remove_dir_all(web);
}

/// Whether `needle` occurs in `haystack`.
fn holds(haystack: &[u8], needle: &str) -> bool {
    haystack
        .windows(needle.len())
        .any(|w| w == needle.as_bytes())
}

#[test]
fn a_recording_names_the_operator_and_holds_no_lease_or_token() {
    let server = Server::spawn(&["serve", "--addr", "127.0.0.2:0", "--token", TOKEN]);
    let bearer = format!("Bearer {TOKEN}");
    let (status, reply) = server.post_with(
        "/api/claim",
        r#"{"name": "bench script"}"#,
        &[("authorization", &bearer)],
    );
    assert_eq!(status, 200, "{reply}");
    let lease = reply["lease"].as_str().expect("a lease").to_owned();
    assert!(lease.len() >= 16, "{lease}");
    let as_operator = [
        ("authorization", bearer.as_str()),
        ("x-delta-lease", lease.as_str()),
    ];

    let path = temp("secrets.mcap");
    let start = serde_json::json!({"action": "start", "path": path}).to_string();
    let (status, reply) = server.post_with("/api/record", &start, &as_operator);
    assert_eq!(status, 200, "{reply}");
    let commands = [
        ("/api/jog", r#"{"dx": 0.0005}"#),
        ("/api/jog", r#"{"dy": -0.0005}"#),
        ("/api/push", r#"{"fx": 0.1}"#),
        ("/api/push", r#"{"fx": 0.0}"#),
        ("/api/home", ""),
    ];
    for (route, body) in commands {
        let (status, reply) = server.post_with(route, body, &as_operator);
        assert_eq!(status, 200, "{route} {body}: {reply}");
    }
    let (status, reply) = server.post_with("/api/record", r#"{"action": "stop"}"#, &as_operator);
    assert_eq!(status, 200, "{reply}");

    let bytes = std::fs::read(&path).expect("the recording");
    for secret in [lease.as_str(), TOKEN] {
        assert!(!holds(&bytes, secret), "the file's bytes hold {secret}");
    }
    let mut recorded = Vec::new();
    for message in mcap::MessageStream::new(&bytes).expect("an MCAP file") {
        let message = message.expect("a message");
        for secret in [lease.as_str(), TOKEN] {
            assert!(
                !holds(&message.data, secret),
                "{} holds {secret}: {}",
                message.channel.topic,
                String::from_utf8_lossy(&message.data)
            );
        }
        if message.channel.topic == "/delta/command" {
            let record: Value = serde_json::from_slice(&message.data).expect("JSON");
            recorded.push(record);
        }
    }
    assert_eq!(recorded.len(), commands.len(), "{recorded:#?}");
    for record in &recorded {
        assert_eq!(record["client"], "bench script", "{record}");
    }
    let _ = std::fs::remove_file(path);
}
