//! The offline demo in a real headless Chromium: `web/dist/` served by a plain static file server
//! with no `delta-server` anywhere loads, says `delta-teleop: offline demo`, and jogs its
//! simulated robot from the keyboard; with `?demo` at once, without it after the 5 s in which no
//! server answered. And the other way round: a page whose server goes away after it was up shows
//! `disconnected` and redials, never the demo.
//!
//! A screenshot of each step goes to `target/browser-artifacts/offline_demo-*.png`. Needs what
//! the browser test needs (the bundle, `chromium`, `chromium-driver`); `DELTA_SKIP_BROWSER=1`
//! skips these too.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use fantoccini::actions::{InputSource, KeyAction, KeyActions};
use fantoccini::key::Key;
use fantoccini::{Client, Locator};

use crate::browser::{
    Driver, LOAD_TIMEOUT, app_status, bundle, open_browser, page_status, save_screenshot,
    wait_for_app,
};
use crate::common::{Server, machine};

/// The title the app shows while it runs the demo (`app/src/connection.rs`).
const DEMO_TITLE: &str = "delta-teleop: offline demo";

/// A static file server for `root` on a free loopback port, for as long as the test runs: what
/// `python3 -m http.server` would do, with nothing else behind it (no `/ws`: a WebSocket dial
/// gets a 404, as from any static host).
struct StaticServer {
    base: String,
}

impl StaticServer {
    fn start(root: PathBuf) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind a free port");
        let base = format!("http://{}", listener.local_addr().expect("address"));
        std::thread::Builder::new()
            .name("static-files".into())
            .spawn(move || {
                for stream in listener.incoming().flatten() {
                    let root = root.clone();
                    // One thread per request: the browser fetches the page, script and WASM at once.
                    let spawned = std::thread::Builder::new()
                        .name("static-file".into())
                        .spawn(move || serve_file(stream, &root));
                    if let Err(e) = spawned {
                        eprintln!("static file server: no thread for a request: {e}");
                    }
                }
            })
            .expect("start the file server");
        Self { base }
    }
}

/// Answers one HTTP/1.0-style request from `root` and closes the connection.
fn serve_file(mut stream: TcpStream, root: &Path) {
    let mut reader = BufReader::new(match stream.try_clone() {
        Ok(s) => s,
        Err(_) => return,
    });
    let mut request = String::new();
    if reader.read_line(&mut request).is_err() {
        return;
    }
    // Read the headers through, so the browser sees its whole request taken.
    let mut line = String::new();
    while reader.read_line(&mut line).is_ok_and(|n| n > 2) {
        line.clear();
    }
    let path = request.split_whitespace().nth(1).unwrap_or("/");
    let path = path.split(['?', '#']).next().unwrap_or("/");
    let name = match path.trim_start_matches('/') {
        "" => "index.html",
        name => name,
    };
    let file = (!name.contains("..")).then(|| root.join(name));
    let (status, kind, body) = match file.and_then(|f| std::fs::read(&f).ok().map(|b| (f, b))) {
        Some((file, body)) => {
            let kind = match file.extension().and_then(|e| e.to_str()) {
                Some("html") => "text/html; charset=utf-8",
                Some("js") => "text/javascript",
                Some("wasm") => "application/wasm",
                _ => "application/octet-stream",
            };
            ("200 OK", kind, body)
        }
        None => ("404 Not Found", "text/plain", b"not found".to_vec()),
    };
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes());
    let _ = stream.write_all(&body);
}

/// Saves the page as `target/browser-artifacts/offline_demo-NAME.png`.
async fn screenshot(client: &Client, name: &str) {
    save_screenshot(client, &format!("offline_demo-{name}")).await;
}

/// Waits until the tab's title is `title`.
async fn wait_for_title(client: &Client, title: &str, timeout: Duration) {
    let start = Instant::now();
    loop {
        if client.title().await.is_ok_and(|t| t == title) {
            return;
        }
        if start.elapsed() > timeout {
            let page = page_status(client).await;
            let _ = client.clone().close().await;
            panic!("the page did not show {title:?} within {timeout:?}: {page}");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// The target's height the app last took in, µm (`data-target-z-um`), once it has one.
async fn target_z_um(client: &Client) -> Option<i64> {
    let read = "return document.body.dataset.targetZUm || null;";
    let value = client.execute(read, vec![]).await.ok()?;
    value.as_str()?.parse().ok()
}

fn skipped() -> bool {
    if std::env::var_os("DELTA_SKIP_BROWSER").is_some() {
        eprintln!("DELTA_SKIP_BROWSER is set: skipping the offline demo's browser test");
        return true;
    }
    assert!(
        bundle().join("index.html").is_file() && bundle().join("delta_app_bg.wasm").is_file(),
        "no web bundle in {}: run `cargo xtask web` (or `cargo xtask test`)",
        bundle().display()
    );
    false
}

/// Loads `query` from a static server, waits for the demo, presses PageUp and waits until the
/// simulated robot's target rose one 1 mm step; a screenshot of each step is named after `case`.
async fn demo_jogs(case: &str, query: &str) {
    let files = StaticServer::start(bundle());
    let driver = Driver::start();
    let profile =
        std::env::temp_dir().join(format!("delta-chromium-{case}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let client = open_browser(&driver, &profile).await;

    client
        .goto(&format!("{}/{query}", files.base))
        .await
        .expect("open the page");
    let loading = Instant::now();
    // Without `?demo` the page first dials the static server's `/ws`, then gives up after 5 s.
    wait_for_title(&client, DEMO_TITLE, LOAD_TIMEOUT).await;
    if query.is_empty() {
        assert!(
            loading.elapsed() >= Duration::from_secs(5),
            "the demo came before the 5 s a server has to answer: {:?}",
            loading.elapsed()
        );
    }
    // The hello, then states: the app knows the robot and shows where it is.
    let loaded = wait_for_app(&client, "take in a demo state", LOAD_TIMEOUT, |s| {
        s.link == "offline demo" && s.states > 0
    })
    .await;
    let canvas = client
        .find(Locator::Css("canvas"))
        .await
        .expect("the canvas");
    screenshot(&client, &format!("{case}-loaded")).await;

    canvas.click().await.expect("click the canvas");
    wait_for_app(&client, "have the keyboard", LOAD_TIMEOUT, |s| s.focused).await;
    let before = target_z_um(&client).await.expect("a target height");
    let press = KeyActions::new("keyboard".into())
        .then(KeyAction::Down {
            value: Key::PageUp.into(),
        })
        .then(KeyAction::Up {
            value: Key::PageUp.into(),
        });
    client.perform_actions(press).await.expect("press PageUp");
    let seen = wait_for_app(&client, "send a jog", LOAD_TIMEOUT, |s| {
        s.jogs > loaded.jogs
    })
    .await;
    assert_eq!(seen.jogs, loaded.jogs + 1, "one press, one jog: {seen:?}");
    // The simulated robot took it: the target in its state frames is 1 mm higher.
    let start = Instant::now();
    loop {
        let now = target_z_um(&client).await;
        if now == Some(before + 1000) {
            break;
        }
        if start.elapsed() > LOAD_TIMEOUT {
            let page = page_status(&client).await;
            let _ = client.clone().close().await;
            panic!(
                "the jog did not move the demo's target 1 mm up from {before} µm: {now:?} ({page})"
            );
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    screenshot(&client, &format!("{case}-jogged")).await;
    let status = app_status(&client).await.expect("the app's status");
    assert_eq!(status.link, "offline demo", "{status:?}");
    client.close().await.expect("close the browser");
    let _ = std::fs::remove_dir_all(&profile);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_demo_asked_for_loads_from_a_static_server_and_jogs() {
    if skipped() {
        return;
    }
    // Chromium on SwiftShader takes both cores (see `common::machine`).
    let _machine = machine::alone();
    demo_jogs("asked", "?demo").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_no_server_the_page_falls_back_to_the_demo_and_jogs() {
    if skipped() {
        return;
    }
    let _machine = machine::alone();
    demo_jogs("fallback", "").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_lost_after_it_was_up_shows_disconnected_not_the_demo() {
    if skipped() {
        return;
    }
    // Held first, so the server below shares this hold and dropping it leaves Chromium alone.
    let _machine = machine::alone();
    let server = Server::start();
    let driver = Driver::start();
    let profile = std::env::temp_dir().join(format!("delta-chromium-lost-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let client = open_browser(&driver, &profile).await;
    client.goto(&server.base).await.expect("open the page");
    wait_for_title(&client, "delta-teleop: connected", LOAD_TIMEOUT).await;
    wait_for_app(&client, "take in a state", LOAD_TIMEOUT, |s| s.states > 0).await;
    screenshot(&client, "lost-connected").await;

    drop(server);
    wait_for_title(&client, "delta-teleop: disconnected", LOAD_TIMEOUT).await;
    screenshot(&client, "lost-disconnected").await;
    // The demo's 5 s are long past, so a page that would fall back would do so at its next frame.
    // Watch three redials (one a second) go by with the page still saying it has no link.
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        let title = client.title().await.unwrap_or_default();
        assert!(
            title == "delta-teleop: disconnected" || title == "delta-teleop: connecting",
            "a lost server must show, not turn into a simulation: {title:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    client.close().await.expect("close the browser");
    let _ = std::fs::remove_dir_all(&profile);
}
