//! The loop's timing statistics: histograms of the period between cycle starts and of each cycle's
//! compute time, kept by the loop thread itself (no locks) and published a few times a second as a
//! summary that the metrics routes read.

use std::time::Duration;

use hdrhistogram::Histogram;
use serde::Serialize;

/// How often the loop publishes its summary.
pub const PUBLISH_EVERY: Duration = Duration::from_millis(250);

/// Quantiles of one histogram, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Quantiles {
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// Largest seen.
    pub max_us: f64,
}

/// The loop's timing since it started.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LoopStats {
    /// Period between cycle starts.
    #[serde(flatten)]
    pub period: Quantiles,
    /// Time each cycle's work took.
    pub compute: Quantiles,
    /// Cycles skipped because one ran past the next deadline.
    pub overruns: u64,
    /// Cycles run.
    pub cycles: u64,
    /// The nominal period, µs.
    pub nominal_us: f64,
    /// SCHED_FIFO was granted.
    pub realtime: bool,
}

/// The loop thread's own histograms, in nanoseconds.
pub struct LoopMetrics {
    period: Histogram<u64>,
    compute: Histogram<u64>,
    nominal: Duration,
    realtime: bool,
}

/// 1 ns to 10 s at 3 significant digits.
fn histogram() -> Result<Histogram<u64>, hdrhistogram::CreationError> {
    Histogram::new_with_bounds(1, 10_000_000_000, 3)
}

impl LoopMetrics {
    /// Empty histograms for a loop of period `nominal`.
    pub fn new(nominal: Duration, realtime: bool) -> Result<Self, hdrhistogram::CreationError> {
        Ok(Self {
            period: histogram()?,
            compute: histogram()?,
            nominal,
            realtime,
        })
    }

    /// Records one cycle.
    pub fn record(&mut self, period: Duration, compute: Duration) {
        let ns = |d: Duration| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX).max(1);
        // Values beyond the range saturate at its top instead of failing.
        self.period.saturating_record(ns(period));
        self.compute.saturating_record(ns(compute));
    }

    /// The summary so far.
    pub fn summary(&self, overruns: u64) -> LoopStats {
        let q = |h: &Histogram<u64>| {
            let us = |v: u64| v as f64 / 1e3;
            Quantiles {
                p50_us: us(h.value_at_quantile(0.5)),
                p99_us: us(h.value_at_quantile(0.99)),
                p999_us: us(h.value_at_quantile(0.999)),
                max_us: us(h.max()),
            }
        };
        LoopStats {
            period: q(&self.period),
            compute: q(&self.compute),
            overruns,
            cycles: self.period.len(),
            nominal_us: self.nominal.as_secs_f64() * 1e6,
            realtime: self.realtime,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_known_distribution() {
        let mut m = LoopMetrics::new(Duration::from_millis(1), false).expect("histograms");
        for i in 1..=1000u64 {
            m.record(Duration::from_micros(i), Duration::from_micros(10));
        }
        let s = m.summary(3);
        assert!((s.period.p50_us - 500.0).abs() < 2.0, "{s:?}");
        assert!((s.period.p99_us - 990.0).abs() < 2.0, "{s:?}");
        assert!((s.period.max_us - 1000.0).abs() < 2.0, "{s:?}");
        assert!((s.compute.p50_us - 10.0).abs() < 0.1, "{s:?}");
        assert_eq!((s.cycles, s.overruns), (1000, 3));
    }
}
