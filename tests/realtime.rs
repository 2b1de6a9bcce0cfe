//! The control loop's memory, on the real server binary: once its memory is locked, the loop thread
//! maps no page in while it runs. glibc's heap trimming is off and the loop grows its heap before
//! its first cycle (`server/src/realtime.rs`, `control_loop::Owned::grow_heap`); without that, the
//! loop's first seconds faulted pages in while its sample ring filled (645 in this test's 5 s, and
//! 197 in 6 s in a release build).

use std::path::{Path, PathBuf};

use crate::common::Server;

/// The `/proc` directory of the server's `delta-control` thread.
fn control_thread(pid: u32) -> PathBuf {
    std::fs::read_dir(format!("/proc/{pid}/task"))
        .expect("the server's threads")
        .filter_map(Result::ok)
        .map(|task| task.path())
        .find(|task| {
            std::fs::read_to_string(task.join("comm")).is_ok_and(|c| c.trim() == "delta-control")
        })
        .expect("a thread named delta-control")
}

/// Minor page faults of a thread so far (`/proc/.../stat`'s tenth field, after the name in
/// parentheses, which may hold spaces).
fn minor_faults(thread: &Path) -> u64 {
    let stat = std::fs::read_to_string(thread.join("stat")).expect("the thread's stat");
    let after_name = stat
        .rsplit_once(')')
        .expect("stat has the name in parentheses")
        .1;
    after_name
        .split_whitespace()
        .nth(7)
        .and_then(|f| f.parse().ok())
        .expect("minflt in stat")
}

/// Memory the server has locked, kB (`VmLck`).
fn locked_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .expect("the server's status")
        .lines()
        .find_map(|l| l.strip_prefix("VmLck:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmLck in status")
}

#[test]
fn with_memory_locked_the_control_loop_faults_no_page_in_while_its_sample_ring_fills() {
    let server = Server::start();
    let pid = server.pid();
    if locked_kb(pid) == 0 {
        // An unprivileged server runs unlocked (and says so in its log); its pages may be paged.
        eprintln!("the kernel did not let the server lock its memory: nothing to check here");
        return;
    }
    let thread = control_thread(pid);
    let start = server.wait_loop_time(0.5);
    let before = minor_faults(&thread);
    // 4096 samples (4.1 s at 1 kHz) fill the ring every trace subscriber reads; then some more.
    server.wait_loop_time(start["t"].as_f64().expect("loop time") + 5.0);
    let after = minor_faults(&thread);
    assert_eq!(
        after,
        before,
        "the control loop faulted {} page(s) in",
        after - before
    );
}
