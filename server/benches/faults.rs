//! Fault detection on the real server, in wall-clock time: each injected kind on the release
//! server running the 4 mm circle at a 0.5 s period, with the state streamed to a client at 1 kHz.
//! `spring_broken` is injected at rest instead (both spring checks judge a robot held still:
//! docs/FAULTS.md), with the default settings, the current limit on (check 7b finds it pinned on
//! its stop), and once more with the limit turned off (check 7). For each run it takes the
//! answer's `t_ns` (the first cycle the fault acted in) and the first streamed state that names
//! the fault, and reports the time and the loop cycles (`seq`) between them.
//!
//! `cargo bench -p delta-server --bench faults` (or `cargo xtask bench`); about a minute. The
//! detection in loop cycles is asserted by delta-core's tests (`plausibility_tests`); this is the
//! same on the real loop, clock and stream.

use std::net::TcpStream;
use std::time::{Duration, Instant};

mod common;

use common::Server;
use serde_json::Value;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// One row of the table: the kind, its body (joint 0), and whether the current limit stays on
/// (the default).
struct Case {
    kind: &'static str,
    body: &'static str,
    current_limit: bool,
}

impl Case {
    const fn on(kind: &'static str, body: &'static str) -> Self {
        Self {
            kind,
            body,
            current_limit: true,
        }
    }

    /// The row's name: the kind, and the limit where it is off.
    fn label(&self) -> String {
        if self.current_limit {
            self.kind.to_owned()
        } else {
            format!("{}, current limit off", self.kind)
        }
    }
}

const CASES: &[Case] = &[
    Case::on(
        "encoder_jump",
        r#"{"kind":"encoder_jump","joint":0,"counts":40}"#,
    ),
    Case::on("encoder_stuck", r#"{"kind":"encoder_stuck","joint":0}"#),
    Case::on("coil_open", r#"{"kind":"coil_open","joint":0}"#),
    Case::on(
        "driver_saturated",
        r#"{"kind":"driver_saturated","joint":0}"#,
    ),
    Case::on(
        "current_sensor_stuck",
        r#"{"kind":"current_sensor_stuck","joint":0}"#,
    ),
    Case::on(
        "current_sensor_drift",
        r#"{"kind":"current_sensor_drift","joint":0,"amps_per_s":5.0}"#,
    ),
    Case::on("link_stall", r#"{"kind":"link_stall"}"#),
    Case::on("spring_broken", r#"{"kind":"spring_broken","joint":0}"#),
    // Check 7's figure, the one this table had before check 7b (four more runs at rest: seconds).
    Case {
        kind: "spring_broken",
        body: r#"{"kind":"spring_broken","joint":0}"#,
        current_limit: false,
    },
];

/// Runs per kind, each at another phase of the circle.
const RUNS: usize = 4;

/// A drift is timed from when it passes the monitor's stated threshold: 0.15 A at 5 A/s.
const DRIFT_THRESHOLD_S: f64 = 0.15 / 5.0;

type Socket = WebSocket<MaybeTlsStream<TcpStream>>;

fn post(server: &Server, path: &str, body: &str) -> Value {
    let mut r = ureq::post(format!("{}{path}", server.base))
        .header("content-type", "application/json")
        .send(body)
        .expect("POST");
    let text = r.body_mut().read_to_string().expect("body");
    serde_json::from_str(&text).unwrap_or(Value::String(text))
}

/// The next state frame.
fn next_state(socket: &mut Socket) -> Value {
    loop {
        if let Ok(Message::Text(text)) = socket.read()
            && let Ok(v) = serde_json::from_str::<Value>(&text)
            && v["type"] == "state"
        {
            return v;
        }
    }
}

/// Reads states until `until` holds for one (or `timeout` passes).
fn wait(socket: &mut Socket, timeout: Duration, until: impl Fn(&Value) -> bool) -> Option<Value> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        let s = next_state(socket);
        if until(&s) {
            return Some(s);
        }
    }
    None
}

/// One run: (wall-clock ms, loop cycles) from onset to the first streamed state naming a fault.
fn run(case: &Case, phase: usize) -> Option<(f64, u64)> {
    let Case {
        kind,
        body,
        current_limit,
    } = *case;
    let server = Server::start(&[]);
    let mut socket = tungstenite::connect(server.ws("/ws?hz=1000"))
        .expect("connect")
        .0;
    let ready = wait(&mut socket, Duration::from_secs(10), |s| {
        s["startup"] == "ready" && s["setpoint"] == s["target"]
    })?;
    let t0 = ready["t"].as_f64().unwrap_or(0.0);
    if !current_limit {
        post(&server, "/api/compliance", r#"{"enabled":false}"#);
    }
    // At rest, a spring's run differs only in the loop's timing from one phase to the next.
    let settle = if kind == "spring_broken" {
        0.5
    } else {
        post(
            &server,
            "/api/trajectory",
            r#"{"kind":"circle","radius":0.004,"period":0.5}"#,
        );
        0.6 + phase as f64 * 0.125
    };
    wait(&mut socket, Duration::from_secs(10), |s| {
        s["t"].as_f64().unwrap_or(0.0) >= t0 + settle
    })?;
    let reply = post(&server, "/api/faults", body);
    let onset = reply["t_ns"].as_u64()?;
    // The fault is listed as acted out.
    let listed = server.get("/api/faults");
    let kinds: Vec<&str> = listed["faults"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f["kind"].as_str())
        .collect();
    assert!(kinds.contains(&kind), "{kind} not in {listed}");
    // The onset cycle: the first frame stamped at or after the answer's t_ns (its own stamp).
    let mut onset_seq = None;
    let start = Instant::now();
    let caught = loop {
        if start.elapsed() > Duration::from_secs(5) {
            return None;
        }
        let s = next_state(&mut socket);
        if onset_seq.is_none() && s["t_ns"].as_u64().is_some_and(|t| t >= onset) {
            onset_seq = s["seq"].as_u64();
        }
        if s["fault"].is_object() {
            break s;
        }
    };
    let seen = caught["t_ns"].as_u64()?;
    let ms = seen.saturating_sub(onset) as f64 * 1e-6;
    // Counted as the core tests count: the onset cycle is cycle 1.
    let cycles = caught["seq"].as_u64()? + 1 - onset_seq?;
    Some((ms, cycles))
}

fn main() {
    println!("| fault | runs | wall clock ms (median / max) | loop cycles (max) | goal |");
    println!("|---|---|---|---|---|");
    for case in CASES {
        let (kind, label) = (case.kind, case.label());
        let mut ms = Vec::new();
        let mut cycles = Vec::new();
        for phase in 0..RUNS {
            match run(case, phase) {
                Some((m, c)) => {
                    ms.push(m);
                    cycles.push(c);
                }
                None => println!("{label}: run {phase} not detected within 5 s"),
            }
        }
        ms.sort_by(f64::total_cmp);
        let median = ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN);
        let max = ms.last().copied().unwrap_or(f64::NAN);
        let worst = cycles.iter().max().copied().unwrap_or(0);
        let (goal, measured) = match kind {
            "current_sensor_drift" => (
                "≤ 100 ms after the 0.15 A threshold (30 ms at 5 A/s)".to_owned(),
                format!(
                    "{median:.1} / {max:.1} from onset, {:.1} after the threshold",
                    max - DRIFT_THRESHOLD_S * 1e3
                ),
            ),
            "spring_broken" => (
                "≤ 500 ms at rest".to_owned(),
                format!("{median:.1} / {max:.1}"),
            ),
            _ => ("≤ 10 ms".to_owned(), format!("{median:.1} / {max:.1}")),
        };
        println!(
            "| {label} | {}/{RUNS} | {measured} | {worst} | {goal} |",
            ms.len()
        );
        println!("@figure\tfault detection, {label} (server, 1 kHz stream)\t{measured} ms\t{goal}");
    }
}
