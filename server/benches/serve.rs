//! How the server holds up with people watching: the loop's period with 0 and 50 clients, how old a
//! state is when a client gets it, the jog-to-state round trip, and the server's CPU and memory.
//!
//! At 50 clients × 1 kHz it measures both encodings of the stream (`?encoding=json` and `msgpack`)
//! and, where the peers' scripts are beside the checkout (`../shared/anchors/floor/run.py`, or
//! `DELTA_ANCHORS` naming that folder), the bare-socket floor in the same run: 50 loopback clients fed
//! one plain `send()` of 600 B each per millisecond, no framing, no encoding; each encoding's CPU is
//! printed as a multiple of it (issue 15's goal: ≤ 1.15×).
//!
//! `cargo bench -p delta-server --bench serve` (or `cargo xtask bench`) starts the release server on
//! loopback and prints a table. It takes about four minutes.

use std::net::TcpStream;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

mod common;

use common::Server;
use delta_server::clock::now_ns;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

const CLIENTS: usize = 50;

/// Reads `"key":123` out of a frame without parsing the whole of it (the client must stay cheaper
/// than the server it measures).
fn number(text: &str, key: &str) -> Option<u64> {
    let at = text.find(key)? + key.len();
    let digits: String = text[at..]
        .chars()
        .skip_while(|c| *c == ':' || *c == ' ')
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// `t_ns` out of a MessagePack state frame without decoding the rest: the key's fixstr, then its
/// unsigned integer.
fn packed_t_ns(bytes: &[u8]) -> Option<u64> {
    const KEY: &[u8] = b"\xa4t_ns";
    let at = bytes.windows(KEY.len()).position(|w| w == KEY)? + KEY.len();
    let rest = bytes.get(at..)?;
    let be = |n: usize| {
        rest.get(1..=n)
            .map(|b| b.iter().fold(0u64, |v, &x| v << 8 | u64::from(x)))
    };
    match *rest.first()? {
        m @ 0..=0x7f => Some(u64::from(m)),
        0xcc => be(1),
        0xcd => be(2),
        0xce => be(4),
        0xcf => be(8),
        _ => None,
    }
}

/// A frame's `t_ns`, in either encoding.
fn frame_t_ns(message: &Message) -> Option<u64> {
    match message {
        Message::Text(text) => number(text, "\"t_ns\""),
        Message::Binary(bytes) => packed_t_ns(bytes),
        _ => None,
    }
}

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

fn connect(url: &str) -> Socket {
    let (socket, _) = tungstenite::connect(url).expect("connect");
    socket
}

/// Threads the viewers' sockets are read on.
const READERS: usize = 2;

/// `CLIENTS` viewers at `hz` in `encoding` for `seconds`; returns every state's age at arrival, µs.
///
/// The viewers are read as the peers' harness and the bare-socket floor read theirs: a few threads
/// (two, like the harness's two client processes), each polling its share of the sockets, not a
/// blocking thread per socket. With a thread per socket every frame sent wakes a thread, and the
/// kernel charges that wake-up to the sender, the server: it was 18% of the server's samples, a cost
/// the floor, whose clients share one thread, does not have, so the ratio compared unlike things.
fn viewers(server: &Server, hz: u32, encoding: &str, seconds: u64) -> Vec<f64> {
    let url = server.ws(&format!("/ws?hz={hz}&encoding={encoding}"));
    let mut groups: Vec<Vec<Socket>> = (0..READERS).map(|_| Vec::new()).collect();
    for i in 0..CLIENTS {
        groups[i % READERS].push(connect(&url));
    }
    let done = Arc::new(AtomicBool::new(false));
    let threads: Vec<_> = groups
        .into_iter()
        .enumerate()
        .map(|(i, sockets)| {
            let done = done.clone();
            std::thread::Builder::new()
                .name(format!("bench-viewers-{i}"))
                .spawn(move || read_all(sockets, &done))
                .expect("viewer thread")
        })
        .collect();
    std::thread::sleep(Duration::from_secs(seconds));
    done.store(true, Ordering::Relaxed);
    let mut ages: Vec<f64> = threads
        .into_iter()
        .flat_map(|t| t.join().unwrap_or_default())
        .collect();
    // The first second is connection set-up.
    let skip = ages.len() / seconds as usize;
    ages.drain(..skip.min(ages.len()));
    ages
}

/// Reads every frame on `sockets` until `done`, waiting in one `poll()` for any of them; returns
/// each state's age at arrival, µs.
fn read_all(mut sockets: Vec<Socket>, done: &AtomicBool) -> Vec<f64> {
    use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
    use std::os::fd::AsFd;
    let mut ages = Vec::new();
    // A second handle on each socket to poll, apart from the one the WebSocket reads.
    let polled: Vec<TcpStream> = sockets
        .iter()
        .map(|socket| {
            let MaybeTlsStream::Plain(tcp) = socket.get_ref() else {
                panic!("a plain TCP socket");
            };
            tcp.set_nonblocking(true).expect("non-blocking");
            tcp.try_clone().expect("a second handle on the socket")
        })
        .collect();
    let mut open = vec![true; sockets.len()];
    while !done.load(Ordering::Relaxed) {
        // Only the sockets still open: a closed one would be ready for ever.
        let watched: Vec<usize> = (0..polled.len()).filter(|&i| open[i]).collect();
        let mut fds: Vec<PollFd<'_>> = watched
            .iter()
            .map(|&i| PollFd::new(polled[i].as_fd(), PollFlags::POLLIN))
            .collect();
        if !matches!(poll(&mut fds, PollTimeout::from(100u16)), Ok(n) if n > 0) {
            continue;
        }
        let ready: Vec<usize> = watched
            .iter()
            .zip(&fds)
            .filter(|(_, fd)| fd.revents().is_some_and(|r| !r.is_empty()))
            .map(|(&i, _)| i)
            .collect();
        drop(fds);
        for i in ready {
            let socket = &mut sockets[i];
            loop {
                match socket.read() {
                    Ok(message) => {
                        if let Some(t) = frame_t_ns(&message) {
                            ages.push(now_ns().saturating_sub(t) as f64 / 1e3);
                        }
                    }
                    Err(tungstenite::Error::Io(e))
                        if e.kind() == std::io::ErrorKind::WouldBlock =>
                    {
                        break;
                    }
                    Err(_) => {
                        open[i] = false;
                        break;
                    }
                }
            }
        }
    }
    ages
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// CPU seconds the process has used, from /proc.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn rss_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// The loop period over a phase, from the metrics' cumulative histogram: restart the server per
/// phase so each phase has its own.
fn loop_row(name: &str, m: &serde_json::Value) {
    let l = &m["loop"];
    let us = |k: &str| l[k].as_f64().unwrap_or(f64::NAN);
    let [p50, p99, p999, max] = ["p50_us", "p99_us", "p999_us", "max_us"].map(us);
    println!(
        "| loop period, {name} | {p50:.0} | {p99:.0} | {p999:.0} | {max:.0} | overruns {} |",
        l["overruns"]
    );
    println!(
        "@figure\tloop period, {name}\tp50 {p50:.0} / p99 {p99:.0} / p99.9 {p999:.0} / max {max:.0}; {} overruns\t1000 µs; overruns counted, none missed",
        l["overruns"]
    );
}

fn main() {
    // `cargo test --all-targets` runs bench binaries too, without `--bench`: measure only when asked.
    if !std::env::args().any(|a| a == "--bench") {
        // What it can check without measuring: the client's cheap `t_ns` reader, on a real frame.
        let state = delta_core::protocol::State {
            t_ns: 1_766_000_000_123_456_789,
            ..Default::default()
        };
        let message = delta_core::protocol::ServerMessage::State(state);
        let packed = delta_core::protocol::Encoding::Msgpack.encode(&message);
        assert_eq!(packed_t_ns(&packed), Some(1_766_000_000_123_456_789));
        println!("benchmark: run it with `cargo bench` (or `cargo xtask bench`)");
        return;
    }
    let seconds = std::env::var("DELTA_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    println!("| measurement | p50 | p99 | p99.9 | max | notes |");
    println!("|---|---|---|---|---|---|");

    let idle = Server::start(&[]);
    let pid = idle.child.id();
    std::thread::sleep(Duration::from_secs(1));
    let cpu0 = cpu_seconds(pid);
    std::thread::sleep(Duration::from_secs(seconds));
    let idle_cpu = (cpu_seconds(pid) - cpu0) / seconds as f64;
    loop_row("1 kHz, 0 clients (µs)", &idle.get("/api/metrics"));
    println!(
        "| server CPU, 0 clients | {:.1}% of a core | | | | RSS {:.1} MB |",
        idle_cpu * 100.0,
        rss_mb(pid)
    );
    println!(
        "@figure\tserver CPU and RSS, 0 clients\t{:.1}% of a core, RSS {:.1} MB\tRSS flat over time (the soak checks growth < 5%)",
        idle_cpu * 100.0,
        rss_mb(pid)
    );
    drop(idle);

    let fast = seconds.min(20);
    let mut at_1khz = Vec::new();
    for (hz, encoding, phase) in [
        (60, "json", seconds),
        (1000, "json", fast),
        (1000, "msgpack", fast),
    ] {
        let server = Server::start(&[]);
        let pid = server.child.id();
        std::thread::sleep(Duration::from_secs(1));
        let cpu0 = cpu_seconds(pid);
        let mut ages = viewers(&server, hz, encoding, phase);
        let cpu = (cpu_seconds(pid) - cpu0) / phase as f64;
        if hz == 1000 {
            at_1khz.push((encoding, cpu));
        }
        if hz == 60 {
            loop_row(
                &format!("1 kHz, {CLIENTS} clients at 60 Hz (µs)"),
                &server.get("/api/metrics"),
            );
        }
        ages.sort_by(f64::total_cmp);
        println!(
            "| state age at the client, {CLIENTS} × {hz} Hz {encoding} (µs) | {:.0} | {:.0} | {:.0} | {:.0} | {} frames |",
            quantile(&ages, 0.5),
            quantile(&ages, 0.99),
            quantile(&ages, 0.999),
            ages.last().copied().unwrap_or(f64::NAN),
            ages.len()
        );
        println!(
            "| server CPU, {CLIENTS} × {hz} Hz {encoding} | {:.1}% of a core | | | | RSS {:.1} MB |",
            cpu * 100.0,
            rss_mb(pid)
        );
        let [p50, p99] = [0.5, 0.99].map(|q| quantile(&ages, q));
        println!(
            "@figure\tstate age at the client, {CLIENTS} × {hz} Hz {encoding}\tp50 {p50:.0} µs, p99 {p99:.0} µs\tp99 < 3000 µs"
        );
        let goal = if hz == 60 {
            "< 5% of a core (issue 15)"
        } else {
            "≤ 1.15× the bare-socket floor in the same run (issue 15)"
        };
        println!(
            "@figure\tserver CPU, {CLIENTS} × {hz} Hz {encoding}\t{:.1}% of a core, RSS {:.1} MB\t{goal}",
            cpu * 100.0,
            rss_mb(pid)
        );
    }

    floor_row(fast, &at_1khz);

    // Jog to state: a jog over the WebSocket, until a state frame shows the new target.
    let server = Server::start(&[]);
    std::thread::sleep(Duration::from_millis(1500));
    let mut socket = connect(&server.ws("/ws?hz=1000"));
    let mut trips = Vec::new();
    for k in 0..200 {
        let dz = if k % 2 == 0 { 0.0005 } else { -0.0005 };
        let before: u64 = loop {
            if let Ok(Message::Text(t)) = socket.read()
                && t.contains("\"type\":\"state\"")
            {
                break number(&t, "\"seq\"").unwrap_or(0);
            }
        };
        let sent = Instant::now();
        socket
            .send(Message::text(format!(r#"{{"type":"jog","dz":{dz}}}"#)))
            .expect("send");
        let mut acked = false;
        loop {
            let Ok(Message::Text(t)) = socket.read() else {
                continue;
            };
            if t.contains("\"type\":\"ack\"") {
                acked = true;
            } else if acked
                && t.contains("\"type\":\"state\"")
                && number(&t, "\"seq\"").unwrap_or(0) > before
            {
                // The first state after the ack carries the new target.
                trips.push(sent.elapsed().as_secs_f64() * 1e6);
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    trips.sort_by(f64::total_cmp);
    println!(
        "| jog → state round trip (µs) | {:.0} | {:.0} | {:.0} | {:.0} | {} jogs |",
        quantile(&trips, 0.5),
        quantile(&trips, 0.99),
        quantile(&trips, 0.999),
        trips.last().copied().unwrap_or(f64::NAN),
        trips.len()
    );
    println!(
        "@figure\tjog → state round trip\tp50 {:.0} µs, p99 {:.0} µs\tp99 < 3000 µs (ours: a few loop periods)",
        quantile(&trips, 0.5),
        quantile(&trips, 0.99)
    );
}

/// The bare-socket floor at 50 clients × 1 kHz, run now (so on the same machine in the same state),
/// and each encoding's CPU at that load as a multiple of it; a note where the script is not here.
fn floor_row(seconds: u64, at_1khz: &[(&str, f64)]) {
    let anchors = std::env::var_os("DELTA_ANCHORS").map_or_else(
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/anchors"),
        std::path::PathBuf::from,
    );
    let script = anchors.join("floor/run.py");
    if !script.is_file() {
        println!(
            "| bare-socket floor, {CLIENTS} × 1 kHz | not measured: no {} | | | | |",
            script.display()
        );
        return;
    }
    let output = std::process::Command::new("python3")
        .arg(&script)
        .args(["--n", &CLIENTS.to_string(), "--rate", "1000", "--seconds"])
        .arg(seconds.to_string())
        .output();
    let floor = output
        .ok()
        .and_then(|o| serde_json::from_slice::<serde_json::Value>(&o.stdout).ok())
        .and_then(|v| v["sender_cpu_pct"].as_f64());
    let Some(floor) = floor else {
        println!(
            "| bare-socket floor, {CLIENTS} × 1 kHz | {} failed | | | | |",
            script.display()
        );
        return;
    };
    println!(
        "| bare-socket floor, {CLIENTS} × 1 kHz | {floor:.1}% of a core | | | | 600 B per send(), no framing |"
    );
    for (encoding, cpu) in at_1khz {
        let ratio = cpu * 100.0 / floor;
        println!(
            "| server CPU / floor, {CLIENTS} × 1 kHz {encoding} | {ratio:.2}× | | | | goal ≤ 1.15× |"
        );
        println!(
            "@figure\tserver CPU / bare-socket floor, {CLIENTS} × 1 kHz {encoding}\t{ratio:.2}× ({:.1}% / {floor:.1}%)\t≤ 1.15× (issue 15)",
            cpu * 100.0
        );
    }
}
