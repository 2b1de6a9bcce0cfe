//! The thread that checks trajectories before they reach the loop. A path's check against the
//! workspace is inverse kinematics every 0.25 mm: 18-19 ms for a thousand waypoints across the
//! workspace (`cargo bench -p delta-core --bench trajectory`), which in the loop stretched one cycle
//! over some nineteen 1 kHz periods and on the runtime's one worker would hold every stream up as long. So it runs here,
//! one request at a time, on one named thread: tokio's blocking pool would start a thread (with its
//! own stack and malloc arena) for requests that overlap, and the 2-minute soak saw the server's
//! memory grow 6.6% that way. More requests than [`QUEUE`] waiting are refused as busy.

use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};

use delta_core::supervisor::{CommandError, PathPlanner, PlannedTrajectory, TrajectoryRequest};
use tokio::sync::oneshot;

/// Requests waiting for the planning thread at most.
const QUEUE: usize = 8;

pub(super) type Job = (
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

    /// Queues `request`; the receiver resolves with it planned (checked but for its approach).
    /// A full queue or an ended thread is refused as the loop's own command queue is.
    pub fn plan(
        &self,
        request: TrajectoryRequest,
    ) -> Result<oneshot::Receiver<Result<PlannedTrajectory, CommandError>>, TrySendError<Job>> {
        let (reply, planned) = oneshot::channel();
        self.jobs.try_send((request, reply))?;
        Ok(planned)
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
        let planning = Planning::spawn(supervisor.planner()).expect("thread");
        let circle = TrajectoryRequest::Circle {
            center: None,
            radius: 4e-3,
            period: 0.5,
            revolutions: None,
        };
        let planned = planning
            .plan(circle)
            .expect("queued")
            .await
            .expect("answered");
        planned.expect("the paper's circle");
        let home = supervisor.home();
        let beyond = TrajectoryRequest::Line {
            to: [home.x, home.y, home.z - 0.3],
            speed: None,
        };
        let refused = planning
            .plan(beyond)
            .expect("queued")
            .await
            .expect("answered");
        assert!(
            matches!(refused, Err(CommandError::Unreachable(_))),
            "{refused:?}"
        );
    }
}
