//! The board's watchdog is the session's option: every `Config` carries it, and the board acts on
//! it (`serve --watchdog-ms`).

use super::*;

#[test]
fn every_config_carries_the_options_watchdog_and_the_board_trips_at_it() {
    for watchdog_ms in [crate::link::config::DEFAULT_WATCHDOG_MS, 10, 500, 1000] {
        let mut bench = Bench::ready(SessionOptions {
            watchdog_ms,
            ..options()
        });
        bench.demand = joints(0.1);
        bench.until(500, |b| b.b.mode == Mode::JointPid);
        bench.ms(5);
        let sent: Vec<u16> = bench
            .b
            .received
            .iter()
            .filter_map(|m| match m {
                Message::Config(c) => Some(c.watchdog_ms),
                _ => None,
            })
            .collect();
        // The idle one, homing's and the driving one at least.
        assert!(sent.len() >= 3, "{sent:?}");
        assert!(sent.iter().all(|&ms| ms == watchdog_ms), "{sent:?}");
        // The link goes quiet: the board stops its coils by itself after its watchdog.
        bench.connected = false;
        let quiet = bench.until(2000, |b| b.b.faults.contains(FaultBits::WATCHDOG));
        let ms = u64::from(watchdog_ms);
        assert!(
            (ms..=ms + 2).contains(&quiet),
            "{watchdog_ms} ms: {quiet} ms"
        );
    }
}
