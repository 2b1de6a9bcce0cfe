//! The last [`WINDOW_S`] of what the plots show, sample by sample: per joint the measured and
//! expected coil current with the current limit's band, the joint angle and its target; the
//! end-effector and its target; the external push and the wall's force.
//!
//! Fed by the state frames (60 a second), or, once the server sends them, by the full-rate trace
//! batches (every loop sample, about 1 kHz, in batches 30 a second), which show what a 60 Hz
//! stream cannot: the steps and spikes in a current. A trace sample carries the currents and the
//! joint angles only; the end-effector comes from the angles through the forward kinematics (where
//! the robot is known), the rest (band, targets, forces, statuses) from the latest state frame.
//! While traces flow, state frames only update that context; should traces stop (no sample for
//! [`TRACE_STALE_S`] of loop time while states go on), the states feed the plots again.
//!
//! Memory is fixed: the samples live in one [`Ring`] of [`CAPACITY`] rows, allocated when the
//! history is made, so an hour open costs what a minute does ([`History::heap_bytes`]). Samples
//! older than [`WINDOW_S`] are dropped as new ones arrive. Samples arrive in order of their
//! control-loop time `t`; one from an earlier time means the server restarted (or a replay jumped
//! back), and the history starts again rather than drawing a line back in time.

use delta_core::kinematics::DeltaKinematics;
use delta_core::protocol::{Mode, State, TraceBatch, TraceSample, Wall};

use crate::ring::Ring;
use crate::status::joint_look;

/// How much history is kept, s: the longest window the plots show.
pub const WINDOW_S: f64 = 30.0;
/// The most samples kept: [`WINDOW_S`] at 1 kHz, the loop rate the traces come at.
pub const CAPACITY: usize = 30_000;
/// Samples closer than this in loop time are thinned to one, s, so a faster loop still fits
/// [`WINDOW_S`] into [`CAPACITY`].
const MIN_SPACING_S: f64 = 0.99 * WINDOW_S / CAPACITY as f64;
/// Traces count as stopped when the states get this far ahead of the newest trace sample, s.
pub const TRACE_STALE_S: f64 = 1.0;

/// One plotted quantity, in SI units (A, rad, m, N). Joint and axis indices are 0-2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Measured coil current, A.
    Current(usize),
    /// The static model's current for the measured pose, A.
    Expected(usize),
    /// The bottom of the current limit's band (expected − margin), A; NaN while the limit is off.
    BandLow(usize),
    /// The top of the band (expected + margin), A; NaN while the limit is off.
    BandHigh(usize),
    /// Measured joint angle θ1, rad.
    Angle(usize),
    /// The angle the joint's controller drives towards, rad.
    AngleTarget(usize),
    /// End-effector position along X, Y, Z, m.
    Position(usize),
    /// The Cartesian target, m.
    Target(usize),
    /// The external push on the platform, N.
    ForceExt(usize),
    /// The virtual wall's push along +Z, N (0 out of contact, with the wall off, or in position
    /// mode, where the wall is not rendered).
    ForceWall,
}

/// How many channels a row holds.
pub const CHANNELS: usize = 28;

impl Channel {
    /// The channel's column in a [`Row`].
    pub fn index(self) -> usize {
        use Channel::*;
        match self {
            Current(j) => j.min(2),
            Expected(j) => 3 + j.min(2),
            BandLow(j) => 6 + j.min(2),
            BandHigh(j) => 9 + j.min(2),
            Angle(j) => 12 + j.min(2),
            AngleTarget(j) => 15 + j.min(2),
            Position(a) => 18 + a.min(2),
            Target(a) => 21 + a.min(2),
            ForceExt(a) => 24 + a.min(2),
            ForceWall => 27,
        }
    }
}

/// All channels at one instant. Values are kept as `f32` (7 significant digits, far finer than
/// any sensor here), which halves the history's memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Control-loop time, s.
    pub t: f64,
    /// The channels, by [`Channel::index`].
    pub values: [f32; CHANNELS],
    /// The current limit held the joint, per joint.
    pub limiting: [bool; 3],
}

impl Row {
    /// The value of `channel`.
    pub fn get(&self, channel: Channel) -> f32 {
        self.values[channel.index()]
    }

    fn set(&mut self, channel: Channel, value: f64) {
        self.values[channel.index()] = value as f32;
    }
}

/// What a trace sample lacks, from the latest state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Context {
    /// The limit's margin, A, while it is on.
    margin: Option<f64>,
    limiting: [bool; 3],
    theta_target: [f64; 3],
    ee: [f64; 3],
    target: [f64; 3],
    setpoint: [f64; 3],
    force_ext: [f64; 3],
    wall: Wall,
    mode: Mode,
}

impl Context {
    fn of(state: &State) -> Self {
        let margin = state.compliance.margin;
        Self {
            margin: (state.compliance.enabled && margin.is_finite()).then_some(margin.abs()),
            limiting: state.joints.map(|j| joint_look(&j).limiting),
            theta_target: state.joints.map(|j| j.theta_target),
            ee: state.ee,
            target: state.target,
            setpoint: state.setpoint,
            force_ext: state.force_ext,
            wall: state.wall,
            mode: state.mode,
        }
    }

    /// The row for time `t` with these currents and angles, the end-effector at `ee`; `previous`
    /// (the row before) gives the wall's velocity.
    fn row(
        &self,
        t: f64,
        current: [f64; 3],
        expected: [f64; 3],
        theta: [f64; 3],
        ee: [f64; 3],
        previous: Option<&Row>,
    ) -> Row {
        let mut row = Row {
            t,
            values: [f32::NAN; CHANNELS],
            limiting: self.limiting,
        };
        for j in 0..3 {
            row.set(Channel::Current(j), current[j]);
            row.set(Channel::Expected(j), expected[j]);
            let (low, high) = self
                .margin
                .map_or((f64::NAN, f64::NAN), |m| (expected[j] - m, expected[j] + m));
            row.set(Channel::BandLow(j), low);
            row.set(Channel::BandHigh(j), high);
            row.set(Channel::Angle(j), theta[j]);
            row.set(Channel::AngleTarget(j), self.theta_target[j]);
            row.set(Channel::Position(j), ee[j]);
            row.set(Channel::Target(j), self.target[j]);
            row.set(Channel::ForceExt(j), self.force_ext[j]);
        }
        row.set(Channel::ForceWall, self.wall_force(t, ee, previous));
        row
    }

    /// The wall's push as the active mode renders it: on the measured end-effector in impedance
    /// mode, on the virtual position (the setpoint, which the platform follows closely) in
    /// admittance mode, none in position mode. The velocity is the measured end-effector's, by
    /// difference from the previous row (the setpoint is not kept per row).
    fn wall_force(&self, t: f64, ee: [f64; 3], previous: Option<&Row>) -> f64 {
        let z = match self.mode {
            Mode::Position => return 0.0,
            Mode::Impedance => ee[2],
            Mode::Admittance => self.setpoint[2],
        };
        let vz = previous
            .filter(|p| t > p.t)
            .map(|p| (ee[2] - f64::from(p.get(Channel::Position(2)))) / (t - p.t))
            .filter(|v| v.is_finite())
            .unwrap_or(0.0);
        self.wall.force(z, vz)
    }
}

/// The recent samples, oldest first, in a fixed allocation.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    rows: Ring<Row>,
    /// The loop time of the newest trace sample, while traces feed the history.
    traced_to: Option<f64>,
    /// The latest state's targets, band, forces and statuses, for the trace samples.
    context: Context,
    /// The robot's kinematics, for the end-effector of trace samples.
    kinematics: Option<DeltaKinematics>,
    /// Which run of samples this is ([`History::epoch`]).
    epoch: Epoch,
}

/// A [`History::epoch`]: unique in the process, a new one for a copy too (a copy may be fed
/// apart from its original, and its rows would then differ under the same name), and left out
/// of comparisons (two histories are equal when they hold the same samples).
#[derive(Debug)]
struct Epoch(u64);

impl Epoch {
    fn next() -> Self {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Self(NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
    }
}

impl Clone for Epoch {
    fn clone(&self) -> Self {
        Self::next()
    }
}

impl PartialEq for Epoch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Default for History {
    fn default() -> Self {
        Self {
            rows: Ring::with_capacity(CAPACITY),
            traced_to: None,
            context: Context::default(),
            kinematics: None,
            epoch: Epoch::next(),
        }
    }
}

impl History {
    /// Sets the robot whose forward kinematics turn trace samples' angles into the end-effector;
    /// without one, trace samples hold the latest state's end-effector.
    pub fn set_kinematics(&mut self, kinematics: Option<DeltaKinematics>) {
        self.kinematics = kinematics;
    }

    /// Takes in a state: a sample of its own, unless traces feed the history (then only its
    /// band, targets, forces and statuses, for the trace samples).
    pub fn push(&mut self, state: &State) {
        self.context = Context::of(state);
        if let Some(traced) = self.traced_to {
            // False for a NaN time too, which must not switch the feed.
            let stale = state.t - traced > TRACE_STALE_S;
            if !stale {
                return;
            }
            log::info!("no trace samples for {TRACE_STALE_S} s: plotting the state frames");
            self.traced_to = None;
        }
        let row = self.context.row(
            state.t,
            state.joints.map(|j| j.current),
            state.joints.map(|j| j.current_expected),
            state.joints.map(|j| j.theta),
            state.ee,
            self.rows.last().as_ref(),
        );
        self.add(row);
    }

    /// Takes in a batch of trace samples. The first batch replaces what the states put in, so
    /// the two feeds, a few milliseconds apart, never interleave.
    pub fn push_traces(&mut self, batch: &TraceBatch) {
        let Some(last) = batch.samples.iter().rev().find(|s| s.t.is_finite()) else {
            return;
        };
        if self.traced_to.is_none() {
            self.restart();
        }
        self.traced_to = Some(last.t);
        for trace in &batch.samples {
            let row = self.trace_row(trace);
            self.add(row);
        }
    }

    fn trace_row(&self, trace: &TraceSample) -> Row {
        let ee = self
            .kinematics
            .and_then(|k| k.forward(&trace.theta).ok())
            .map_or(self.context.ee, |pose| pose.p.into());
        self.context.row(
            trace.t,
            trace.current,
            trace.current_expected,
            trace.theta,
            ee,
            self.rows.last().as_ref(),
        )
    }

    /// True while trace batches feed the history.
    pub fn traced(&self) -> bool {
        self.traced_to.is_some()
    }

    /// Adds one row. One with a non-finite time is ignored; one earlier than the last starts
    /// the history again; one at the same time replaces the last; one closer than
    /// [`MIN_SPACING_S`] after it is left out. Rows older than [`WINDOW_S`] before it go.
    fn add(&mut self, row: Row) {
        if !row.t.is_finite() {
            return;
        }
        match self.rows.last() {
            Some(last) if row.t < last.t => self.restart(),
            Some(last) if row.t == last.t => self.rows.pop_back(),
            Some(last) if row.t - last.t < MIN_SPACING_S => return,
            _ => {}
        }
        self.rows.push(row);
        let oldest = row.t - WINDOW_S;
        while self.rows.first().is_some_and(|r| r.t < oldest) {
            self.rows.pop_front();
        }
    }

    /// Forgets the samples (the link dropped: what comes next may be another run), keeping the
    /// robot's kinematics and the storage.
    pub fn clear(&mut self) {
        self.restart();
        self.traced_to = None;
        self.context = Context::default();
    }

    /// Drops every row and starts a new epoch.
    fn restart(&mut self) {
        self.rows.clear();
        self.epoch = Epoch::next();
    }

    /// Names this run of samples: it changes whenever the rows are dropped (a restart, the
    /// traces taking over, a new link) and nowhere else, so within one epoch rows are only ever
    /// appended in time order, the newest replaced by one at its time, and the oldest dropped.
    /// A row older than the newest, once in, never changes: what [`crate::decimate::cache`]
    /// relies on. A copy (the paused plots') has an epoch of its own.
    pub fn epoch(&self) -> u64 {
        self.epoch.0
    }

    /// How many samples are kept.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when none are.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The bytes the samples take on the heap: fixed when the history is made.
    pub fn heap_bytes(&self) -> usize {
        self.rows.heap_bytes()
    }

    /// The time of the newest sample, s.
    pub fn latest_t(&self) -> Option<f64> {
        self.rows.last().map(|r| r.t)
    }

    /// The newest sample.
    pub fn latest(&self) -> Option<Row> {
        self.rows.last()
    }

    /// The `i`th sample, oldest first.
    pub fn row(&self, i: usize) -> Option<Row> {
        self.rows.get(i)
    }

    /// The indices of the samples in `t_end − span ..= t_end`, s.
    pub fn window(&self, t_end: f64, span: f64) -> std::ops::Range<usize> {
        let from = self.rows.partition_point(|r| r.t < t_end - span);
        let to = self.rows.partition_point(|r| r.t <= t_end);
        from..to.max(from)
    }

    /// The samples at `range`, oldest first.
    pub fn rows(&self, range: std::ops::Range<usize>) -> impl Iterator<Item = Row> + '_ {
        range.filter_map(|i| self.rows.get(i))
    }
}

#[cfg(test)]
#[path = "history_tests.rs"]
mod tests;
