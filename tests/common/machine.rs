//! Which tests may run side by side.
//!
//! The end-to-end tests are one binary, and libtest runs its tests on as many threads as the
//! machine has cores (two in CI), so the servers of two tests run at once. That suits most tests:
//! each has a server of its own and checks what holds however busy the machine is. A few must not
//! meet, because they load the machine or time something on the wall clock:
//!
//! - [`alone`], nothing beside it: `browser` (Chromium rendering the app with WebGL on
//!   SwiftShader takes both cores, and a slow frame loses a key press) and `calibrate` (a
//!   real-time sweep over the serial link, whose timing the fit reads);
//! - [`heavy`], no other heavy or alone test beside it, ordinary tests may be: `load` (fifty
//!   WebSocket clients and a stalled one for 30 s), the deadman's timing
//!   (`operate::a_jog_stream_that_stops_stops_the_motion_within_250ms`) and the shutdown within 2 s
//!   of SIGTERM (`recording::sigterm_exits_within_2s_with_the_coils_unpowered`).
//!
//! Those call their function before starting anything (the browser test starts its server
//! through [`super::alone::Server`]). Every other test takes the [`share`] while it runs a server
//! or a CLI command, which [`super::Server`] and [`super::run`] do for it. `--test-threads=1` needs
//! none of this and is never required.
//!
//! The hold is per test thread and counted: a test that starts two servers holds the machine once
//! (a second read lock taken on the same thread could deadlock behind a waiting writer), and lets
//! it go when the last thing it started is dropped. Locks are taken in one order (the heavy
//! mutex, then the machine), so no two tests wait on each other.

use std::cell::RefCell;
use std::rc::{Rc, Weak};
use std::sync::{Mutex, MutexGuard, PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

/// Shared by the tests that may run side by side, exclusive for one that runs alone.
static MACHINE: RwLock<()> = RwLock::new(());

/// Held by a heavy test.
static HEAVY: Mutex<()> = Mutex::new(());

thread_local! {
    /// What the test running on this thread holds, while anything it started still holds it.
    static HELD: RefCell<Weak<Hold>> = const { RefCell::new(Weak::new()) };
}

/// The guards, kept for their `Drop` (fields drop in order: the machine, then the heavy mutex).
enum Hold {
    Shared {
        _machine: RwLockReadGuard<'static, ()>,
    },
    Heavy {
        _machine: RwLockReadGuard<'static, ()>,
        _heavy: MutexGuard<'static, ()>,
    },
    Alone {
        _machine: RwLockWriteGuard<'static, ()>,
    },
}

/// A test's hold on the machine; dropping the last clone lets it go.
#[derive(Clone)]
pub struct Machine {
    _hold: Rc<Hold>,
}

// A test that panicked holding a lock poisons it; the machine is free all the same, hence
// `PoisonError::into_inner` below.

/// Waits until no other test is running, then keeps them waiting until the returned hold (and
/// everything this test starts after it) is dropped. Call it first, before starting a server.
pub fn alone() -> Machine {
    if let Some(held) = current() {
        assert!(
            matches!(*held, Hold::Alone { .. }),
            "common::machine::alone() must come before the test starts anything"
        );
        return Machine { _hold: held };
    }
    let machine = MACHINE.write().unwrap_or_else(PoisonError::into_inner);
    keep(Hold::Alone { _machine: machine })
}

/// Waits until no other heavy test (nor one alone) is running, then keeps them waiting until the
/// returned hold (and everything this test starts after it) is dropped; ordinary tests go on
/// beside it. Call it first, before starting a server.
pub fn heavy() -> Machine {
    if let Some(held) = current() {
        assert!(
            !matches!(*held, Hold::Shared { .. }),
            "common::machine::heavy() must come before the test starts anything"
        );
        return Machine { _hold: held };
    }
    let heavy = HEAVY.lock().unwrap_or_else(PoisonError::into_inner);
    let machine = MACHINE.read().unwrap_or_else(PoisonError::into_inner);
    keep(Hold::Heavy {
        _machine: machine,
        _heavy: heavy,
    })
}

/// Shares the machine with the other tests, waiting while one runs alone; what this test already
/// holds, if anything.
pub fn share() -> Machine {
    if let Some(held) = current() {
        return Machine { _hold: held };
    }
    let machine = MACHINE.read().unwrap_or_else(PoisonError::into_inner);
    keep(Hold::Shared { _machine: machine })
}

fn current() -> Option<Rc<Hold>> {
    HELD.with(|held| held.borrow().upgrade())
}

fn keep(hold: Hold) -> Machine {
    let hold = Rc::new(hold);
    HELD.with(|held| *held.borrow_mut() = Rc::downgrade(&hold));
    Machine { _hold: hold }
}
