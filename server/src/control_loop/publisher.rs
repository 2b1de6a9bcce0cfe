//! The loop's hand-off to its publishing thread. Publishing a state means taking the locks of a
//! tokio `watch` and `broadcast`, which their readers (the stream tasks, at normal priority) take
//! too, and answering a command wakes a tokio task, which takes the runtime's queue lock: a reader
//! preempted while holding one of them held the loop up (a 6.7 ms publish once, under the e2e
//! `load` test: a priority inversion). So the loop only pushes each cycle into a bounded queue that
//! takes no lock ([`ArrayQueue`]) and unparks this thread (an atomic and, if it sleeps, a futex
//! wake: no lock either); this thread takes the locks, in the loop's order: the state published,
//! then the commands of its cycle answered, so a client that has its answer reads a state that
//! shows the command. A publisher held up delays the streams, never the loop. The loop wakes it
//! only when somebody is due what it publishes ([`super::demand`]); each wake publishes every
//! cycle queued since the last.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::{JoinHandle, Thread};
use std::time::{Duration, Instant};

use crossbeam_queue::ArrayQueue;
use delta_core::injection::InjectedFault;
use delta_core::protocol::State;
use delta_core::supervisor::{CommandError, Outcome};
use tokio::sync::{broadcast, oneshot, watch};

use super::demand::{Demand, STALE};
use super::stats::LoopStats;
use crate::clock::now_ns;

/// A command's outcome, with the wall-clock time of the first cycle it acted in.
pub(super) type Answer = Result<(Outcome, u64), CommandError>;

/// Where a command's outcome goes.
pub(super) type Reply = oneshot::Sender<Answer>;

/// Hand-offs waiting for the publisher at most: a second of cycles at 1 kHz. Past that the loop
/// keeps its replies for the next cycle and the state is lost to the sample subscribers.
const QUEUE: usize = 1024;

/// The longest the publisher sleeps without being unparked, so a lost wake-up cannot strand it.
const IDLE: Duration = Duration::from_millis(100);

/// The newest state of a wake published this late after its cycle took it is worth a warning (at
/// most one per 5 s). The ones before it in the batch waited for the wake on purpose.
const LATE_NS: u64 = 10_000_000;

/// What a cycle leaves for the publisher.
enum Handoff {
    /// A cycle's state, its commands' answers, and the simulator's faults if a command ran.
    Cycle {
        state: Arc<State>,
        replies: Vec<(Reply, Answer)>,
        injected: Option<Vec<InjectedFault>>,
    },
    /// The loop's timing summary.
    Stats(LoopStats),
}

/// The channels the publisher owns; the server's readers hold their other ends.
pub(super) struct Channels {
    pub publish: watch::Sender<Arc<State>>,
    pub samples: broadcast::Sender<Arc<State>>,
    pub stats: watch::Sender<LoopStats>,
    pub injected: watch::Sender<Arc<Vec<InjectedFault>>>,
}

/// What a cycle has to hand over: its commands' answers and, after a command, the simulator's
/// faults. Kept by the loop across cycles while the queue is full.
#[derive(Default)]
pub(super) struct Outgoing {
    pub replies: Vec<(Reply, Answer)>,
    pub injected: Option<Vec<InjectedFault>>,
}

/// The loop's end of the hand-off: never blocks, never takes a lock.
pub(super) struct Outlet {
    queue: Arc<ArrayQueue<Handoff>>,
    publisher: Thread,
    demand: Arc<Demand>,
    /// The loop time (s) of the cycle that last woke the publisher.
    last_wake: f64,
    /// States the queue had no room for.
    lost: u64,
    last_warning: Option<Instant>,
}

impl Outlet {
    /// Hands `state` and what `outgoing` holds to the publisher. With the queue full, the state is
    /// lost to the sample subscribers (counted, warned about at most once per 5 s) and `outgoing`
    /// keeps the answers, to go with the next cycle's state, which shows their commands too.
    /// Wakes the publisher if the cycle has answers, a stream is due its state, or the publisher
    /// has slept [`STALE`] of loop time.
    pub fn cycle(&mut self, state: Arc<State>, outgoing: &mut Outgoing) {
        // The simulator's fault list comes only with answers.
        let answers = !outgoing.replies.is_empty();
        let t = state.t;
        let handoff = Handoff::Cycle {
            state,
            replies: std::mem::take(&mut outgoing.replies),
            injected: outgoing.injected.take(),
        };
        if let Err(Handoff::Cycle {
            replies, injected, ..
        }) = self.queue.push(handoff)
        {
            outgoing.replies = replies;
            outgoing.injected = injected;
            self.lost += 1;
            let lost = self.lost;
            if self
                .last_warning
                .is_none_or(|t| t.elapsed() > Duration::from_secs(5))
            {
                tracing::warn!(
                    "the control loop's publisher is {QUEUE} cycles behind: {lost} state(s) \
                     not published so far"
                );
                self.last_warning = Some(Instant::now());
            }
        }
        // A NaN loop time (not expected) wakes it every cycle rather than never.
        if answers || self.demand.due(t) || t - self.last_wake >= STALE || t.is_nan() {
            self.last_wake = t;
            self.publisher.unpark();
        }
    }

    /// Hands the loop's timing summary to the publisher; with the queue full it is dropped (the
    /// next comes a quarter second later).
    pub fn stats(&self, stats: LoopStats) {
        let _ = self.queue.push(Handoff::Stats(stats));
        self.publisher.unpark();
    }
}

/// The publishing thread.
pub(super) struct Publisher {
    thread: Option<JoinHandle<()>>,
    stop: Arc<AtomicBool>,
}

impl Publisher {
    /// Starts the thread `delta-publish` on `channels`, and returns it with the loop's end, which
    /// wakes it as `demand` says.
    pub fn spawn(channels: Channels, demand: Arc<Demand>) -> std::io::Result<(Self, Outlet)> {
        let queue = Arc::new(ArrayQueue::new(QUEUE));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (queue, stop) = (queue.clone(), stop.clone());
            std::thread::Builder::new()
                .name("delta-publish".into())
                .spawn(move || run(&queue, &channels, &stop))?
        };
        let outlet = Outlet {
            queue,
            publisher: thread.thread().clone(),
            demand,
            last_wake: f64::NEG_INFINITY,
            lost: 0,
            last_warning: None,
        };
        let publisher = Self {
            thread: Some(thread),
            stop,
        };
        Ok((publisher, outlet))
    }

    /// Publishes what is still queued, then ends the thread. Called once the loop has stopped.
    pub fn stop(mut self) {
        self.stop_and_join();
    }

    fn stop_and_join(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(thread) = self.thread.take() {
            thread.thread().unpark();
            if thread.join().is_err() {
                tracing::error!("the control loop's publishing thread panicked");
            }
        }
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        self.stop_and_join();
    }
}

/// The thread's body: publish everything queued, sleep until unparked, and after the stop, publish
/// what is left and end.
fn run(queue: &ArrayQueue<Handoff>, channels: &Channels, stop: &AtomicBool) {
    crate::realtime::ask_fifo(
        "control loop publisher",
        crate::realtime::PUBLISHER_PRIORITY,
    );
    let mut last_warning: Option<Instant> = None;
    loop {
        let stopping = stop.load(Ordering::Acquire);
        let mut batch = Batch::default();
        while let Some(handoff) = queue.pop() {
            batch.deliver(handoff, channels);
        }
        batch.finish(channels, &mut last_warning);
        if stopping {
            return;
        }
        std::thread::park_timeout(IDLE);
    }
}

/// What one wake publishes: every queued state into the broadcast, the newest into the latest
/// value.
#[derive(Default)]
struct Batch {
    /// The newest state not yet in the latest value.
    unpublished: Option<Arc<State>>,
    /// The newest state's `t_ns`, for the late-publish warning.
    newest_ns: Option<u64>,
}

impl Batch {
    /// Publishes one hand-off: a state with answers into the latest value before its answers, so
    /// that a client that has its answer reads a state that shows it, and every state into the
    /// broadcast.
    fn deliver(&mut self, handoff: Handoff, channels: &Channels) {
        match handoff {
            Handoff::Cycle {
                state,
                replies,
                injected,
            } => {
                if let Some(list) = injected {
                    channels.injected.send_if_modified(|old| {
                        let changed = **old != list;
                        if changed {
                            *old = Arc::new(list);
                        }
                        changed
                    });
                }
                self.newest_ns = Some(state.t_ns);
                // Neither waits for a reader: the watch overwrites, the broadcast drops the oldest
                // for a slow subscriber.
                if !replies.is_empty() {
                    channels.publish.send_replace(state.clone());
                    self.unpublished = None;
                    // Answered before the state goes to the streams: the requester's task then
                    // runs first and queues its answer ahead of this state on its socket, so the
                    // state right after the answer is the one that shows the command (answered
                    // after, the answer went out behind it and the client waited a cycle more).
                    for (reply, answer) in replies {
                        // The requester may have given up waiting; the command still took effect.
                        let _ = reply.send(answer);
                    }
                    let _ = channels.samples.send(state);
                } else {
                    let _ = channels.samples.send(state.clone());
                    self.unpublished = Some(state);
                }
            }
            Handoff::Stats(stats) => {
                channels.stats.send_replace(stats);
            }
        }
    }

    /// Puts the newest state into the latest value, and warns (at most once per 5 s) if it came
    /// late: the ones before it in the batch waited for the wake on purpose.
    fn finish(self, channels: &Channels, last_warning: &mut Option<Instant>) {
        if let Some(state) = self.unpublished {
            channels.publish.send_replace(state);
        }
        let Some(t_ns) = self.newest_ns.filter(|&t| t > 0) else {
            return;
        };
        let late = now_ns().saturating_sub(t_ns);
        if late > LATE_NS && last_warning.is_none_or(|t| t.elapsed() > Duration::from_secs(5)) {
            tracing::warn!(
                "a state was published {:.1} ms after its cycle (the publishing thread was held \
                 up; the loop was not)",
                late as f64 / 1e6
            );
            *last_warning = Some(Instant::now());
        }
    }
}
