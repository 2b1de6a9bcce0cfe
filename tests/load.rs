//! Fifty viewers at 60 Hz against the 1 kHz loop, and one stalled client among them: the loop keeps
//! cycling, every viewer gets its frames in order, and the stalled one is dropped, not waited for.
//!
//! What the clients cost the loop in period jitter and overruns is a speed figure, measured by the
//! `serve` bench (`cargo xtask bench`, docs/SERVER.md) in a release build on a quiet machine; this test
//! runs a debug build beside the rest of CI and checks only what must hold on any machine, timed by
//! the loop's own clock (`t`) and cycle count (`seq`), never by this test's.

use std::collections::BTreeSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use crate::common::wait::poll_for;
use crate::common::ws::{connect, local_addr, next};
use crate::common::{Server, TIMEOUT, loop_time, machine, seq, wait_for};
use serde_json::Value;

const CLIENTS: usize = 50;
/// The measured window, s of loop time.
const LOAD_S: f64 = 30.0;
/// The viewers' stream rate, Hz (the default).
const HZ: f64 = 60.0;

/// A state frame a viewer got.
struct Frame {
    /// Loop cycle.
    seq: u64,
    /// Loop time, s.
    t: f64,
    /// Frames the server said it dropped for this viewer since the one before.
    lost_before: u64,
}

/// A viewer: connects, says where from once the server has counted it (its hello), then reads
/// every frame until it has one from cycle `until` on.
fn viewer(url: String, connected: mpsc::SyncSender<String>, until: Arc<AtomicU64>) -> Vec<Frame> {
    let mut socket = connect(&url);
    assert_eq!(next(&mut socket)["type"], "hello");
    connected.send(local_addr(&socket)).expect("report");
    let (mut frames, mut lost) = (Vec::new(), 0);
    loop {
        let frame = next(&mut socket);
        match frame["type"].as_str() {
            Some("state") => {
                frames.push(Frame {
                    seq: seq(&frame),
                    t: loop_time(&frame),
                    lost_before: std::mem::take(&mut lost),
                });
                if seq(&frame) >= until.load(Ordering::Relaxed) {
                    return frames;
                }
            }
            Some("dropped") => lost += frame["frames"].as_u64().expect("frames"),
            _ => {}
        }
    }
}

/// The clients the server lists, as `address @ rate`.
fn listed(m: &Value) -> BTreeSet<String> {
    m["clients"]["list"]
        .as_array()
        .expect("clients")
        .iter()
        .map(|c| {
            client(
                c["addr"].as_str().expect("addr"),
                c["hz"].as_f64().expect("hz"),
            )
        })
        .collect()
}

fn client(addr: &str, hz: f64) -> String {
    format!("{addr} @ {hz} Hz")
}

/// Fails unless the server lists exactly the clients `expected`, saying which it lists that it
/// should not and which it leaves out.
fn assert_lists(listed: &BTreeSet<String>, expected: &BTreeSet<String>, when: &str) {
    let extra: Vec<_> = listed.difference(expected).collect();
    let missing: Vec<_> = expected.difference(listed).collect();
    assert!(
        extra.is_empty() && missing.is_empty(),
        "{when}: {} clients listed, {} connected; listed but not connected: {extra:?}; connected \
         but not listed: {missing:?}",
        listed.len(),
        expected.len()
    );
}

#[test]
fn fifty_clients_and_a_stalled_one_change_nothing_for_the_loop_or_each_other() {
    let _machine = machine::heavy();
    let server = Server::start();

    let until = Arc::new(AtomicU64::new(u64::MAX));
    let (connected, addresses) = mpsc::sync_channel(CLIENTS);
    let viewers: Vec<_> = (0..CLIENTS)
        .map(|_| {
            let (url, connected, until) = (server.ws_url(), connected.clone(), until.clone());
            std::thread::Builder::new()
                .name("load-viewer".into())
                .spawn(move || viewer(url, connected, until))
                .expect("start a viewer thread")
        })
        .collect();
    let viewer_addrs: BTreeSet<String> = (0..CLIENTS)
        .map(|i| {
            addresses
                .recv_timeout(TIMEOUT)
                .unwrap_or_else(|e| panic!("viewer {i} of {CLIENTS} never connected: {e}"))
        })
        .collect();
    // One client that asks for every sample and, after its hello, never reads.
    let mut stalled = connect(&format!("{}?hz=1000", server.ws_url()));
    assert_eq!(next(&mut stalled)["type"], "hello");
    let stalled_addr = local_addr(&stalled);

    // Exactly the clients connected: the fifty viewers at 60 Hz and the stalled one at 1 kHz.
    let viewers_at_60: BTreeSet<String> = viewer_addrs.iter().map(|a| client(a, HZ)).collect();
    let mut everyone = viewers_at_60.clone();
    everyone.insert(client(&stalled_addr, 1000.0));
    assert_lists(&listed(&server.metrics()), &everyone, "at the start");

    // The window: LOAD_S of the loop's time, from the cycle the state shows now.
    let start = server.state();
    let end = poll_for(
        Duration::from_millis(200),
        Duration::from_secs_f64(2.0 * LOAD_S) + TIMEOUT,
        "the loop's clock to run the load's 30 s",
        || {
            let s = server.state();
            if loop_time(&s) >= loop_time(&start) + LOAD_S {
                Ok(s)
            } else {
                Err(s)
            }
        },
    );
    let (seq0, seq1) = (seq(&start), seq(&end));
    let (t0, t1) = (loop_time(&start), loop_time(&end));

    // The stalled client was cut off (its socket's send timed out), and the viewers remain.
    let stalled_listed = client(&stalled_addr, 1000.0);
    let after = wait_for(TIMEOUT, "the stalled client to be dropped", || {
        let listed = listed(&server.metrics());
        if listed.contains(&stalled_listed) {
            Err(listed)
        } else {
            Ok(listed)
        }
    });
    assert_lists(&after, &viewers_at_60, "once the stalled one is gone");
    // Only now may the viewers stop (and disconnect), at the window's end.
    until.store(seq1, Ordering::Relaxed);

    let seen: Vec<Vec<Frame>> = viewers
        .into_iter()
        .map(|v| v.join().expect("viewer"))
        .collect();
    let span = t1 - t0;
    let ran = seq1 - seq0;
    eprintln!(
        "the loop ran {ran} cycles in {span:.1} s of its time under load ({:.0} nominal)",
        span / 1e-3
    );
    let mut lost_in_all = 0;
    for (i, frames) in seen.iter().enumerate() {
        assert!(
            frames.windows(2).all(|w| w[1].seq > w[0].seq),
            "viewer {i}: frames out of order"
        );
        // Counted in the window only, by the loop's cycle. Sent: what the viewer got, and what the
        // server dropped for it in between and said so (a viewer thread a busy machine holds back
        // for more than 16 frames loses the oldest; on a quiet one none are lost). At most one
        // frame per 1/60 s of loop time is sent, and the viewer gets at least half that: one
        // starved by the others, or blocked behind the stalled client, would get none.
        let window: Vec<&Frame> = frames
            .iter()
            .filter(|f| (seq0..=seq1).contains(&f.seq))
            .collect();
        let lost: u64 = window.iter().skip(1).map(|f| f.lost_before).sum();
        lost_in_all += lost;
        let got = window.len() as f64;
        let sent = got + lost as f64;
        assert!(
            sent <= HZ * span + 2.0 && got >= 0.5 * HZ * span,
            "viewer {i}: got {got} frames and lost {lost} in {span:.1} s of loop time, at {HZ} Hz"
        );
        // The loop never stopped for a client: one that waited on the stalled client's socket
        // would stand still until its 3 s send timeout, and every viewer would see the gap.
        let gap = window
            .windows(2)
            .map(|w| w[1].t - w[0].t)
            .fold(0.0, f64::max);
        assert!(
            gap < 1.0,
            "viewer {i}: {gap:.3} s of loop time between two frames"
        );
    }
    eprintln!("{lost_in_all} frames dropped for slow viewers in all");
    drop(stalled);
}
