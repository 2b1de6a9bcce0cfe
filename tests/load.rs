//! Fifty viewers at 60 Hz against the 1 kHz loop, and one stalled client among them: the loop keeps
//! cycling, every viewer gets its frames in order, and the stalled one is dropped, not waited for.
//!
//! What the clients cost the loop in period jitter and overruns is a speed figure, measured by the
//! `serve` bench (`cargo xtask bench`, docs/SERVER.md) in a release build on a quiet machine; this test
//! runs a debug build beside the rest of CI and checks only what must hold on any machine.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::common::ws::{connect, next};
use crate::common::{Server, machine};
use serde_json::Value;

const CLIENTS: usize = 50;
const LOAD: Duration = Duration::from_secs(30);

fn metrics(server: &Server) -> Value {
    let (status, body) = server.get("/api/metrics");
    assert_eq!(status, 200);
    serde_json::from_str(&body).expect("metrics")
}

fn overruns(m: &Value) -> u64 {
    m["loop"]["overruns"].as_u64().expect("overruns")
}

fn cycles(m: &Value) -> u64 {
    m["loop"]["cycles"].as_u64().expect("cycles")
}

/// What one viewer saw.
struct Seen {
    frames: u64,
    in_order: bool,
    dropped: u64,
}

#[test]
fn fifty_clients_and_a_stalled_one_change_nothing_for_the_loop_or_each_other() {
    let _machine = machine::alone();
    let server = Server::start();
    std::thread::sleep(Duration::from_secs(1));

    // One client that asks for every sample and never reads.
    let stalled = connect(&format!("{}?hz=1000", server.ws_url()));
    let done = Arc::new(AtomicBool::new(false));
    let viewers: Vec<_> = (0..CLIENTS)
        .map(|_| {
            let url = server.ws_url();
            let done = done.clone();
            std::thread::spawn(move || {
                let mut socket = connect(&url);
                let mut seen = Seen {
                    frames: 0,
                    in_order: true,
                    dropped: 0,
                };
                let mut last = 0u64;
                while !done.load(Ordering::Relaxed) {
                    let frame = next(&mut socket);
                    match frame["type"].as_str() {
                        Some("state") => {
                            let seq = frame["seq"].as_u64().unwrap_or(0);
                            seen.in_order &= seq > last;
                            last = seq;
                            seen.frames += 1;
                        }
                        Some("dropped") => seen.dropped += frame["frames"].as_u64().unwrap_or(0),
                        _ => {}
                    }
                }
                seen
            })
        })
        .collect();
    std::thread::sleep(Duration::from_secs(1));
    let before = metrics(&server);
    let start = Instant::now();
    std::thread::sleep(LOAD);
    let during = metrics(&server);
    let elapsed = start.elapsed().as_secs_f64();
    done.store(true, Ordering::Relaxed);
    let seen: Vec<Seen> = viewers
        .into_iter()
        .map(|v| v.join().expect("viewer"))
        .collect();

    for (i, s) in seen.iter().enumerate() {
        assert!(s.in_order, "viewer {i}: frames out of order");
        assert_eq!(s.dropped, 0, "viewer {i} lost frames");
        // Half the asked-for rate: a viewer starved by the others, or blocked behind the stalled
        // client, would get none.
        let expected = 60.0 * elapsed;
        assert!(
            s.frames as f64 >= 0.5 * expected,
            "viewer {i}: {} frames in {elapsed:.1} s",
            s.frames
        );
    }
    // The loop kept running its own cycles: one that waited on a client's socket would stall for as
    // long as that client does. The stats are published every 250 ms, hence the slack; cycles skipped
    // on a busy machine are counted as overruns, not run, so half the nominal count is the floor.
    let nominal_us = during["loop"]["nominal_us"].as_f64().expect("nominal");
    let ran = cycles(&during) - cycles(&before);
    let skipped = overruns(&during) - overruns(&before);
    let nominal = elapsed * 1e6 / nominal_us;
    eprintln!(
        "{ran} cycles and {skipped} overruns in {elapsed:.1} s under load ({nominal:.0} nominal)"
    );
    assert!(
        ran as f64 >= 0.5 * (nominal - 500.0),
        "the loop ran {ran} cycles in {elapsed:.1} s ({nominal:.0} nominal)"
    );
    // The stalled client was cut off, with its losses counted; the viewers remain.
    let list = during["clients"]["list"].as_array().expect("clients");
    assert!(
        list.len() <= CLIENTS,
        "the stalled client was disconnected: {} connected",
        list.len()
    );
    assert!(
        list.iter().all(|c| c["dropped"] == 0),
        "no viewer lost frames"
    );
    drop(stalled);
}
