//! The server under attack, the real binary on loopback: static files never leave the web
//! directory, wrong tokens lock a peer out, a request whose headers never end is closed, the
//! connection cap holds, and an oversized WebSocket message closes that connection only.

use std::io::{Read, Write};
use std::net::IpAddr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use tungstenite::Message;
use tungstenite::protocol::frame::coding::CloseCode;

use crate::common::raw::{self, addr};
use crate::common::ws::{connect, connect_with, next, next_of, next_state_where, send};
use crate::common::{Server, TIMEOUT, wait::poll_for};

const TOKEN: &str = "t0ken-only-for-security-tests";
const BUNDLE: &str = "console.log('security test bundle');";

fn temp(name: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("delta-security-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&path);
    std::fs::create_dir_all(&path).expect("temp dir");
    path
}

fn contains(haystack: &[u8], needle: &str) -> bool {
    haystack
        .windows(needle.len())
        .any(|w| w == needle.as_bytes())
}

#[test]
fn static_files_never_leave_the_web_directory() {
    let root = temp("traversal");
    let secret_text = format!("SECRET-{}-not-for-the-web", std::process::id());
    let secret = root.join("secret.txt");
    std::fs::write(&secret, &secret_text).expect("secret");
    let dist = root.join("dist");
    std::fs::create_dir_all(dist.join("sub")).expect("dist");
    std::fs::write(dist.join("index.html"), "<!doctype html><title>t</title>").expect("page");
    std::fs::write(dist.join("delta_app.js"), BUNDLE).expect("bundle");
    // Links out of the directory, and one inside it, which is fine.
    std::os::unix::fs::symlink(&secret, dist.join("leak.txt")).expect("symlink");
    std::os::unix::fs::symlink(&root, dist.join("out")).expect("symlink");
    std::os::unix::fs::symlink("../../secret.txt", dist.join("sub/up.txt")).expect("symlink");
    std::os::unix::fs::symlink("delta_app.js", dist.join("inside.js")).expect("symlink");
    let server = Server::start_with(&["--web-dir", dist.to_str().expect("utf-8")]);
    let to = addr(&server.base);

    // The test can fail: the bundle, and a link that stays inside, are served.
    for path in ["/delta_app.js", "/inside.js", "/./delta_app.js"] {
        let reply = raw::request(None, to, "GET", path, &[]);
        assert_eq!(reply.status, 200, "{path}: {}", reply.head);
        assert_eq!(reply.body, BUNDLE.as_bytes(), "{path}");
    }

    let absolute = secret.to_str().expect("utf-8").to_owned();
    let encoded = absolute.replace('/', "%2f");
    let targets = [
        "/../secret.txt".to_owned(),
        "/../../../../../../etc/passwd".to_owned(),
        "/sub/../../secret.txt".to_owned(),
        "/./../secret.txt".to_owned(),
        "/%2e%2e/secret.txt".to_owned(),
        "/%2E%2E/secret.txt".to_owned(),
        "/.%2e/secret.txt".to_owned(),
        "/%2e%2e%2fsecret.txt".to_owned(),
        "/..%2fsecret.txt".to_owned(),
        "/sub%2f..%2f..%2fsecret.txt".to_owned(),
        "/%252e%252e/secret.txt".to_owned(),
        "/..%5csecret.txt".to_owned(),
        "/..\\secret.txt".to_owned(),
        "/sub\\..\\..\\secret.txt".to_owned(),
        absolute.clone(),
        format!("/{absolute}"),
        format!("/{encoded}"),
        "/%2fetc%2fpasswd".to_owned(),
        "//etc/passwd".to_owned(),
        "/leak.txt".to_owned(),
        "/out/secret.txt".to_owned(),
        "/out/dist/../secret.txt".to_owned(),
        "/sub/up.txt".to_owned(),
        "/out/".to_owned(),
    ];
    let mut leaked = Vec::new();
    for target in &targets {
        let reply = raw::request(None, to, "GET", target, &[]);
        if !(400..500).contains(&reply.status)
            || contains(&reply.body, &secret_text)
            || contains(&reply.body, "root:")
        {
            leaked.push(format!(
                "GET {target}: {} {}",
                reply.status,
                String::from_utf8_lossy(&reply.body)
                    .chars()
                    .take(80)
                    .collect::<String>()
            ));
        }
    }
    assert!(leaked.is_empty(), "not refused:\n{}", leaked.join("\n"));
    let _ = std::fs::remove_dir_all(root);
}

fn peer(ip: &str) -> Option<IpAddr> {
    Some(ip.parse().expect("ip"))
}

#[test]
fn wrong_tokens_lock_the_peer_out_of_every_route_for_a_while() {
    let server = Server::spawn(&[
        "serve",
        "--addr",
        "127.0.0.2:0",
        "--token",
        TOKEN,
        "--token-lockout-s",
        "3",
    ]);
    let to = addr(&server.base);
    let bearer = format!("Bearer {TOKEN}");
    let right = [("authorization", bearer.as_str())];
    let wrong = [("authorization", "Bearer not-the-token")];
    // The clients of this test connect from 127.0.0.1 (the kernel's choice for 127.0.0.2), the
    // other peer from 127.0.0.3.
    let me = peer("127.0.0.1");
    let other = peer("127.0.0.3");
    assert_eq!(
        raw::request(me, to, "POST", "/api/home", &right).status,
        200
    );
    // Four wrong tokens on the REST API, one as a WebSocket subprotocol: each is refused as a wrong
    // token is (401), or, the upgrade of a public server's stream, let through unauthorised.
    for path in ["/api/home", "/api/jog", "/api/estop", "/api/no-such-route"] {
        let reply = raw::request(me, to, "POST", path, &wrong);
        assert_eq!(reply.status, 401, "{path}: {}", reply.head);
    }
    let _ = connect_with(
        &server.ws_url(),
        &[("sec-websocket-protocol", "delta-token.not-the-token")],
    );
    // Locked out now: every route, the right token included, the page and the stream too.
    let locked_at = Instant::now();
    for (method, path, headers) in [
        ("POST", "/api/home", &right[..]),
        ("GET", "/api/state", &right[..]),
        ("GET", "/api/state", &[][..]),
        ("GET", "/", &[][..]),
        ("GET", "/metrics", &right[..]),
    ] {
        let reply = raw::request(me, to, method, path, headers);
        assert_eq!(reply.status, 429, "{method} {path}: {}", reply.head);
        let retry: u64 = reply
            .header("retry-after")
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no Retry-After: {}", reply.head));
        assert!((1..=3).contains(&retry), "Retry-After: {retry}");
    }
    let protocol = format!("delta-token.{TOKEN}");
    match connect_with(&server.ws_url(), &[("sec-websocket-protocol", &protocol)]) {
        Err(tungstenite::Error::Http(response)) => assert_eq!(response.status(), 429),
        other => panic!("a stream from a locked-out peer: {:?}", other.map(|_| ())),
    }
    // Another peer is not affected.
    assert_eq!(
        raw::request(other, to, "POST", "/api/home", &right).status,
        200
    );
    // The lock-out ends: the right token works again.
    poll_for(
        Duration::from_millis(100),
        TIMEOUT,
        "the lock-out to end",
        || match raw::request(me, to, "POST", "/api/home", &right).status {
            200 => Ok(()),
            status => Err(status),
        },
    );
    assert!(
        locked_at.elapsed() >= Duration::from_secs(1),
        "a lock-out of 3 s ended after {:?}",
        locked_at.elapsed()
    );
}

#[test]
fn a_request_whose_headers_never_end_is_closed_within_15_s() {
    let server = Server::start();
    let to = addr(&server.base);
    let start = Instant::now();
    let mut partial = raw::connect(None, to);
    partial
        .write_all(b"GET /api/state HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        .expect("write");
    let silent = raw::connect(None, to);
    let closed = |mut stream: std::net::TcpStream| {
        std::thread::Builder::new()
            .name("slow-client".into())
            .spawn(move || {
                let mut bytes = Vec::new();
                let result = stream.read_to_end(&mut bytes);
                (start.elapsed(), result.map(|_| bytes))
            })
            .expect("a reader thread")
    };
    let (partial, silent) = (closed(partial), closed(silent));
    // Meanwhile the server answers others.
    assert_eq!(server.get("/api/state").0, 200);
    for (what, waiter) in [
        ("a partial request", partial),
        ("a silent connection", silent),
    ] {
        let (after, result) = waiter.join().expect("reader");
        match result {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => {}
            Err(e) => panic!("{what}: not closed by the server after {after:?}: {e}"),
        }
        assert!(
            after < Duration::from_secs(15) && after >= Duration::from_secs(9),
            "{what} closed after {after:?}, not at the 10 s header timeout"
        );
    }
    assert_eq!(server.get("/api/state").0, 200);
}

#[test]
fn connections_past_the_cap_are_closed_at_once() {
    let server = Server::start_with(&["--max-connections", "8"]);
    let to = addr(&server.base);
    let mut sockets: Vec<_> = (0..8).map(|_| connect(&server.ws_url())).collect();
    for socket in &mut sockets {
        assert_eq!(next(socket)["type"], "hello");
    }
    // The ninth is accepted by the kernel and closed by the server unanswered.
    let reply = raw::request(None, to, "GET", "/api/state", &[]);
    assert_eq!(reply.status, 0, "past the cap: {}", reply.head);
    // The eight are still served.
    for socket in &mut sockets {
        next_state_where(socket, "a state frame", |_| true);
    }
    // One closes; its slot is free again.
    let mut first = sockets.remove(0);
    first.close(None).expect("close");
    while first.read().is_ok() {}
    poll_for(
        Duration::from_millis(50),
        TIMEOUT,
        "a slot to free",
        || match raw::request(None, to, "GET", "/api/state", &[]).status {
            200 => Ok(()),
            status => Err(status),
        },
    );
}

/// The loop's overrun count.
fn overruns(server: &Server) -> u64 {
    let m = server.metrics();
    m["loop"]["overruns"]
        .as_u64()
        .unwrap_or_else(|| panic!("no loop.overruns: {m}"))
}

#[test]
fn an_oversized_websocket_message_closes_that_connection_only_with_1009() {
    let server = Server::start();
    let before = overruns(&server);
    let mut big = connect(&server.ws_url());
    let mut other = connect(&server.ws_url());
    assert_eq!(next(&mut big)["type"], "hello");
    assert_eq!(next(&mut other)["type"], "hello");
    let message = format!(
        r#"{{"type": "jog", "dx": 0.0, "pad": "{}"}}"#,
        "x".repeat(64 * 1024)
    );
    send(&mut big, &message);
    let deadline = Instant::now() + TIMEOUT;
    let close = loop {
        match big.read() {
            Ok(Message::Close(frame)) => break frame,
            Ok(_) => assert!(Instant::now() < deadline, "no close frame"),
            Err(e) => panic!("the connection ended without a close frame: {e}"),
        }
    };
    let close = close.expect("a close frame with a code");
    assert_eq!(close.code, CloseCode::Size, "{close:?}");

    // The other client still streams, and is answered.
    next_state_where(&mut other, "a state frame", |_| true);
    send(&mut other, r#"{"type": "jog", "dx": 0.0005}"#);
    let ack = next_of(&mut other, "ack");
    assert_eq!(ack["command"], "jog", "{ack}");
    next_state_where(&mut other, "a state frame", |_| true);
    // And the loop did not notice.
    let after = overruns(&server);
    assert!(after - before <= 5, "overruns {before} → {after}");
}
