//! Asking the kernel for real-time treatment of the control loop thread: SCHED_FIFO priority and
//! locked memory, where permitted. Both are requests: an unprivileged server runs without them and
//! says so in the log.
//!
//! Locked memory alone does not keep page faults out of the loop: glibc gives the top of a thread's
//! heap back to the kernel when enough of it is free (trimming), and every later growth maps it
//! again, one `mprotect` and a page fault per page, in the cycle that allocates. That happened
//! about 75 times a second for the loop's first seconds (its sample ring filling, the API thread
//! freeing the states). So once memory is locked, trimming is turned off (the heap keeps what it
//! grew to, as it stays locked anyway), and the loop grows its heap once before its first cycle
//! ([`crate::control_loop`]), the practice of the PREEMPT_RT guides.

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

/// SCHED_FIFO priority of the serial port's thread: it carries the loop's setpoints to the board,
/// whose watchdog stops the coils when they stop coming, so below the loop and above the publisher.
pub const PORT_PRIORITY: i32 = 75;

/// SCHED_FIFO priority of the loop's publishing thread: below the loop, which it must never hold
/// up, above ordinary threads, so that a state reaches the streams without waiting for a core.
pub const PUBLISHER_PRIORITY: i32 = 70;

/// Asks for SCHED_FIFO on the calling thread and mlockall for the process, and logs the outcome.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
pub fn request() -> Granted {
    let fifo = match fifo(PRIORITY) {
        Ok(()) => {
            tracing::info!("control loop: SCHED_FIFO priority {PRIORITY}");
            true
        }
        Err(e) => {
            tracing::warn!("control loop: SCHED_FIFO refused ({e}); running at normal priority");
            false
        }
    };
    // SAFETY: mlockall takes flags only and has no memory-safety preconditions.
    let locked = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0;
    let lock_error = std::io::Error::last_os_error();
    if locked {
        keep_heap();
        tracing::info!("control loop: memory locked");
    } else {
        tracing::warn!("control loop: mlockall refused ({lock_error}); memory may be paged");
    }
    Granted { fifo, locked }
}

/// Asks for SCHED_FIFO at `priority` on the calling thread.
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
pub fn fifo(priority: i32) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sched_setscheduler(0, ..) changes only the calling thread's scheduling and reads the
    // parameter struct, which lives for the whole call.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Elsewhere there is no SCHED_FIFO to ask for.
#[cfg(not(target_os = "linux"))]
pub fn fifo(_priority: i32) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

/// Asks for SCHED_FIFO at `priority` for one of the loop's helper threads (`who`, for the log); a
/// refusal is only logged at debug level: the loop's own refusal is the one warned about.
pub fn ask_fifo(who: &str, priority: i32) {
    if let Err(e) = fifo(priority) {
        tracing::debug!("{who}: SCHED_FIFO refused ({e})");
    }
}

/// Stops glibc trimming the heap: freed memory stays mapped (and locked) for the next allocation.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn keep_heap() {
    // SAFETY: mallopt only sets an allocator parameter; it is called before the loop allocates.
    if unsafe { libc::mallopt(libc::M_TRIM_THRESHOLD, i32::MAX) } != 1 {
        tracing::warn!("control loop: the heap may be trimmed (mallopt refused)");
    }
}

/// Another C library trims as it will.
#[cfg(all(target_os = "linux", not(target_env = "gnu")))]
fn keep_heap() {}

/// Elsewhere there is nothing to ask for.
#[cfg(not(target_os = "linux"))]
pub fn request() -> Granted {
    tracing::warn!("control loop: real-time scheduling is only requested on Linux");
    Granted {
        fifo: false,
        locked: false,
    }
}
