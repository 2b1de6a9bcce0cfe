//! The control loop: one named OS thread that owns the driver and the supervisor and runs them on
//! absolute deadlines. It never waits on the network: commands arrive through a bounded channel that
//! it drains without blocking, and state leaves through a latest-value channel that it overwrites.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_core::driver::{ActuatorCommand, Driver};
use delta_core::protocol::State;
use delta_core::supervisor::{Command, CommandError, Outcome, Supervisor};
use tokio::sync::{oneshot, watch};

/// Commands waiting for the loop at most; more than this and callers are told it is busy.
const COMMAND_QUEUE: usize = 64;
/// Commands applied per cycle at most, so a flood cannot stretch a cycle.
const COMMANDS_PER_CYCLE: usize = 16;

/// A command and where to send its outcome.
struct Request {
    command: Command,
    reply: oneshot::Sender<Result<Outcome, CommandError>>,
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

/// The server's side of the loop: cheap to clone, safe to use from async code.
#[derive(Clone)]
pub struct LoopHandle {
    commands: SyncSender<Request>,
    state: watch::Receiver<Arc<State>>,
    overruns: Arc<AtomicU64>,
}

impl LoopHandle {
    /// Sends a command and waits for the loop to apply it (at most a cycle or two).
    pub async fn submit(&self, command: Command) -> Result<Outcome, SubmitError> {
        let (reply, outcome) = oneshot::channel();
        self.commands
            .try_send(Request { command, reply })
            .map_err(|e| match e {
                TrySendError::Full(_) => SubmitError::Busy,
                TrySendError::Disconnected(_) => SubmitError::Stopped,
            })?;
        Ok(outcome.await.map_err(|_| SubmitError::Stopped)??)
    }

    /// The latest state.
    pub fn state(&self) -> Arc<State> {
        self.state.borrow().clone()
    }

    /// Control cycles skipped because a cycle ran past its deadline.
    pub fn overruns(&self) -> u64 {
        self.overruns.load(Ordering::Relaxed)
    }
}

/// The running loop thread.
pub struct ControlLoop {
    handle: LoopHandle,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl ControlLoop {
    /// Starts the loop thread at `rate_hz`.
    pub fn spawn(
        mut supervisor: Supervisor,
        mut driver: Box<dyn Driver>,
        rate_hz: f64,
    ) -> std::io::Result<Self> {
        let period = Duration::from_secs_f64(1.0 / rate_hz);
        let (commands, inbox) = mpsc::sync_channel(COMMAND_QUEUE);
        let first = supervisor.cycle(driver.as_mut(), period.as_secs_f64());
        let (publish, state) = watch::channel(Arc::new(first));
        let stop = Arc::new(AtomicBool::new(false));
        let overruns = Arc::new(AtomicU64::new(0));
        let thread = std::thread::Builder::new()
            .name("delta-control".into())
            .spawn({
                let stop = stop.clone();
                let overruns = overruns.clone();
                move || {
                    run(
                        &mut supervisor,
                        driver.as_mut(),
                        &inbox,
                        &publish,
                        period,
                        &stop,
                        &overruns,
                    );
                    // Leaving the loop, for whatever reason, leaves the coils unpowered.
                    if let Err(e) = driver.write(&ActuatorCommand::OFF) {
                        tracing::error!("could not unpower the actuators on stop: {e}");
                    }
                }
            })?;
        Ok(Self {
            handle: LoopHandle {
                commands,
                state,
                overruns,
            },
            stop,
            thread: Some(thread),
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

    fn stop_and_join(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            tracing::error!("the control loop thread panicked");
        }
    }
}

impl Drop for ControlLoop {
    fn drop(&mut self) {
        self.stop_and_join();
    }
}

/// The loop body: deadline-based, `next += period`; a cycle that ends past the following deadline
/// skips the missed cycles and counts them (as ros2_control does), and the next cycle's `dt` covers
/// the time that passed.
fn run(
    supervisor: &mut Supervisor,
    driver: &mut dyn Driver,
    inbox: &Receiver<Request>,
    publish: &watch::Sender<Arc<State>>,
    period: Duration,
    stop: &AtomicBool,
    overruns: &AtomicU64,
) {
    let mut next = Instant::now() + period;
    let mut cycles_since_last = 1u32;
    let mut last_overrun_log: Option<Instant> = None;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        }
        for request in inbox.try_iter().take(COMMANDS_PER_CYCLE) {
            // The requester may have given up waiting; the command still took effect.
            let _ = request
                .reply
                .send(supervisor.apply(request.command, driver));
        }
        let dt = period.as_secs_f64() * f64::from(cycles_since_last);
        let state = supervisor.cycle(driver, dt);
        publish.send_replace(Arc::new(state));

        next += period;
        cycles_since_last = 1;
        let late = Instant::now().saturating_duration_since(next);
        if late >= period {
            let missed = (late.as_nanos() / period.as_nanos().max(1)) as u32;
            next += period * missed;
            cycles_since_last += missed;
            overruns.fetch_add(u64::from(missed), Ordering::Relaxed);
            if last_overrun_log.is_none_or(|t| t.elapsed() > Duration::from_secs(5)) {
                tracing::warn!("control loop overran its deadline: skipped {missed} cycle(s)");
                last_overrun_log = Some(Instant::now());
            }
        }
    }
}
