//! Nothing allocated in the control cycle: the supervisor, its controllers and the simulator run a
//! cycle, snapshot included, without touching the heap (issue 12: a loop at 1 kHz, or a simulator
//! at a thousand times that, pays for every allocation).
//!
//! The test binary's allocator counts allocations per thread, so tests running beside this one on
//! other threads do not disturb the count.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use delta_core::robot::RobotDescription;
use delta_core::scenarios::throughput::CircleLoop;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: a thread being torn down has no counter left, and needs none.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

#[allow(unsafe_code)]
// SAFETY: every call is passed on to the system allocator unchanged; counting touches only a
// thread-local `Cell`, which neither allocates nor unwinds.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn a_control_cycle_allocates_nothing() {
    let robot = RobotDescription::vca_delta();
    let mut load = CircleLoop::new(&robot).expect("circle");
    // Into the circle first: the approach and the first cycles may size what they keep.
    load.run(0.5);
    let before = allocations();
    load.run(2.0);
    let during = allocations() - before;
    assert_eq!(
        during, 0,
        "2000 cycles of the circle (supervisor, joint loops, plant, sensors, snapshots) allocated {during} times"
    );
    // The counter counts: building a rig allocates (the robot description's strings).
    let before = allocations();
    let _ = CircleLoop::new(&robot).expect("circle");
    assert!(allocations() > before, "the counting allocator counts");
}
