//! The control loop: one named OS thread that owns the driver and the supervisor and runs them on
//! absolute deadlines. It never waits on the network, nor on a lock a reader takes: commands arrive
//! through a bounded channel that it drains without blocking; each cycle's state, its commands'
//! answers and the timing statistics ([`stats`]) go to a publishing thread of its own through a
//! queue that takes no lock ([`publisher`]), and that thread puts each sample into a latest-value
//! channel and a broadcast (for the streams, traces, the recorder and Foxglove). The loop wakes
//! it only when a stream is due a sample, a command's answer is waiting, or 10 ms have passed
//! ([`demand`]).

mod demand;
mod planning;
mod publisher;
pub mod stats;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_core::driver::{ActuatorCommand, Driver};
use delta_core::injection::InjectedFault;
use delta_core::protocol::State;
use delta_core::supervisor::{Command, CommandError, Outcome, Supervisor};
use tokio::sync::{broadcast, oneshot, watch};

use self::demand::Demand;
pub use self::demand::Interest;
use self::planning::Planning;
use self::publisher::{Channels, Outgoing, Outlet, Publisher, Reply};
use self::stats::{LoopMetrics, LoopStats, PUBLISH_EVERY};
use crate::clock::now_ns;

/// Commands waiting for the loop at most; more than this and callers are told it is busy.
const COMMAND_QUEUE: usize = 64;
/// Commands applied per cycle at most, so a flood cannot stretch a cycle.
const COMMANDS_PER_CYCLE: usize = 16;
/// Samples buffered for each trace or recording subscriber before the oldest are lost to it.
const SAMPLE_BUFFER: usize = 4096;
/// Cycles run with the coils off after a stop, so the currents are seen (and recorded) at zero.
const STOP_CYCLES: u32 = 20;

/// A command and where to send its outcome.
struct Request {
    command: Command,
    reply: Reply,
}

/// Why a command got no outcome from the loop.
#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    /// The loop refused the command.
    #[error(transparent)]
    Refused(#[from] CommandError),
    /// The queue is full.
    #[error("the control loop is busy; try again")]
    Busy,
    /// The loop has stopped.
    #[error("the control loop has stopped")]
    Stopped,
}

/// A bounded queue's refusal, for a caller: full is busy, closed is stopped.
fn refused<T>(e: TrySendError<T>) -> SubmitError {
    match e {
        TrySendError::Full(_) => SubmitError::Busy,
        TrySendError::Disconnected(_) => SubmitError::Stopped,
    }
}

/// The server's side of the loop: cheap to clone, safe to use from async code.
#[derive(Clone)]
pub struct LoopHandle {
    commands: SyncSender<Request>,
    state: watch::Receiver<Arc<State>>,
    samples: broadcast::Sender<Arc<State>>,
    stats: watch::Receiver<LoopStats>,
    injected: watch::Receiver<Arc<Vec<InjectedFault>>>,
    demand: Arc<Demand>,
    /// The supervisor's trajectory check, on a thread of its own, off the loop (see
    /// [`submit_stamped`](Self::submit_stamped)).
    planning: Planning,
}

impl LoopHandle {
    /// Sends a command and waits for the loop to apply it (at most a cycle or two).
    pub async fn submit(&self, command: Command) -> Result<Outcome, SubmitError> {
        self.submit_stamped(command).await.map(|(o, _)| o)
    }

    /// Sends a command and waits for the loop to apply it; also returns the `t_ns` (the state
    /// frames' clock) of the first cycle it acted in. A trajectory's path is checked against the
    /// workspace first, on the planning thread (up to tens of milliseconds of inverse kinematics,
    /// which would stall the loop or the runtime), so the loop checks only its approach.
    pub async fn submit_stamped(&self, command: Command) -> Result<(Outcome, u64), SubmitError> {
        let command = match command {
            Command::Trajectory(request) => {
                let planned = self.planning.plan(request).map_err(refused)?;
                Command::PlannedTrajectory(planned.await.map_err(|_| SubmitError::Stopped)??)
            }
            other => other,
        };
        let (reply, outcome) = oneshot::channel();
        self.commands
            .try_send(Request { command, reply })
            .map_err(refused)?;
        Ok(outcome.await.map_err(|_| SubmitError::Stopped)??)
    }

    /// The latest state.
    pub fn state(&self) -> Arc<State> {
        self.state.borrow().clone()
    }

    /// Every sample from now on.
    pub fn samples(&self) -> broadcast::Receiver<Arc<State>> {
        self.samples.subscribe()
    }

    /// A stream's say in how soon samples are published: without one, a sample may reach
    /// [`samples`](Self::samples) up to 10 ms after its cycle (in a batch with the ones before).
    pub fn interest(&self) -> Interest {
        self.demand.interest()
    }

    /// The latest timing summary.
    pub fn stats(&self) -> LoopStats {
        *self.stats.borrow()
    }

    /// The faults the simulator acts out, as of the last command.
    pub fn injected(&self) -> Arc<Vec<InjectedFault>> {
        self.injected.borrow().clone()
    }
}

/// The running loop thread and its publishing thread.
pub struct ControlLoop {
    handle: LoopHandle,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    publisher: Option<Publisher>,
}

/// What the loop thread owns.
struct Owned {
    supervisor: Supervisor,
    driver: Box<dyn Driver>,
    inbox: Receiver<Request>,
    /// Where each cycle's state, answers and the timing summary go.
    outlet: Outlet,
    period: Duration,
    stop: Arc<AtomicBool>,
    overruns: AtomicU64,
    /// The answers (and, after a command, the simulator's faults) the next hand-off carries.
    outgoing: Outgoing,
}

impl ControlLoop {
    /// Starts the loop thread at `rate_hz`.
    pub fn spawn(
        mut supervisor: Supervisor,
        mut driver: Box<dyn Driver>,
        rate_hz: f64,
    ) -> std::io::Result<Self> {
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        let planning = Planning::spawn(supervisor.planner())?;
        let (commands, inbox) = mpsc::sync_channel(COMMAND_QUEUE);
        let first = supervisor.cycle(driver.as_mut(), period.as_secs_f64());
        let first = State::stamped(first, now_ns());
        let (publish, state) = watch::channel(Arc::new(first));
        let (samples, _) = broadcast::channel(SAMPLE_BUFFER);
        let (stats_tx, stats) = watch::channel(LoopStats::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (injected_tx, injected) = watch::channel(Arc::new(Vec::new()));
        let demand = Arc::new(Demand::default());
        let (publisher, outlet) = Publisher::spawn(
            Channels {
                publish,
                samples: samples.clone(),
                stats: stats_tx,
                injected: injected_tx,
            },
            demand.clone(),
        )?;
        let mut owned = Owned {
            supervisor,
            driver,
            inbox,
            outlet,
            period,
            stop: stop.clone(),
            overruns: AtomicU64::new(0),
            outgoing: Outgoing::default(),
        };
        let first = state.borrow().clone();
        let thread = std::thread::Builder::new()
            .name("delta-control".into())
            .spawn(move || {
                let granted = crate::realtime::request();
                if granted.locked {
                    grow_heap(&first);
                }
                drop(first);
                owned.run(granted.fifo);
                owned.stop_safely();
            })?;
        Ok(Self {
            handle: LoopHandle {
                commands,
                state,
                samples,
                stats,
                injected,
                demand,
                planning,
            },
            stop,
            thread: Some(thread),
            publisher: Some(publisher),
        })
    }

    /// A handle for the API.
    pub fn handle(&self) -> LoopHandle {
        self.handle.clone()
    }

    /// Stops the loop and waits for it to unpower the actuators.
    pub fn shutdown(mut self) {
        self.stop_and_join();
    }

    /// The loop first (its last cycles still hand their states over), then its publisher, which
    /// publishes what is left.
    fn stop_and_join(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            tracing::error!("the control loop thread panicked");
        }
        if let Some(publisher) = self.publisher.take() {
            publisher.stop();
        }
    }
}

impl Drop for ControlLoop {
    fn drop(&mut self) {
        self.stop_and_join();
    }
}

impl Owned {
    /// One timed cycle: commands, then read → update → write, then the hand-off of the state and
    /// the commands' outcomes to the publisher, which answers them after publishing the state, so a
    /// client that has its answer reads a state that already shows the command (an HTTP `POST`
    /// then `GET /api/state` never sees the old one).
    fn cycle(&mut self, dt: f64) -> Phases {
        let first_new = self.outgoing.replies.len();
        for request in self.inbox.try_iter().take(COMMANDS_PER_CYCLE) {
            let outcome = self.supervisor.apply(request.command, self.driver.as_mut());
            self.outgoing
                .replies
                .push((request.reply, outcome.map(|o| (o, 0))));
        }
        let t_ns = now_ns();
        let new = &mut self.outgoing.replies[first_new..];
        for (_, answer) in new.iter_mut() {
            if let Ok((_, acted)) = answer {
                *acted = t_ns;
            }
        }
        if !new.is_empty()
            && let Some(sim) = self.driver.sim()
        {
            self.outgoing.injected = Some(sim.injected());
        }
        let commanded = Instant::now();
        let snapshot = self.supervisor.cycle(self.driver.as_mut(), dt);
        let stepped = Instant::now();
        let state = Arc::new(State::stamped(snapshot, t_ns));
        self.outlet.cycle(state, &mut self.outgoing);
        Phases { commanded, stepped }
    }

    /// The loop body: deadline-based, `next += period`; a cycle that ends past the following deadline
    /// skips the missed cycles and counts them (as ros2_control does), and the next cycle's `dt` covers
    /// the time that passed.
    fn run(&mut self, realtime: bool) {
        let mut metrics = match LoopMetrics::new(self.period, realtime) {
            Ok(m) => Some(m),
            Err(e) => {
                tracing::error!("no loop metrics: {e}");
                None
            }
        };
        let period = self.period;
        let mut next = Instant::now() + period;
        let mut cycles_since_last = 1u32;
        let mut last_start: Option<Instant> = None;
        let mut last_publish = Instant::now();
        let mut last_overrun_log: Option<Instant> = None;
        while !self.stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
            let start = Instant::now();
            let due = next;
            let phases = self.cycle(period.as_secs_f64() * f64::from(cycles_since_last));
            let done = Instant::now();
            if let (Some(m), Some(previous)) = (&mut metrics, last_start) {
                m.record(start - previous, done - start);
            }
            last_start = Some(start);

            next += period;
            cycles_since_last = 1;
            let late = done.saturating_duration_since(next);
            if late >= period {
                let missed =
                    u32::try_from(late.as_nanos() / period.as_nanos().max(1)).unwrap_or(u32::MAX);
                next += period * missed;
                cycles_since_last = cycles_since_last.saturating_add(missed);
                self.overruns
                    .fetch_add(u64::from(missed), Ordering::Relaxed);
                if last_overrun_log.is_none_or(|t| t.elapsed() > Duration::from_secs(5)) {
                    // Which of the two it was: a thread not scheduled in time (woke late), or a
                    // cycle that blocked or computed for long (ran long), and then where.
                    tracing::warn!(
                        "control loop overran its deadline: skipped {missed} cycle(s); it woke \
                         {:.1} ms after its start time and the cycle ran {:.1} ms ({})",
                        ms(start.saturating_duration_since(due)),
                        ms(done - start),
                        phases.split(start, done)
                    );
                    last_overrun_log = Some(done);
                }
            }
            if let Some(m) = &metrics
                && done - last_publish >= PUBLISH_EVERY
            {
                self.outlet
                    .stats(m.summary(self.overruns.load(Ordering::Relaxed)));
                last_publish = done;
            }
        }
        if let Some(m) = &metrics {
            let s = m.summary(self.overruns.load(Ordering::Relaxed));
            tracing::info!(
                "control loop: {} cycles, period p50 {:.0} µs p99 {:.0} µs max {:.0} µs, {} overrun(s)",
                s.cycles,
                s.period.p50_us,
                s.period.p99_us,
                s.period.max_us,
                s.overruns
            );
            self.outlet.stats(s);
        }
    }

    /// Leaving the loop, for whatever reason, leaves the coils unpowered: latch the e-stop and run a
    /// few more cycles so the currents are seen falling to zero, then write zero once more.
    fn stop_safely(&mut self) {
        if let Err(e) = self.supervisor.apply(Command::Estop, self.driver.as_mut()) {
            tracing::error!("could not latch the e-stop on stop: {e}");
        }
        for _ in 0..STOP_CYCLES {
            self.cycle(self.period.as_secs_f64());
            std::thread::sleep(self.period);
        }
        if let Err(e) = self.driver.write(&ActuatorCommand::OFF) {
            tracing::error!("could not unpower the actuators on stop: {e}");
        }
        tracing::info!("control loop stopped; actuators unpowered");
    }
}

/// Grows the loop thread's heap to what the states of two full sample rings take (the ring, and
/// room for what else the cycles allocate and other threads free late), before the first cycle.
/// With memory locked and trimming off ([`crate::realtime`]) the cycles then reuse it, and none
/// maps a page in (without this, the loop's first seconds did so ~75 times a second).
fn grow_heap(state: &State) {
    let ring: Vec<Arc<State>> = (0..2 * SAMPLE_BUFFER)
        .map(|_| Arc::new(state.clone()))
        .collect();
    drop(ring);
}

/// A duration in milliseconds, for the log.
fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// When one cycle finished each of its phases: a few clock reads a cycle, so that an overrun's
/// warning can say where a long cycle spent its time.
#[derive(Debug, Clone, Copy)]
struct Phases {
    /// The commands applied.
    commanded: Instant,
    /// The supervisor's read → update → write.
    stepped: Instant,
}

impl Phases {
    /// The phases' durations of a cycle that began at `start` and ended at `done` (the last phase
    /// the hand-off to the publisher), for the log.
    fn split(&self, start: Instant, done: Instant) -> String {
        format!(
            "commands {:.1} ms, read-update-write {:.1} ms, hand-off {:.1} ms",
            ms(self.commanded.saturating_duration_since(start)),
            ms(self.stepped.saturating_duration_since(self.commanded)),
            ms(done.saturating_duration_since(self.stepped))
        )
    }
}

#[cfg(test)]
mod tests {
    use delta_core::robot::RobotDescription;
    use delta_core::sim::SimDriver;
    use nalgebra::Vector3;

    use super::*;

    /// Read-your-writes: once `submit` answers, the published state already shows the command.
    /// Answered before the cycle published, a reader woken by the answer saw the old state.
    #[tokio::test]
    async fn an_answered_command_is_in_the_published_state() {
        let robot = RobotDescription::vca_delta();
        let supervisor = Supervisor::new(&robot).expect("supervisor");
        let control = ControlLoop::spawn(supervisor, Box::new(SimDriver::new(&robot)), 1000.0)
            .expect("loop thread");
        let handle = control.handle();
        for step in 1..=50 {
            let fx = f64::from(step % 5);
            handle
                .submit(Command::Push(Vector3::new(fx, 0.0, 0.0)))
                .await
                .expect("push accepted");
            assert_eq!(handle.state().force_ext, [fx, 0.0, 0.0], "push {step}");
        }
        control.shutdown();
    }

    /// A reader that holds the state's lock (here for 600 ms, as a preempted stream task would)
    /// holds up the publisher, never the loop: the samples published once the lock is let go were
    /// taken a cycle apart all through the hold. When the loop published itself it stopped for
    /// the whole hold (a 600 ms gap between two samples).
    #[test]
    fn a_reader_holding_the_states_lock_does_not_stop_the_loop() {
        let robot = RobotDescription::vca_delta();
        let supervisor = Supervisor::new(&robot).expect("supervisor");
        let control = ControlLoop::spawn(supervisor, Box::new(SimDriver::new(&robot)), 1000.0)
            .expect("loop thread");
        let handle = control.handle();
        let mut samples = handle.samples();
        let held = handle.state.borrow();
        let hold = Duration::from_millis(600);
        std::thread::sleep(hold);
        let released = now_ns();
        drop(held);
        let mut stamps = Vec::new();
        while stamps.last().is_none_or(|&t| t < released) {
            let state = samples.blocking_recv().expect("a sample");
            stamps.push(state.t_ns);
        }
        let widest = stamps.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
        // A loop held by the lock takes no sample during the hold; a loaded machine skips some.
        assert!(
            stamps.len() > 100,
            "{} samples in a 600 ms hold",
            stamps.len()
        );
        assert!(
            widest < 300_000_000,
            "the loop stopped for {:.1} ms while a reader held the lock",
            widest as f64 / 1e6
        );
        control.shutdown();
    }
}
