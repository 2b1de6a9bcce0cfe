//! Fifty viewers at 60 Hz against the 1 kHz loop, and one stalled client among them: the loop does not
//! notice them, every viewer gets its frames in order, and the stalled one is dropped, not waited for.

mod common;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::Server;
use common::ws::{connect, next};
use serde_json::Value;

const CLIENTS: usize = 50;
const LOAD: Duration = Duration::from_secs(30);
const BASELINE: Duration = Duration::from_secs(10);

fn metrics(server: &Server) -> Value {
    let (status, body) = server.get("/api/metrics");
    assert_eq!(status, 200);
    serde_json::from_str(&body).expect("metrics")
}

fn overruns(m: &Value) -> u64 {
    m["loop"]["overruns"].as_u64().expect("overruns")
}

/// What one viewer saw.
struct Seen {
    frames: u64,
    in_order: bool,
    dropped: u64,
}

#[test]
fn fifty_clients_and_a_stalled_one_change_nothing_for_the_loop_or_each_other() {
    let server = Server::start();
    std::thread::sleep(Duration::from_secs(1));

    // The loop on its own, for comparison.
    let before = overruns(&metrics(&server));
    std::thread::sleep(BASELINE);
    let baseline = overruns(&metrics(&server)) - before;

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
    let start_overruns = overruns(&metrics(&server));
    let start = Instant::now();
    std::thread::sleep(LOAD);
    let during = metrics(&server);
    let loaded = overruns(&during) - start_overruns;
    let elapsed = start.elapsed().as_secs_f64();
    done.store(true, Ordering::Relaxed);
    let seen: Vec<Seen> = viewers
        .into_iter()
        .map(|v| v.join().expect("viewer"))
        .collect();

    for (i, s) in seen.iter().enumerate() {
        assert!(s.in_order, "viewer {i}: frames out of order");
        assert_eq!(s.dropped, 0, "viewer {i} lost frames");
        let expected = 60.0 * elapsed;
        assert!(
            s.frames as f64 >= 0.9 * expected,
            "viewer {i}: {} frames in {elapsed:.1} s",
            s.frames
        );
    }
    // No overruns the clients caused: no more than the idle loop's rate allows (with slack for a
    // busy machine).
    let allowed = 3 * baseline * (LOAD.as_secs() / BASELINE.as_secs()) + 5;
    assert!(
        loaded <= allowed,
        "{loaded} overruns under load, {baseline} in {BASELINE:?} idle"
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
