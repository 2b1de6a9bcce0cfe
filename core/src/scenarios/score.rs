//! Scores for a tracked trajectory that a poor loop fails: time-indexed tracking error and contour
//! error, each as RMS and maximum, checked against stated thresholds.
//!
//! - **Tracking error** e(t) = ‖p(t) − p_ref(t)‖, the platform against the reference *of the same
//!   instant*. A loop that follows the right path late scores badly here.
//! - **Contour error** d(t) = distance from p(t) to the reference *path* (for a circle, to the circle
//!   in 3-D). It judges the shape only: a pure lag scores zero, as the old radial error did.
//!
//! Both are needed: contour alone passes a lagging loop, tracking alone cannot tell lag from a
//! distorted path.

use serde::Serialize;

/// RMS and largest tracking and contour errors of a run, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackingScore {
    /// RMS of ‖p(t) − p_ref(t)‖.
    pub tracking_rms: f64,
    /// Largest ‖p(t) − p_ref(t)‖.
    pub tracking_max: f64,
    /// RMS distance to the reference path.
    pub contour_rms: f64,
    /// Largest distance to the reference path.
    pub contour_max: f64,
}

/// The largest errors a run may have and pass, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// Largest RMS tracking error.
    pub tracking_rms: f64,
    /// Largest tracking error.
    pub tracking_max: f64,
    /// Largest RMS contour error.
    pub contour_rms: f64,
    /// Largest contour error.
    pub contour_max: f64,
}

/// The VCA paper's 4 mm circle (4 s per lap, 6.3 mm/s along it). The paper gives no figure (its
/// Fig. 8 only says "a decent accuracy"), so the thresholds are set from what the joint loop can
/// resolve and what a user would call following the circle:
///
/// - tracking RMS 0.25 mm, max 0.4 mm: about 4 and 6 encoder counts at the platform (one count,
///   0.045°, moves it 45-75 µm), 40 ms and 64 ms of lag along the circle, 6% and 10% of the radius.
///   A loop 0.8 mm late (127 ms, 20% of the radius) fails both by a factor of 2-3.
/// - contour RMS 0.15 mm, max 0.3 mm: the radial limits the circle has always had.
pub const CIRCLE: Thresholds = Thresholds {
    tracking_rms: 0.25e-3,
    tracking_max: 0.4e-3,
    contour_rms: 0.15e-3,
    contour_max: 0.3e-3,
};

impl TrackingScore {
    /// The score of `(tracking error, contour error)` pairs, m.
    pub fn of(errors: impl IntoIterator<Item = (f64, f64)>) -> Self {
        let (mut t2, mut c2, mut t_max, mut c_max, mut n) = (0.0, 0.0, 0.0f64, 0.0f64, 0usize);
        for (t, c) in errors {
            t2 += t * t;
            c2 += c * c;
            t_max = t_max.max(t.abs());
            c_max = c_max.max(c.abs());
            n += 1;
        }
        let n = n.max(1) as f64;
        Self {
            tracking_rms: (t2 / n).sqrt(),
            tracking_max: t_max,
            contour_rms: (c2 / n).sqrt(),
            contour_max: c_max,
        }
    }

    /// Whether every figure is within `limits`; if not, each one that is over, for people.
    pub fn check(&self, limits: &Thresholds) -> Result<(), Vec<String>> {
        let over: Vec<String> = [
            ("tracking RMS", self.tracking_rms, limits.tracking_rms),
            ("tracking max", self.tracking_max, limits.tracking_max),
            ("contour RMS", self.contour_rms, limits.contour_rms),
            ("contour max", self.contour_max, limits.contour_max),
        ]
        .into_iter()
        // NaN is over every limit: a run that produced one does not pass.
        .filter(|(_, value, limit)| value.is_nan() || value > limit)
        .map(|(name, value, limit)| {
            format!("{name} {:.3} mm over {:.3} mm", value * 1e3, limit * 1e3)
        })
        .collect();
        if over.is_empty() { Ok(()) } else { Err(over) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_figure_over_its_limit_is_named() {
        let s = TrackingScore::of([(0.1e-3, 0.1e-3), (0.5e-3, 0.1e-3)]);
        assert!((s.tracking_max - 0.5e-3).abs() < 1e-15);
        assert!((s.tracking_rms - (0.13e-6f64).sqrt()).abs() < 1e-12);
        let over = s.check(&CIRCLE).expect_err("max is over");
        assert_eq!(over.len(), 2, "{over:?}");
        assert!(over[0].starts_with("tracking RMS") && over[1].starts_with("tracking max"));
        assert!(TrackingScore::of([(0.1e-3, 0.1e-3)]).check(&CIRCLE).is_ok());
        let nan = TrackingScore::of([(f64::NAN, 0.0)]);
        assert!(nan.check(&CIRCLE).is_err(), "NaN never passes");
    }
}
