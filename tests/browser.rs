//! The WASM front end in a real headless Chromium, driven through ChromeDriver (WebDriver): the
//! page loads, the app connects to the server's WebSocket, and a key press jogs the robot.
//!
//! Needs the web bundle (`cargo xtask web`), `chromium` and `chromium-driver`; `cargo xtask test`
//! provides all three. Set `DELTA_SKIP_BROWSER=1` to skip it deliberately.

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

// Chromium on SwiftShader takes both cores: this test has the machine to itself, its server
// started through `common::alone` (see `common::machine`).
use crate::common::alone::Server;
use crate::common::vec3;
use fantoccini::actions::{InputSource, KeyAction, KeyActions};
use fantoccini::key::Key;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::json;

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
/// Loading and compiling the bundle on SwiftShader on a 2-core machine is slow; be patient.
const LOAD_TIMEOUT: Duration = Duration::from_secs(90);

/// ChromeDriver on a free port, killed when dropped.
struct Driver {
    child: Child,
    url: String,
}

impl Driver {
    fn start() -> Self {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("free port")
            .port();
        let child = Command::new(CHROMEDRIVER)
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap_or_else(|e| {
                panic!("cannot start {CHROMEDRIVER} ({e}); `cargo xtask test` installs it")
            });
        let url = format!("http://127.0.0.1:{port}");
        let start = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "chromedriver did not start"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        Self { child, url }
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn bundle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/dist")
}

async fn open_browser(driver: &Driver, profile: &Path) -> Client {
    let args = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,800",
    ]
    .map(str::to_owned)
    .into_iter()
    .chain([format!("--user-data-dir={}", profile.display())])
    .collect::<Vec<_>>();
    let mut capabilities = serde_json::Map::new();
    capabilities.insert(
        "goog:chromeOptions".into(),
        json!({"binary": CHROMIUM, "args": args}),
    );
    ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(capabilities)
        .connect(&driver.url)
        .await
        .expect("WebDriver session")
}

/// The page's title and its status element, for failure messages.
async fn page_status(client: &Client) -> String {
    let title = client.title().await.unwrap_or_default();
    let status = match client.find(Locator::Id("status")).await {
        Ok(e) => e.text().await.unwrap_or_default(),
        Err(_) => String::new(),
    };
    format!("title {title:?}, status {status:?}")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_browser_app_connects_and_a_key_press_jogs_the_robot() {
    if std::env::var_os("DELTA_SKIP_BROWSER").is_some() {
        eprintln!("DELTA_SKIP_BROWSER is set: skipping the browser test");
        return;
    }
    assert!(
        bundle().join("index.html").is_file() && bundle().join("delta_app_bg.wasm").is_file(),
        "no web bundle in {}: run `cargo xtask web` (or `cargo xtask test`)",
        bundle().display()
    );
    let server = Server::start();
    let driver = Driver::start();
    let profile = std::env::temp_dir().join(format!("delta-chromium-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let client = open_browser(&driver, &profile).await;

    client.goto(&server.base).await.expect("open the page");
    let start = Instant::now();
    loop {
        if client
            .title()
            .await
            .is_ok_and(|t| t == "delta-teleop: connected")
        {
            break;
        }
        if start.elapsed() > LOAD_TIMEOUT {
            let status = page_status(&client).await;
            let _ = client.close().await;
            panic!("the app did not connect within {LOAD_TIMEOUT:?}: {status}");
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }

    let before = server.wait_settled(0.1e-3, Duration::from_secs(10));
    let x0 = vec3(&before["target"])[0];
    // Focus the canvas, as a user's click would, then press → (jog +X by the default 1 mm step).
    // eframe reads the canvas's focus once a frame and drops key events until it has seen it, so a
    // key sent in the same instant as the click can be lost on a slow machine (SwiftShader frames
    // take long): wait for the two animation frames after the click, then press at once (waiting
    // longer made presses fail more often here, not less), and press again (three presses at
    // most) while a press moved nothing in 5 s.
    let canvas = client
        .find(Locator::Css("canvas"))
        .await
        .expect("the canvas");
    let mut moved = None;
    for attempt in 1..=3 {
        canvas.click().await.expect("click the canvas");
        client
            .execute_async(
                "const done = arguments[arguments.length - 1];
                 requestAnimationFrame(() => requestAnimationFrame(() => done(true)));",
                vec![],
            )
            .await
            .expect("wait for the frames after the click");
        let press = KeyActions::new("keyboard".into())
            .then(KeyAction::Down {
                value: Key::Right.into(),
            })
            .then(KeyAction::Up {
                value: Key::Right.into(),
            });
        client
            .perform_actions(press)
            .await
            .expect("press ArrowRight");

        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(5) {
            let state = server.state();
            let target = vec3(&state["target"])[0];
            let ee = vec3(&state["ee"])[0];
            if target > x0 + 0.5e-3 && ee > x0 + 0.5e-3 {
                moved = Some(state);
                break;
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        if moved.is_some() {
            break;
        }
        eprintln!("press {attempt} did not jog the robot within 5 s");
    }
    let Some(moved) = moved else {
        let state = server.state();
        let status = page_status(&client).await;
        let _ = client.close().await;
        panic!("the key press did not jog the robot: {state} ({status})");
    };
    let step = vec3(&moved["target"])[0] - x0;
    assert!((step - 1e-3).abs() < 1e-9, "one 1 mm jog, got {step} m");

    // Keep a picture of the page for people reading a failed run.
    if let Ok(png) = client.screenshot().await {
        let _ = std::fs::write(
            Path::new(env!("CARGO_TARGET_TMPDIR")).join("browser.png"),
            png,
        );
    }
    client.close().await.expect("close the browser");
    let _ = std::fs::remove_dir_all(&profile);
}
