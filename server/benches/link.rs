//! The serial link in wall-clock time, on the real binaries: `delta-server emulate-board` on its
//! pseudo-terminal and `delta-server --driver serial:<its link>` on a free loopback port, at
//! 1 000 000 and 115 200 baud. It measures the telemetry rate against the one
//! `delta_core::link::rates` computes (`docs/SERIAL.md`), the `Ping` round trip, the CRC errors
//! counted under `corrupt 0.05`, and how long the server takes to see an `unplug`, a `replug` and a
//! `stall 200`: from the write of the command to the emulator's stdin to the arrival of the first
//! state frame (WebSocket, 1 kHz) that shows it. The tests assert these in loop time; the figures
//! here are the wall clock's, and go into `docs/SERIAL.md`.
//!
//! `cargo bench -p delta-server --bench link` (or `cargo xtask bench`) prints a table; about two
//! minutes. `DELTA_BENCH_TRIALS` sets how often each detection is repeated (default 5).

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod common;

use common::{SERVER, Server};
use delta_core::link::rates::{InnerLoop, budget};
use serde_json::Value;
use tungstenite::Message;
use tungstenite::stream::MaybeTlsStream;

/// How long any one thing may take before the bench gives up on it.
const WAIT: Duration = Duration::from_secs(30);

/// A running `delta-server emulate-board`, ended with its stdin when dropped.
struct Emulator {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    link: PathBuf,
}

impl Emulator {
    fn start(baud: u32) -> Self {
        let mut child = Command::new(SERVER)
            .args(["emulate-board", "--baud", &baud.to_string()])
            .env("RUST_LOG", "error")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("start delta-server emulate-board");
        let stdin = child.stdin.take();
        let stdout = child.stdout.take().expect("stdout");
        let (tx, lines) = sync_channel(64);
        std::thread::Builder::new()
            .name("bench-emulator".into())
            .spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    if tx.send(line).is_err() {
                        return;
                    }
                }
            })
            .expect("emulator stdout thread");
        let link = PathBuf::from(lines.recv_timeout(WAIT).expect("the port's path, first"));
        Self {
            child,
            stdin,
            lines,
            link,
        }
    }

    /// Writes a command the emulator must apply; returns when it was written.
    fn ok(&mut self, line: &str) -> Instant {
        let stdin = self.stdin.as_mut().expect("stdin open");
        let at = Instant::now();
        writeln!(stdin, "{line}").expect("write a command");
        stdin.flush().expect("flush");
        let answer = self.lines.recv_timeout(WAIT).expect("an answer");
        assert_eq!(answer, format!("ok {line}"));
        at
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        // The end of stdin quits it and removes its link; kill it if that does not.
        self.stdin = None;
        let deadline = Instant::now() + Duration::from_secs(2);
        while matches!(self.child.try_wait(), Ok(None)) && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The server on the emulator's port, with the default link timeout (50 ms): the figure a user
/// gets is the one measured.
fn start(emulator: &Emulator, baud: u32) -> Server {
    let port = format!("serial:{}", emulator.link.display());
    Server::start(&["--driver", &port, "--baud", &baud.to_string()])
}

fn metrics(server: &Server) -> Value {
    server.get("/api/metrics")
}

fn reset(server: &Server) {
    let _ = ureq::post(format!("{}/api/reset", server.base)).send("");
}

/// What the bench reads of a state frame, stamped with its arrival.
#[derive(Debug, Clone)]
struct Frame {
    at: Instant,
    fault: Option<String>,
    ready: bool,
    reconnects: u64,
}

/// Every state frame of a 1 kHz WebSocket stream, as it arrives.
struct Watch {
    frames: Arc<Mutex<Vec<Frame>>>,
    stop: Arc<AtomicBool>,
}

impl Watch {
    fn start(server: &Server) -> Self {
        let url = server.ws("/ws?hz=1000");
        let (mut socket, _) = tungstenite::connect(url).expect("connect");
        if let MaybeTlsStream::Plain(tcp) = socket.get_mut() {
            TcpStream::set_read_timeout(tcp, Some(Duration::from_millis(100))).expect("timeout");
        }
        let frames = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (log, done) = (frames.clone(), stop.clone());
        std::thread::Builder::new()
            .name("bench-watch".into())
            .spawn(move || {
                while !done.load(Ordering::Relaxed) {
                    let text = match socket.read() {
                        Ok(Message::Text(text)) => text,
                        Ok(_) => continue,
                        Err(tungstenite::Error::Io(e))
                            if matches!(
                                e.kind(),
                                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                            ) =>
                        {
                            continue;
                        }
                        Err(_) => return,
                    };
                    let at = Instant::now();
                    let Ok(v) = serde_json::from_str::<Value>(&text) else {
                        continue;
                    };
                    if v["type"] != "state" {
                        continue;
                    }
                    let frame = Frame {
                        at,
                        fault: v["fault"]["kind"].as_str().map(str::to_owned),
                        ready: v["startup"] == "ready",
                        reconnects: v["link"]["reconnects"].as_u64().unwrap_or(0),
                    };
                    log.lock().expect("frames").push(frame);
                }
            })
            .expect("watch thread");
        Self { frames, stop }
    }

    /// The first frame that arrived after `since` and that `want` takes, within [`WAIT`].
    fn first_after(&self, since: Instant, want: impl Fn(&Frame) -> bool) -> Option<Frame> {
        let deadline = Instant::now() + WAIT;
        let mut from = None;
        loop {
            {
                let frames = self.frames.lock().expect("frames");
                let start = *from.get_or_insert_with(|| frames.partition_point(|f| f.at < since));
                if let Some(f) = frames[start..].iter().find(|f| want(f)) {
                    return Some(f.clone());
                }
                from = Some(frames.len());
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    /// Whether any frame after `since` shows a fault.
    fn faulted_since(&self, since: Instant) -> bool {
        let frames = self.frames.lock().expect("frames");
        let start = frames.partition_point(|f| f.at < since);
        frames[start..].iter().any(|f| f.fault.is_some())
    }

    /// Resets until a frame after the reset shows the robot ready and without a fault.
    fn clear(&self, server: &Server) -> Frame {
        for _ in 0..20 {
            let ready = self
                .first_after(Instant::now(), |f| f.ready)
                .expect("the board ready");
            if ready.fault.is_none() {
                return ready;
            }
            let at = Instant::now();
            reset(server);
            if let Some(f) = self.first_after(at, |f| f.ready && f.fault.is_none()) {
                // A moment of telemetry before the next trial.
                std::thread::sleep(Duration::from_millis(300));
                if !self.faulted_since(f.at) {
                    return f;
                }
            }
        }
        panic!("the fault does not clear");
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

fn ms(from: Instant, to: &Frame) -> f64 {
    to.at.saturating_duration_since(from).as_secs_f64() * 1e3
}

/// `| name | baud | min | median | max | notes |` over `values`.
fn row(name: &str, baud: u32, mut values: Vec<f64>, notes: &str) {
    values.sort_by(f64::total_cmp);
    let (min, med, max) = match values.as_slice() {
        [] => (f64::NAN, f64::NAN, f64::NAN),
        v => (v[0], v[v.len() / 2], v[v.len() - 1]),
    };
    println!("| {name} | {baud} | {min:.1} | {med:.1} | {max:.1} | {notes} |");
}

/// Counts each distinct name: `link_lost ×5`.
fn tally(names: &[String]) -> String {
    let mut kinds: Vec<(String, usize)> = Vec::new();
    for n in names {
        match kinds.iter_mut().find(|(k, _)| k == n) {
            Some((_, c)) => *c += 1,
            None => kinds.push((n.clone(), 1)),
        }
    }
    let parts: Vec<String> = kinds.iter().map(|(k, c)| format!("{k} ×{c}")).collect();
    parts.join(", ")
}

fn measure(baud: u32, trials: usize) {
    let mut emulator = Emulator::start(baud);
    let server = start(&emulator, baud);
    let watch = Watch::start(&server);
    watch.clear(&server);
    std::thread::sleep(Duration::from_secs(1));

    // The telemetry rate (on the board's clock, over its last second), sampled for 3 s.
    let computed = budget(InnerLoop::Board, baud, 1000).telemetry_hz;
    let mut hz = Vec::new();
    for _ in 0..10 {
        hz.push(
            metrics(&server)["link"]["telemetry_hz"]
                .as_f64()
                .unwrap_or(f64::NAN),
        );
        std::thread::sleep(Duration::from_millis(300));
    }
    let mean = hz.iter().sum::<f64>() / hz.len() as f64;
    row(
        "telemetry_hz (Hz)",
        baud,
        hz.clone(),
        &format!(
            "computed {computed:.1} Hz (delta_core::link::rates); mean {:+.1}% off it; 10 samples over 3 s",
            (mean / computed - 1.0) * 100.0
        ),
    );

    // CRC errors under `corrupt 0.05`.
    let before = metrics(&server)["link"].clone();
    let since = emulator.ok("corrupt 0.05");
    std::thread::sleep(Duration::from_secs(5));
    let after = metrics(&server)["link"].clone();
    emulator.ok("corrupt 0");
    let delta = |k: &str| after[k].as_u64().unwrap_or(0) - before[k].as_u64().unwrap_or(0);
    let (crc, good) = (delta("crc_errors"), delta("frames_rx"));
    println!(
        "| crc_errors under corrupt 0.05, 5 s | {baud} | | {crc} | | {:.2}% of {} frames; {} other drops; {} |",
        100.0 * crc as f64 / (crc + good).max(1) as f64,
        crc + good,
        delta("dropped"),
        if watch.faulted_since(since) {
            "a fault was raised"
        } else {
            "no fault"
        }
    );

    // Unplug → fault; replug → reconnected, and ready again.
    let (mut lost, mut back, mut ready, mut kinds) = (vec![], vec![], vec![], vec![]);
    for _ in 0..trials {
        let clear = watch.clear(&server);
        let at = emulator.ok("unplug");
        if let Some(f) = watch.first_after(at, |f| f.fault.is_some()) {
            lost.push(ms(at, &f));
            kinds.push(f.fault.unwrap_or_default());
        }
        let at = emulator.ok("replug");
        let again = |f: &Frame| f.reconnects > clear.reconnects;
        if let Some(f) = watch.first_after(at, again) {
            back.push(ms(at, &f));
        }
        if let Some(f) = watch.first_after(at, |f| again(f) && f.ready) {
            ready.push(ms(at, &f));
        }
    }
    let n = |v: &[f64]| format!("{} of {trials}", v.len());
    row(
        "unplug → state.fault (ms)",
        baud,
        lost.clone(),
        &format!("{}; {}", n(&lost), tally(&kinds)),
    );
    row(
        "replug → link.reconnects +1 (ms)",
        baud,
        back.clone(),
        &n(&back),
    );
    row(
        "replug → startup ready again (ms)",
        baud,
        ready.clone(),
        &format!("{}; the fault held until Reset", n(&ready)),
    );

    // Stall 200 ms → what the server says, and whether it comes back by itself.
    let (mut seen, mut kinds, mut back) = (vec![], vec![], vec![]);
    for _ in 0..trials {
        let clear = watch.clear(&server);
        let at = emulator.ok("stall 200");
        if let Some(f) = watch.first_after(at, |f| f.fault.is_some()) {
            seen.push(ms(at, &f));
            kinds.push(f.fault.unwrap_or_default());
        }
        if let Some(f) = watch.first_after(at, |f| f.reconnects > clear.reconnects && f.ready) {
            back.push(ms(at, &f));
        }
    }
    row(
        "stall 200 → state.fault (ms)",
        baud,
        seen.clone(),
        &format!("{}; {}", n(&seen), tally(&kinds)),
    );
    row(
        "stall 200 → reconnected and ready (ms)",
        baud,
        back.clone(),
        &n(&back),
    );

    // The round trip of the server's `Ping`s (one a second once ready), over the whole run.
    let rtt = &metrics(&server)["link"]["rtt_us"];
    println!(
        "| rtt_us (Ping → Pong, µs) | {baud} | | p50 {} | p99 {} | {} pings (one a second, of this connection) |",
        rtt["p50"], rtt["p99"], rtt["samples"]
    );
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: measure only when asked.
    if !std::env::args().any(|a| a == "--bench") {
        println!("benchmark: run it with `cargo bench` (or `cargo xtask bench`)");
        return;
    }
    let trials = std::env::var("DELTA_BENCH_TRIALS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    println!("| measurement | baud | min | median | max | notes |");
    println!("|---|---|---|---|---|---|");
    for baud in [1_000_000, 115_200] {
        measure(baud, trials);
    }
}
