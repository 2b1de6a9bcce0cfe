//! The thread that checks trajectories before they reach the loop. A path's check against the
//! workspace is inverse kinematics every 0.25 mm: 18-19 ms for a thousand waypoints across the
//! workspace (`cargo bench -p delta-core --bench trajectory`), which in the loop overran nineteen
//! 1 kHz cycles and on the runtime's one worker would hold every stream up as long. So it runs here,
//! one request at a time, on one named thread: tokio's blocking pool would start a thread (with its
//! own stack and malloc arena) for requests that overlap, and the 2-minute soak saw the server's
//! memory grow 6.6% that way. More requests than [`QUEUE`] waiting are refused as busy.

use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};

use delta_core::supervisor::{CommandError, PathPlanner, PlannedTrajectory, TrajectoryRequest};
use tokio::sync::oneshot;

/// Requests waiting for the planning thread at most.
const QUEUE: usize = 8;

/// Why a request was not planned.
#[derive(Debug)]
pub(super) enum Unplanned {
    /// The queue is full.
    Busy,
    /// The thread has ended.
    Stopped,
    /// The path was refused.
    Refused(CommandError),
}

type Job = (
    TrajectoryRequest,
    oneshot::Sender<Result<PlannedTrajectory, CommandError>>,
);

/// Where requests go to be planned; the thread ends once every clone is dropped.
#[derive(Clone)]
pub(super) struct Planning {
    jobs: SyncSender<Job>,
}

impl Planning {
    /// Starts the thread `delta-planner` with `planner` (the supervisor's own).
    pub fn spawn(planner: PathPlanner) -> std::io::Result<Self> {
        let (jobs, queue) = mpsc::sync_channel(QUEUE);
        std::thread::Builder::new()
            .name("delta-planner".into())
            .spawn(move || run(&planner, &queue))?;
        Ok(Self { jobs })
    }

    /// `request` planned: checked but for its approach.
    pub async fn plan(&self, request: TrajectoryRequest) -> Result<PlannedTrajectory, Unplanned> {
        let (reply, planned) = oneshot::channel();
        self.jobs.try_send((request, reply)).map_err(|e| match e {
            TrySendError::Full(_) => Unplanned::Busy,
            TrySendError::Disconnected(_) => Unplanned::Stopped,
        })?;
        planned
            .await
            .map_err(|_| Unplanned::Stopped)?
            .map_err(Unplanned::Refused)
    }
}

fn run(planner: &PathPlanner, queue: &Receiver<Job>) {
    for (request, reply) in queue {
        // The requester may have given up waiting; nothing was applied.
        let _ = reply.send(planner.plan(&request));
    }
}

#[cfg(test)]
mod tests {
    use delta_core::robot::RobotDescription;
    use delta_core::supervisor::Supervisor;

    use super::*;

    #[tokio::test]
    async fn the_thread_plans_what_is_reachable_and_refuses_what_is_not() {
        let robot = RobotDescription::vca_delta();
        let supervisor = Supervisor::new(&robot).expect("supervisor");
        let planning = Planning::spawn(supervisor.planner().clone()).expect("thread");
        let circle = TrajectoryRequest::Circle {
            center: None,
            radius: 4e-3,
            period: 0.5,
            revolutions: None,
        };
        planning.plan(circle).await.expect("the paper's circle");
        let home = supervisor.home();
        let beyond = TrajectoryRequest::Line {
            to: [home.x, home.y, home.z - 0.3],
            speed: None,
        };
        let refused = planning.plan(beyond).await;
        assert!(
            matches!(
                refused,
                Err(Unplanned::Refused(CommandError::Unreachable(_)))
            ),
            "{refused:?}"
        );
    }
}
