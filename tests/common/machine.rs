//! Which tests may run side by side.
//!
//! The end-to-end tests are one binary, and libtest runs its tests on as many threads as the
//! machine has cores (two in CI), so the servers of two tests run at once. That suits most tests:
//! each has a server of its own and checks what holds however busy the machine is. A few must have
//! the machine to themselves, because they load it or time something on the wall clock:
//!
//! - `load`: fifty WebSocket clients and a stalled one for 30 s against one server;
//! - `browser`: Chromium rendering the app with WebGL on SwiftShader (both cores for a minute);
//! - `operate::a_jog_stream_that_stops_stops_the_motion_within_250ms`: the deadman's timing;
//! - `recording::sigterm_exits_within_2s_with_the_coils_unpowered`: shutdown within 2 s of SIGTERM.
//!
//! Those call [`alone`] before starting anything (the browser test starts its server through
//! [`super::alone::Server`]). Every other test shares the machine while it runs a server or a CLI
//! command: [`super::Server`] and [`super::run`] take the [`share`] for it. An exclusive test waits
//! until no test shares, and a sharing test waits while one runs alone; the rest run two at a time.
//! `--test-threads=1` needs none of this and is never required.
//!
//! The hold is per test thread and counted: a test that starts two servers holds the machine once
//! (a second read lock taken on the same thread could deadlock behind a waiting writer), and lets
//! it go when the last thing it started is dropped.

use std::cell::RefCell;
use std::rc::{Rc, Weak};
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

/// Shared by the tests that may run side by side, exclusive for the others.
static MACHINE: RwLock<()> = RwLock::new(());

thread_local! {
    /// What the test running on this thread holds, while anything it started still holds it.
    static HELD: RefCell<Weak<Hold>> = const { RefCell::new(Weak::new()) };
}

/// The lock's guard, kept for its `Drop`.
enum Hold {
    Shared {
        _guard: RwLockReadGuard<'static, ()>,
    },
    Alone {
        _guard: RwLockWriteGuard<'static, ()>,
    },
}

/// A test's hold on the machine; dropping the last clone lets it go.
#[derive(Clone)]
pub struct Machine {
    _hold: Rc<Hold>,
}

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
    // A test that panicked while alone poisons the lock; the machine is free all the same.
    let guard = MACHINE.write().unwrap_or_else(PoisonError::into_inner);
    keep(Hold::Alone { _guard: guard })
}

/// Shares the machine with other sharing tests, waiting while a test runs alone; what this test
/// already holds, if anything.
pub fn share() -> Machine {
    if let Some(held) = current() {
        return Machine { _hold: held };
    }
    let guard = MACHINE.read().unwrap_or_else(PoisonError::into_inner);
    keep(Hold::Shared { _guard: guard })
}

fn current() -> Option<Rc<Hold>> {
    HELD.with(|held| held.borrow().upgrade())
}

fn keep(hold: Hold) -> Machine {
    let hold = Rc::new(hold);
    HELD.with(|held| *held.borrow_mut() = Rc::downgrade(&hold));
    Machine { _hold: hold }
}
