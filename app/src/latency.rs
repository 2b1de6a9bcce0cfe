//! How fresh what the operator sees is, for the top bar's latency indicator:
//!
//! - the state's age: the app's wall clock now less the frame's `t_ns` (the server's wall clock,
//!   ns since the Unix epoch, when the loop took the sample), smoothed. On one machine the two
//!   clocks are one; across machines it also carries their offset, which NTP keeps to a few ms.
//!   A frame stamped 0 (a simulation faster than real time) has no age;
//! - the jog round trip: from sending a step jog to the first state whose target shows it,
//!   app clock only, so no clock offset enters.
//!
//! (The stream's lag behind itself, [`crate::lag`], is a third measure: it needs no common clock
//! but cannot see a constant delay.)

use delta_core::protocol::State;

/// Weight of a new sample in the smoothed age (an exponential average over about 10 frames).
const SMOOTHING: f64 = 0.1;
/// A jog whose target never shows (clamped at the workspace edge, refused) is forgotten after
/// this long, s.
const GIVE_UP_S: f64 = 2.0;

/// The latency indicator's two numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Latency {
    /// The smoothed age of the states, s.
    age: Option<f64>,
    /// A jog sent and not yet seen: when (app clock, s) and the target before it.
    pending: Option<(f64, [f64; 3])>,
    /// The last jog's round trip, s.
    round_trip: Option<f64>,
}

impl Latency {
    /// A state arrived at app time `now` (s) and wall-clock time `wall_s` (s since the Unix
    /// epoch, none where the platform has no clock).
    pub fn observe(&mut self, state: &State, now: f64, wall_s: Option<f64>) {
        if let Some(wall) = wall_s
            && state.t_ns > 0
        {
            let age = wall - state.t_ns as f64 * 1e-9;
            if age.is_finite() {
                self.age = Some(self.age.map_or(age, |a| a + SMOOTHING * (age - a)));
            }
        }
        if let Some((sent, before)) = self.pending {
            if state.target != before {
                self.round_trip = Some(now - sent);
                self.pending = None;
            } else if now - sent > GIVE_UP_S {
                self.pending = None;
            }
        }
    }

    /// A step jog was sent at app time `now`, with the target at `target` before it (m).
    pub fn jog_sent(&mut self, now: f64, target: Option<[f64; 3]>) {
        if self.pending.is_none()
            && let Some(target) = target
        {
            self.pending = Some((now, target));
        }
    }

    /// The smoothed state age, ms.
    pub fn age_ms(&self) -> Option<f64> {
        self.age.map(|a| a * 1e3)
    }

    /// The last jog round trip, ms.
    pub fn round_trip_ms(&self) -> Option<f64> {
        self.round_trip.map(|r| r * 1e3)
    }

    /// "state 12 ms · jog 35 ms", with dashes for what is not measured yet.
    pub fn summary(&self) -> String {
        let ms = |v: Option<f64>| v.map_or_else(|| "–".to_owned(), |v| format!("{v:.0} ms"));
        format!(
            "state {} · jog {}",
            ms(self.age_ms()),
            ms(self.round_trip_ms())
        )
    }
}

/// The wall clock, s since the Unix epoch: the system clock natively, `performance.timeOrigin +
/// performance.now()` in the browser.
pub fn wall_clock_s() -> Option<f64> {
    #[cfg(target_arch = "wasm32")]
    {
        let performance = web_sys::window()?.performance()?;
        Some((performance.time_origin() + performance.now()) * 1e-3)
    }
    #[cfg(not(target_arch = "wasm32"))]
    {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .ok()
            .map(|d| d.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stamped(t_s: f64, target: [f64; 3]) -> State {
        let snapshot = delta_core::protocol::Snapshot {
            target,
            ..Default::default()
        };
        State::stamped(snapshot, (t_s * 1e9) as u64)
    }

    #[test]
    fn the_age_is_smoothed_and_unstamped_frames_have_none() {
        let mut l = Latency::default();
        l.observe(&stamped(0.0, [0.0; 3]), 0.0, Some(100.0));
        assert_eq!(l.age_ms(), None);
        l.observe(&stamped(100.0, [0.0; 3]), 0.0, Some(100.010));
        assert!((l.age_ms().expect("age") - 10.0).abs() < 1e-3);
        l.observe(&stamped(100.0, [0.0; 3]), 0.0, Some(100.110));
        assert!((l.age_ms().expect("age") - 20.0).abs() < 1e-3, "{l:?}");
        assert_eq!(l.summary(), "state 20 ms · jog –");
    }

    #[test]
    fn a_jog_round_trip_ends_at_the_first_state_that_shows_it() {
        let mut l = Latency::default();
        l.jog_sent(1.0, Some([0.0; 3]));
        l.jog_sent(1.01, Some([0.0; 3]));
        l.observe(&stamped(0.0, [0.0; 3]), 1.02, None);
        assert_eq!(l.round_trip_ms(), None);
        l.observe(&stamped(0.0, [1e-3, 0.0, 0.0]), 1.035, None);
        assert!((l.round_trip_ms().expect("round trip") - 35.0).abs() < 1e-6);
        // A jog that never shows is given up, keeping the last round trip.
        l.jog_sent(2.0, Some([1e-3, 0.0, 0.0]));
        l.observe(&stamped(0.0, [1e-3, 0.0, 0.0]), 5.0, None);
        l.observe(&stamped(0.0, [2e-3, 0.0, 0.0]), 5.1, None);
        assert!((l.round_trip_ms().expect("round trip") - 35.0).abs() < 1e-6);
    }
}
