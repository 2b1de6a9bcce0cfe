//! Secrets stay secret, with the real server binary on 127.0.0.2 (off the local-only address, so a
//! token is in force): a `--private` server answers nothing but its page and bundle without the
//! token.

mod common;

use std::path::PathBuf;

use common::Server;
use common::ws::{connect_with, next};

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
    // Every door is tried before judging, so a failure lists all the open ones.
    let mut open = Vec::new();
    for route in &routes {
        let path = concrete(route);
        for (who, headers) in [("no token", &[][..]), ("a wrong token", &wrong[..])] {
            let (status, body) = server.get_with(&path, headers);
            if status != 401 {
                open.push(format!("GET {path} with {who}: {status} {body:.80}"));
            }
            let (status, body) = server.post_with(&path, "", headers);
            if status != 401 {
                open.push(format!("POST {path} with {who}: {status} {body}"));
            }
        }
    }
    assert!(
        open.is_empty(),
        "open without the token:\n{}",
        open.join("\n")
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
