//! How far behind the server the app takes in its stream, and what it does when it falls behind.
//!
//! A client that reads its WebSocket slower than the server writes falls behind quietly: the
//! frames queue in the client's TCP receive buffer, which on loopback grows to megabytes (tens of
//! seconds of stream), while the view shows ever older states. Once the buffer is full the
//! server's write waits, and after three seconds the server gives the socket up as stalled and
//! closes it; the app reconnects, and a key pressed in between is dropped ("not connected"). The
//! full-rate traces are most of the stream: 1 kHz samples, about 300 KB/s of JSON, against about
//! 90 KB/s of state frames at 60 Hz. Headless Chromium on SwiftShader with one free core took in
//! about half of it, fell 20 s behind in 45 s and was closed; without the traces it kept up.
//!
//! So the app measures its lag from the states' wall-clock stamps, turns the traces off when it is
//! more than [`SHED_AFTER_S`] behind (the plots then draw the state frames), and asks for them
//! again once it has stayed within [`CAUGHT_UP_S`] for [`RESUME_AFTER_S`].

/// Lag beyond which the traces are turned off, s.
pub const SHED_AFTER_S: f64 = 1.0;
/// Lag within which the app counts as keeping up, s.
pub const CAUGHT_UP_S: f64 = 0.25;
/// How long the app must keep up before it asks for the traces again, s.
pub const RESUME_AFTER_S: f64 = 10.0;

/// Whether the full-rate traces flow.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
enum Traces {
    /// Not asked for: no live link, a replay, or no hello yet.
    #[default]
    Off,
    /// Asked for.
    On,
    /// Turned off for lag; keeping up since the given app time, if it is.
    Shed { keeping_up_since: Option<f64> },
}

/// The stream's lag on one link, and the traces' switch.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StreamLag {
    /// The least (app clock − server clock) over the states of this link, s: the freshest frame's,
    /// so the difference of the clocks' origins drops out.
    offset: Option<f64>,
    /// The last state's lag behind the freshest one, s.
    lag: f64,
    traces: Traces,
}

impl StreamLag {
    /// The traces were asked for (by the hello of a live link).
    pub fn traces_asked(&mut self) {
        self.traces = Traces::On;
    }

    /// A state stamped `t_ns` (ns since the Unix epoch at the server; 0 when it has no clock) was
    /// taken in at app time `now`, s.
    pub fn observe(&mut self, now: f64, t_ns: u64) {
        if t_ns == 0 || !now.is_finite() {
            return;
        }
        let behind = now - t_ns as f64 * 1e-9;
        let offset = self.offset.map_or(behind, |o| o.min(behind));
        self.offset = Some(offset);
        self.lag = behind - offset;
    }

    /// The last state's lag, s.
    pub fn lag(&self) -> f64 {
        self.lag
    }

    /// True while the traces are off for lag.
    pub fn shed(&self) -> bool {
        matches!(self.traces, Traces::Shed { .. })
    }

    /// The traces request due at app time `now`, if any: off (false) when the app fell behind, on
    /// (true) when it has kept up long enough since.
    pub fn switch(&mut self, now: f64) -> Option<bool> {
        match self.traces {
            Traces::On if self.lag > SHED_AFTER_S => {
                self.traces = Traces::Shed {
                    keeping_up_since: None,
                };
                Some(false)
            }
            Traces::Shed { keeping_up_since } => {
                let since = (self.lag <= CAUGHT_UP_S).then(|| keeping_up_since.unwrap_or(now));
                if since.is_some_and(|since| now - since >= RESUME_AFTER_S) {
                    self.traces = Traces::On;
                    return Some(true);
                }
                self.traces = Traces::Shed {
                    keeping_up_since: since,
                };
                None
            }
            Traces::On | Traces::Off => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Server stamps for app time `now` when the stream runs `lag` s behind (clocks 1000 s apart).
    fn stamp(now: f64, lag: f64) -> u64 {
        ((1000.0 + now - lag) * 1e9) as u64
    }

    #[test]
    fn lag_is_measured_from_the_freshest_frame() {
        let mut l = StreamLag::default();
        l.observe(0.0, stamp(0.0, 0.3));
        assert_eq!(l.lag(), 0.0, "the first frame is the reference");
        l.observe(1.0, stamp(1.0, 0.0));
        assert!(
            l.lag().abs() < 1e-6,
            "a fresher frame becomes the reference"
        );
        l.observe(2.0, stamp(2.0, 0.5));
        assert!((l.lag() - 0.5).abs() < 1e-6, "{}", l.lag());
        l.observe(3.0, 0);
        assert!((l.lag() - 0.5).abs() < 1e-6, "no clock: no measurement");
    }

    #[test]
    fn traces_go_off_behind_and_on_again_after_keeping_up() {
        let mut l = StreamLag::default();
        l.observe(0.0, stamp(0.0, 0.0));
        l.observe(1.0, stamp(1.0, 2.0));
        assert_eq!(l.switch(1.0), None, "never asked for, nothing to turn off");
        l.traces_asked();
        assert_eq!(l.switch(1.0), Some(false));
        assert!(l.shed());
        assert_eq!(l.switch(1.1), None, "once");
        l.observe(2.0, stamp(2.0, 0.1));
        assert_eq!(l.switch(2.0), None);
        l.observe(6.0, stamp(6.0, 0.5));
        assert_eq!(l.switch(6.0), None, "behind again: the wait starts over");
        l.observe(7.0, stamp(7.0, 0.0));
        assert_eq!(l.switch(7.0), None);
        assert_eq!(l.switch(7.0 + RESUME_AFTER_S - 0.1), None);
        assert_eq!(l.switch(7.0 + RESUME_AFTER_S), Some(true));
        assert!(!l.shed());
    }
}
