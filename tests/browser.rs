//! The WASM front end in a real headless Chromium, driven through ChromeDriver (WebDriver): the
//! page loads, the app connects to the server's WebSocket, and each jog key, pressed once, jogs the
//! robot one step its way; a push through the API shows in the page as `limiting`; Space latches
//! the e-stop (`estop: true` in `GET /api/state`). The test waits on what the app writes into the
//! page (title, `<body>`) and on the API, never on a fixed sleep. A screenshot of each step is
//! kept under `target/browser-artifacts/` ([`save_screenshot`]).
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

pub(crate) const CHROMIUM: &str = "/usr/bin/chromium";
pub(crate) const CHROMEDRIVER: &str = "/usr/bin/chromedriver";
/// Loading and compiling the bundle on SwiftShader on a 2-core machine is slow; be patient.
pub(crate) const LOAD_TIMEOUT: Duration = Duration::from_secs(90);

/// ChromeDriver on a free port, killed when dropped.
pub(crate) struct Driver {
    child: Child,
    url: String,
}

impl Driver {
    pub(crate) fn start() -> Self {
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

pub(crate) fn bundle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/dist")
}

pub(crate) async fn open_browser(driver: &Driver, profile: &Path) -> Client {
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

/// The page's title, its status element and what the app wrote on `<body>`, for failure messages.
pub(crate) async fn page_status(client: &Client) -> String {
    let title = client.title().await.unwrap_or_default();
    let status = match client.find(Locator::Id("status")).await {
        Ok(e) => e.text().await.unwrap_or_default(),
        Err(_) => String::new(),
    };
    let app = app_status(client).await;
    format!("title {title:?}, status {status:?}, app {app:?}")
}

/// What the app writes on `<body>` every frame (`app/src/page.rs`): the link, state frames taken
/// in, whether it has the keyboard, commands and step jogs sent, its lag behind the stream.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AppStatus {
    pub(crate) link: String,
    pub(crate) states: u64,
    pub(crate) focused: bool,
    pub(crate) sent: u64,
    pub(crate) jogs: u64,
    pub(crate) lag_ms: u64,
    /// The latest state has the e-stop latched.
    pub(crate) estop: bool,
    /// The latest state has a joint held by its current limit.
    pub(crate) limiting: bool,
}

pub(crate) async fn app_status(client: &Client) -> Option<AppStatus> {
    let read = "const d = document.body.dataset; return d.link === undefined ? null : \
                [d.link, d.states, d.focused, d.sent, d.jogs, d.lagMs, d.estop, d.limiting];";
    let value = client.execute(read, vec![]).await.ok()?;
    let fields: Vec<String> = serde_json::from_value(value).ok()?;
    let [link, states, focused, sent, jogs, lag_ms, estop, limiting] =
        <[String; 8]>::try_from(fields).ok()?;
    Some(AppStatus {
        link,
        states: states.parse().ok()?,
        focused: focused == "true",
        sent: sent.parse().ok()?,
        jogs: jogs.parse().ok()?,
        lag_ms: lag_ms.parse().ok()?,
        estop: estop == "true",
        limiting: limiting == "true",
    })
}

/// Waits until the app's status satisfies `done` (what it waits for, for the failure message).
pub(crate) async fn wait_for_app(
    client: &Client,
    what: &str,
    timeout: Duration,
    done: impl Fn(&AppStatus) -> bool,
) -> AppStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = app_status(client).await
            && done(&status)
        {
            return status;
        }
        if start.elapsed() > timeout {
            let page = page_status(client).await;
            let _ = client.clone().close().await;
            panic!("the app did not {what} within {timeout:?}: {page}");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The jog keys, each with the 1 mm step (the app's default) it should move the target by.
const PRESSES: [(Key, [f64; 3]); 6] = [
    (Key::Right, [1e-3, 0.0, 0.0]),
    (Key::Left, [-1e-3, 0.0, 0.0]),
    (Key::Up, [0.0, 1e-3, 0.0]),
    (Key::Down, [0.0, -1e-3, 0.0]),
    (Key::PageUp, [0.0, 0.0, 1e-3]),
    (Key::PageDown, [0.0, 0.0, -1e-3]),
];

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
    // The hello comes first on the socket, so a state taken in means the app knows the robot.
    wait_for_app(&client, "take in a state", LOAD_TIMEOUT, |s| {
        s.link == "connected" && s.states > 0
    })
    .await;

    // Settled: within two counts' worth (stiction may rest every joint a count off, 0.1 mm).
    let mut target = vec3(&server.wait_settled(0.15e-3, Duration::from_secs(10))["target"]);
    // Click the canvas, as a user would, and wait for a frame that has the keyboard: eframe drops
    // key events while the page has not given the canvas focus.
    let canvas = client
        .find(Locator::Css("canvas"))
        .await
        .expect("the canvas");
    canvas.click().await.expect("click the canvas");
    wait_for_app(&client, "have the keyboard", LOAD_TIMEOUT, |s| s.focused).await;

    // Each jog key once, no retry: the app sends one jog, the target moves one step that way and
    // the platform follows. A key press lost on the way fails here. It did, in one run in three on
    // slow machines: the app fell behind its stream (full-rate traces) until the server gave the
    // socket up as stalled, taking the jog with it; see app/src/lag.rs and server/src/ws.rs.
    for (key, step) in PRESSES {
        let jogs = app_status(&client).await.expect("the app's status").jogs;
        let press = KeyActions::new("keyboard".into())
            .then(KeyAction::Down { value: key.into() })
            .then(KeyAction::Up { value: key.into() });
        client.perform_actions(press).await.expect("press the key");
        let seen = wait_for_app(
            &client,
            &format!("send a jog for {key:?}"),
            LOAD_TIMEOUT,
            |s| s.jogs > jogs,
        )
        .await;
        assert_eq!(seen.jogs, jogs + 1, "one press, one jog: {seen:?}");

        let expected: [f64; 3] = std::array::from_fn(|i| target[i] + step[i]);
        let start = Instant::now();
        loop {
            let state = server.state();
            let now = vec3(&state["target"]);
            let ee = vec3(&state["ee"]);
            let on_target = (0..3).all(|i| (now[i] - expected[i]).abs() < 1e-9);
            // The platform has arrived (within a quarter of the step).
            let arrived =
                (0..3).map(|i| (ee[i] - expected[i]).powi(2)).sum::<f64>() < 0.25e-3f64.powi(2);
            if on_target && arrived {
                break;
            }
            if start.elapsed() > Duration::from_secs(10) {
                let page = page_status(&client).await;
                let _ = client.clone().close().await;
                panic!(
                    "{key:?} sent a jog but the robot did not move one step {step:?} from \
                     {target:?}: {state} ({page})"
                );
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
        target = expected;
    }
    let status = app_status(&client).await.expect("the app's status");
    assert_eq!(status.link, "connected", "the link held: {status:?}");
    save_screenshot(&client, "1-jogged").await;

    // A push through the API: a joint's current limit gives way, and the page says so.
    let (code, reply) = server.post("/api/push", r#"{"fz": -5.0}"#);
    assert_eq!(code, 200, "push: {reply}");
    wait_for_app(
        &client,
        "show limiting under a 5 N push",
        LOAD_TIMEOUT,
        |s| s.limiting,
    )
    .await;
    save_screenshot(&client, "2-limiting").await;
    let (code, reply) = server.post("/api/push", r#"{"fz": 0.0}"#);
    assert_eq!(code, 200, "release: {reply}");

    // Space in the page latches the e-stop: the server's state says so, then the page.
    let sent = app_status(&client).await.expect("the app's status").sent;
    let press = KeyActions::new("keyboard".into())
        .then(KeyAction::Down {
            value: Key::Space.into(),
        })
        .then(KeyAction::Up {
            value: Key::Space.into(),
        });
    client.perform_actions(press).await.expect("press Space");
    wait_for_app(&client, "send the e-stop for Space", LOAD_TIMEOUT, |s| {
        s.sent > sent
    })
    .await;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let state = server.state();
        if state["estop"] == true {
            break;
        }
        if Instant::now() > deadline {
            let page = page_status(&client).await;
            let _ = client.clone().close().await;
            panic!("Space did not latch the e-stop: {state} ({page})");
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    wait_for_app(&client, "show the e-stop latched", LOAD_TIMEOUT, |s| {
        s.estop
    })
    .await;
    save_screenshot(&client, "3-estop").await;

    client.close().await.expect("close the browser");
    let _ = std::fs::remove_dir_all(&profile);
}

/// Where the browser tests keep their screenshots: `target/browser-artifacts/`.
pub(crate) fn artifacts() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().unwrap_or(tmp).join("browser-artifacts")
}

/// Saves the page as `target/browser-artifacts/NAME.png`, for people reading a run (failed or
/// not); a screenshot that cannot be taken or written is reported, not fatal.
pub(crate) async fn save_screenshot(client: &Client, name: &str) {
    let dir = artifacts();
    let path = dir.join(format!("{name}.png"));
    let saved = match client.screenshot().await {
        Ok(png) => std::fs::create_dir_all(&dir)
            .and_then(|()| std::fs::write(&path, png))
            .map_err(|e| e.to_string()),
        Err(e) => Err(e.to_string()),
    };
    match saved {
        Ok(()) => eprintln!("screenshot: {}", path.display()),
        Err(e) => eprintln!("no screenshot {}: {e}", path.display()),
    }
}
