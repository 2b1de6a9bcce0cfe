//! The soak: the real server (simulator, 1 kHz loop, debug build) under clients that connect and
//! drop at random, claim and release control, and send valid and invalid commands, pushes and
//! e-stops over WebSocket and REST, for minutes. Run it with `cargo xtask soak --minutes N [--seed
//! S]` (ignored in an ordinary test run: `cargo xtask test` runs it for 2 minutes as a step of its
//! own). It prints the seed, the server's RSS at warm-up and at the end, the loop's cycles and
//! overruns, and what the clients sent, got and were refused, and fails on:
//!
//! - the server exiting, or not exiting cleanly on SIGTERM at the end (a panic), or its loop
//!   running fewer than half the cycles of the run's length at 1 kHz (a loop thread that died);
//! - a frame that does not parse as a server message: serde_json writes a non-finite number as
//!   `null`, which a number field refuses, so this is the non-finite check;
//! - RSS growing more than 5 % from warm-up to the end;
//! - a command without its answer (an `ack` or `error` frame, or an HTTP status) within 2 s.
//!
//! Each client's actions come from the seeded generator (`--seed`, printed), so a failing run can be
//! replayed; the interleaving of the clients is the scheduler's.

use std::net::TcpStream;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use delta_core::protocol::ServerMessage;
use delta_core::rng::Rng;
use serde_json::Value;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

use crate::common::{Server, machine};

/// Every command's answer must come within this.
const ANSWER: Duration = Duration::from_secs(2);
/// RSS may grow this much from warm-up to the end.
const RSS_GROWTH: f64 = 0.05;

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

/// What the clients did, counted across all of them.
#[derive(Default)]
struct Counts {
    ws_sessions: AtomicU64,
    rest_sessions: AtomicU64,
    /// Sessions that ended by dropping the connection (no release, no close).
    dropped: AtomicU64,
    commands: AtomicU64,
    accepted: AtomicU64,
    refused: AtomicU64,
    /// Of the refused: from a client not holding control.
    not_operator: AtomicU64,
    /// Of the refused: over the rate limit.
    rate_limited: AtomicU64,
    frames: AtomicU64,
}

impl Counts {
    /// A refusal, counted by why (its message).
    fn refused(&self, message: &str) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        if message.contains("control is held by") || message.contains("do not hold control") {
            self.not_operator.fetch_add(1, Ordering::Relaxed);
        } else if message.contains("too many commands") {
            self.rate_limited.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// Shared by the clients: the counts, the failures, and when to stop.
struct Soak {
    base: String,
    deadline: Instant,
    counts: Counts,
    failures: Mutex<Vec<String>>,
    stop: AtomicBool,
}

impl Soak {
    fn fail(&self, what: String) {
        eprintln!("soak: FAILURE: {what}");
        let mut failures = self.failures.lock().unwrap_or_else(|e| e.into_inner());
        failures.push(what);
        self.stop.store(true, Ordering::Relaxed);
    }

    fn running(&self) -> bool {
        !self.stop.load(Ordering::Relaxed) && Instant::now() < self.deadline
    }
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

#[test]
#[ignore = "minutes long: cargo xtask soak --minutes N (cargo xtask test runs 2 minutes)"]
fn soak() {
    let minutes: f64 = env_or("DELTA_SOAK_MINUTES", 2.0);
    let clients: usize = env_or("DELTA_SOAK_CLIENTS", 8);
    let seed: u64 = env_or(
        "DELTA_SOAK_SEED",
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_nanos() as u64),
    );
    let total = Duration::from_secs_f64(minutes * 60.0);
    // Warm-up: the first 20 % of the run, at least 30 s (but no more than half of it).
    let warm_up = total
        .mul_f64(0.2)
        .max(Duration::from_secs(30))
        .min(total / 2);
    println!(
        "soak: seed {seed}, {minutes} min, {clients} clients, warm-up {warm_up:?} \
         (again: cargo xtask soak --minutes {minutes} --seed {seed})"
    );
    let _machine = machine::heavy();
    let mut server = Server::start();
    let pid = server.pid();
    let start = Instant::now();
    let soak = Arc::new(Soak {
        base: server.base.clone(),
        deadline: start + total,
        counts: Counts::default(),
        failures: Mutex::new(Vec::new()),
        stop: AtomicBool::new(false),
    });
    let threads: Vec<_> = (0..clients)
        .map(|i| {
            let soak = soak.clone();
            let mut rng =
                Rng::new(seed.wrapping_add((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)));
            std::thread::Builder::new()
                .name(format!("soak client {i}"))
                .spawn(move || {
                    while soak.running() {
                        if rng.uniform() < 0.7 {
                            ws_session(&soak, &mut rng);
                        } else {
                            rest_session(&soak, &mut rng);
                        }
                    }
                })
                .expect("spawn a client")
        })
        .collect();

    // The watcher: the server alive, RSS at warm-up.
    let mut rss_warm = None;
    let mut next_report = Duration::from_secs(60);
    while soak.running() {
        // A line a minute, so a long run shows the trend of its memory, not only two points.
        if start.elapsed() >= next_report {
            println!(
                "soak: {:?}: RSS {} KiB, {} commands",
                next_report,
                rss_kib(pid).unwrap_or(0),
                soak.counts.commands.load(Ordering::Relaxed)
            );
            next_report += Duration::from_secs(60);
        }
        if !alive(pid) {
            soak.fail("the server exited during the soak".into());
            break;
        }
        if rss_warm.is_none() && start.elapsed() >= warm_up {
            let rss = rss_kib(pid);
            println!(
                "soak: warm-up RSS {} KiB after {:?}",
                rss.unwrap_or(0),
                start.elapsed()
            );
            rss_warm = rss;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    for t in threads {
        let _ = t.join();
    }
    let rss_end = rss_kib(pid);
    let metrics = rest_get(&soak.base, "/api/metrics");
    let state = rest_get(&soak.base, "/api/state");
    let c = &soak.counts;
    let loop_stats = &metrics.as_ref().map_or(Value::Null, |m| m["loop"].clone());
    println!(
        "soak: after {:?}: RSS {} KiB (warm-up {} KiB, {:+.2} %); loop cycles {}, overruns {}, \
         period p99 {} us, max {} us",
        start.elapsed(),
        rss_end.unwrap_or(0),
        rss_warm.unwrap_or(0),
        match (rss_warm, rss_end) {
            (Some(w), Some(e)) if w > 0 => (e as f64 / w as f64 - 1.0) * 100.0,
            _ => f64::NAN,
        },
        loop_stats["cycles"],
        loop_stats["overruns"],
        loop_stats["p99_us"],
        loop_stats["max_us"],
    );
    println!(
        "soak: clients: {} WebSocket and {} REST sessions ({} dropped without closing); {} \
         commands: {} accepted, {} refused ({} not the operator's, {} over the rate limit, the \
         rest invalid or not now); {} frames received",
        c.ws_sessions.load(Ordering::Relaxed),
        c.rest_sessions.load(Ordering::Relaxed),
        c.dropped.load(Ordering::Relaxed),
        c.commands.load(Ordering::Relaxed),
        c.accepted.load(Ordering::Relaxed),
        c.refused.load(Ordering::Relaxed),
        c.not_operator.load(Ordering::Relaxed),
        c.rate_limited.load(Ordering::Relaxed),
        c.frames.load(Ordering::Relaxed),
    );
    match &state {
        Ok(s) => check_state_json(&soak, "GET /api/state at the end", s),
        Err(e) => soak.fail(format!("GET /api/state at the end: {e}")),
    }
    if let Err(e) = &metrics {
        soak.fail(format!("GET /api/metrics at the end: {e}"));
    }
    if let (Some(warm), Some(end)) = (rss_warm, rss_end) {
        if end as f64 > warm as f64 * (1.0 + RSS_GROWTH) {
            soak.fail(format!(
                "RSS grew from {warm} KiB at warm-up to {end} KiB (over {} %)",
                RSS_GROWTH * 100.0
            ));
        }
    } else if alive(pid) {
        soak.fail("no RSS reading".into());
    }
    // A loop thread that died would leave the server up and its cycle count still.
    let cycles = loop_stats["cycles"].as_f64().unwrap_or(0.0);
    if cycles < start.elapsed().as_secs_f64() * 1000.0 * 0.5 {
        soak.fail(format!(
            "the 1 kHz loop ran {cycles} cycles in {:?}",
            start.elapsed()
        ));
    }
    if c.accepted.load(Ordering::Relaxed) == 0 || c.refused.load(Ordering::Relaxed) == 0 {
        soak.fail(
            "the clients saw no accepted or no refused command: the soak tested little".into(),
        );
    }
    if alive(pid) {
        server.signal("TERM");
        let status = server.wait_exit(Duration::from_secs(10));
        if !status.success() {
            soak.fail(format!("the server exited with {status} on SIGTERM"));
        }
    }
    let failures = soak.failures.lock().unwrap_or_else(|e| e.into_inner());
    assert!(
        failures.is_empty(),
        "soak (seed {seed}) failed {} times; the first: {:#?}",
        failures.len(),
        &failures[..failures.len().min(20)]
    );
    println!("soak: passed");
}

/// Whether process `pid` is running (not gone, not a zombie).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/status")).is_ok_and(|s| {
        !s.lines()
            .any(|l| l.starts_with("State:") && l.contains('Z'))
    })
}

/// `VmRSS` of process `pid`, KiB.
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(ANSWER))
        .build()
        .into()
}

fn rest_get(base: &str, path: &str) -> Result<Value, String> {
    let mut r = agent()
        .get(format!("{base}{path}"))
        .call()
        .map_err(|e| e.to_string())?;
    let text = r.body_mut().read_to_string().map_err(|e| e.to_string())?;
    serde_json::from_str(&text).map_err(|e| format!("{e}: {text}"))
}

/// A state as JSON must read back as a state: no `null` where a number belongs.
fn check_state_json(soak: &Soak, what: &str, state: &Value) {
    if let Err(e) = serde_json::from_value::<delta_core::protocol::State>(state.clone()) {
        soak.fail(format!("{what} is not a valid state ({e}): {state}"));
    }
}

/// A random command: (JSON for the WebSocket with its `type`, REST path, REST body, valid?).
fn command(rng: &mut Rng) -> (String, &'static str, String) {
    let mut pick = |n: u64| rng.next_u64() % n;
    let small = |x: u64| (x as f64 / 1000.0 - 0.5) * 0.002; // ±1 mm
    let (kind, path, body): (&str, &str, String) = match pick(20) {
        0..=3 => (
            "jog",
            "/api/jog",
            format!(
                r#"{{"dx":{},"dy":{}}}"#,
                small(pick(1000)),
                small(pick(1000))
            ),
        ),
        4 => ("jog", "/api/jog", r#"{"dz":1e3}"#.into()),
        5 => (
            "target",
            "/api/target",
            format!(r#"{{"x":{},"y":0,"z":-0.2}}"#, small(pick(1000))),
        ),
        6 => ("home", "/api/home", String::new()),
        7 => (
            "push",
            "/api/push",
            format!(r#"{{"fx":{},"fz":-1}}"#, pick(4) as f64 - 2.0),
        ),
        8 => ("push", "/api/push", r#"{}"#.into()),
        9 => ("push", "/api/push", r#"{"fz":1e9}"#.into()),
        10 => ("gains", "/api/gains", r#"{"joint":0,"kp":-5}"#.into()),
        11 => ("gains", "/api/gains", r#"{"kp":1e12,"ki":"x"}"#.into()),
        12 => ("estop", "/api/estop", String::new()),
        13 => ("reset", "/api/reset", String::new()),
        14 => (
            "trajectory",
            "/api/trajectory",
            r#"{"kind":"circle","radius":0.004,"period":0.5}"#.into(),
        ),
        15 => ("trajectory", "/api/trajectory", r#"{"kind":"stop"}"#.into()),
        16 => (
            "mode",
            "/api/mode",
            [
                r#"{"mode":"position"}"#,
                r#"{"mode":"admittance","mass":0.5,"damping":20}"#,
                r#"{"mode":"impedance","stiffness":-3}"#,
            ][pick(3) as usize]
                .into(),
        ),
        17 => (
            "jog_velocity",
            "/api/jog_velocity",
            r#"{"vx":0.005}"#.into(),
        ),
        18 => (
            "compliance",
            "/api/compliance",
            r#"{"enabled":true}"#.into(),
        ),
        _ => ("", "/api/jog", "{\"dx\": 0.001,,".into()), // garbage JSON
    };
    let ws = if kind.is_empty() {
        body.clone()
    } else if body.is_empty() {
        format!(r#"{{"type":"{kind}"}}"#)
    } else {
        format!(r#"{{"type":"{kind}",{}"#, &body[1..])
    };
    (ws, path, body)
}

/// One WebSocket connection: maybe claim, some commands each awaited, then release and close, or
/// just drop.
fn ws_session(soak: &Soak, rng: &mut Rng) {
    soak.counts.ws_sessions.fetch_add(1, Ordering::Relaxed);
    let hz = [10, 30, 60, 100][(rng.next_u64() % 4) as usize];
    let url = format!("{}/ws?hz={hz}", soak.base.replacen("http", "ws", 1));
    let mut socket = match tungstenite::connect(url.as_str()) {
        Ok((socket, _)) => socket,
        Err(e) => return soak.fail(format!("WebSocket connect: {e}")),
    };
    if let MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        let _ = tcp.set_read_timeout(Some(ANSWER));
    }
    if rng.uniform() < 0.6 && !ws_command(soak, &mut socket, r#"{"type":"claim","name":"soak"}"#) {
        return;
    }
    let n = 1 + rng.next_u64() % 40;
    for _ in 0..n {
        if !soak.running() {
            break;
        }
        let message = match rng.next_u64() % 30 {
            0 => {
                // A binary frame: refused with an error frame.
                soak.counts.commands.fetch_add(1, Ordering::Relaxed);
                if socket.send(Message::binary(vec![1u8, 2, 3])).is_err() {
                    return soak.fail("sending a binary frame failed".into());
                }
                if !await_answer(soak, &mut socket, "a binary frame") {
                    return;
                }
                continue;
            }
            1 => r#"{"type":"traces","enabled":true}"#.to_owned(),
            2 => r#"{"type":"fly"}"#.to_owned(),
            _ => command(rng).0,
        };
        if !ws_command(soak, &mut socket, &message) {
            return;
        }
        std::thread::sleep(Duration::from_millis(rng.next_u64() % 20));
    }
    match rng.next_u64() % 3 {
        0 => {
            // Send a command and drop at once, not waiting for its answer.
            let _ = socket.send(Message::text(command(rng).0));
            soak.counts.dropped.fetch_add(1, Ordering::Relaxed);
        }
        1 => {
            soak.counts.dropped.fetch_add(1, Ordering::Relaxed);
        }
        _ => {
            ws_command(soak, &mut socket, r#"{"type":"release"}"#);
            let _ = socket.close(None);
            let _ = socket.flush();
        }
    }
}

/// Sends one text message and waits for its answer; false when the session should end.
fn ws_command(soak: &Soak, socket: &mut Socket, message: &str) -> bool {
    soak.counts.commands.fetch_add(1, Ordering::Relaxed);
    if let Err(e) = socket.send(Message::text(message)) {
        soak.fail(format!("sending {message}: {e}"));
        return false;
    }
    await_answer(soak, socket, message)
}

/// Reads frames (checking each) until the answer to the message just sent, within [`ANSWER`].
fn await_answer(soak: &Soak, socket: &mut Socket, sent: &str) -> bool {
    let start = Instant::now();
    loop {
        if start.elapsed() > ANSWER {
            soak.fail(format!("no answer to {sent} within {ANSWER:?}"));
            return false;
        }
        let text = match socket.read() {
            Ok(Message::Text(text)) => text,
            Ok(Message::Close(frame)) => {
                soak.fail(format!(
                    "the server closed the socket ({frame:?}) after {sent}"
                ));
                return false;
            }
            Ok(_) => continue,
            Err(e) => {
                soak.fail(format!("reading the answer to {sent}: {e}"));
                return false;
            }
        };
        soak.counts.frames.fetch_add(1, Ordering::Relaxed);
        match serde_json::from_str::<ServerMessage>(&text) {
            Ok(ServerMessage::Ack(_)) => {
                soak.counts.accepted.fetch_add(1, Ordering::Relaxed);
                return true;
            }
            Ok(ServerMessage::Error(e)) => {
                soak.counts.refused(&e.message);
                return true;
            }
            Ok(_) => {}
            Err(e) => {
                let head: String = text.chars().take(300).collect();
                soak.fail(format!("a frame that is no server message ({e}): {head}"));
                return false;
            }
        }
    }
}

/// A REST client: claim (usually), some commands, release.
fn rest_session(soak: &Soak, rng: &mut Rng) {
    soak.counts.rest_sessions.fetch_add(1, Ordering::Relaxed);
    let agent = agent();
    let mut lease = None;
    let post = |path: &str, body: &str, lease: Option<&str>| -> Option<(u16, Value)> {
        soak.counts.commands.fetch_add(1, Ordering::Relaxed);
        let mut request = agent
            .post(format!("{}{path}", soak.base))
            .header("content-type", "application/json");
        if let Some(lease) = lease {
            request = request.header("x-delta-lease", lease);
        }
        let sent = Instant::now();
        match request.send(body) {
            Ok(mut r) => {
                let status = r.status().as_u16();
                let text = r.body_mut().read_to_string().unwrap_or_default();
                if sent.elapsed() > ANSWER {
                    soak.fail(format!(
                        "POST {path} {body} answered after {:?}",
                        sent.elapsed()
                    ));
                }
                let json = serde_json::from_str(&text).unwrap_or(Value::Null);
                if (200..300).contains(&status) {
                    soak.counts.accepted.fetch_add(1, Ordering::Relaxed);
                } else if (400..500).contains(&status) {
                    soak.counts.refused(&text);
                } else {
                    soak.fail(format!("POST {path} {body}: {status} {text}"));
                }
                Some((status, json))
            }
            Err(e) => {
                soak.fail(format!("POST {path} {body}: no answer ({e})"));
                None
            }
        }
    };
    if rng.uniform() < 0.7 {
        match post("/api/claim", r#"{"name":"soak-rest"}"#, None) {
            Some((200, reply)) => lease = reply["lease"].as_str().map(str::to_owned),
            Some(_) => {}
            None => return,
        }
    }
    for _ in 0..1 + rng.next_u64() % 20 {
        if !soak.running() {
            break;
        }
        let (_, path, body) = command(rng);
        if post(path, &body, lease.as_deref()).is_none() {
            return;
        }
        if rng.uniform() < 0.1 {
            match rest_get(&soak.base, "/api/state") {
                Ok(state) => check_state_json(soak, "GET /api/state", &state),
                Err(e) => return soak.fail(format!("GET /api/state: {e}")),
            }
        }
        std::thread::sleep(Duration::from_millis(rng.next_u64() % 20));
    }
    if let Some(lease) = lease {
        post("/api/release", "", Some(&lease));
    }
}
