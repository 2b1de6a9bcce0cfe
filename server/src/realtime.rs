//! Asking the kernel for real-time treatment of the control loop thread: SCHED_FIFO priority and
//! locked memory, where permitted. Both are requests: an unprivileged server runs without them and
//! says so in the log.

/// What the kernel granted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Granted {
    /// SCHED_FIFO for the calling thread.
    pub fifo: bool,
    /// All current and future pages locked in RAM.
    pub locked: bool,
}

/// SCHED_FIFO priority asked for: above ordinary threads, below the kernel's own (99).
#[cfg(target_os = "linux")]
const PRIORITY: i32 = 80;

/// Asks for SCHED_FIFO on the calling thread and mlockall for the process, and logs the outcome.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
pub fn request() -> Granted {
    let param = libc::sched_param {
        sched_priority: PRIORITY,
    };
    // SAFETY: sched_setscheduler(0, ..) changes only the calling thread's scheduling and reads the
    // parameter struct, which lives for the whole call.
    let fifo = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0;
    let fifo_error = std::io::Error::last_os_error();
    // SAFETY: mlockall takes flags only and has no memory-safety preconditions.
    let locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
    let lock_error = std::io::Error::last_os_error();
    if fifo {
        tracing::info!("control loop: SCHED_FIFO priority {PRIORITY}");
    } else {
        tracing::warn!(
            "control loop: SCHED_FIFO refused ({fifo_error}); running at normal priority"
        );
    }
    if locked {
        tracing::info!("control loop: memory locked");
    } else {
        tracing::warn!("control loop: mlockall refused ({lock_error}); memory may be paged");
    }
    Granted { fifo, locked }
}

/// Elsewhere there is nothing to ask for.
#[cfg(not(target_os = "linux"))]
pub fn request() -> Granted {
    tracing::warn!("control loop: real-time scheduling is only requested on Linux");
    Granted {
        fifo: false,
        locked: false,
    }
}
