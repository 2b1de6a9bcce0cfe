//! A board model on a pty's master side, ticking at 1 kHz with the wall clock on its own thread:
//! what the serial driver's tests talk to when they need a board that answers but no physics
//! (`delta_core::host_link::test_board::TestBoard`). The emulator and the HIL pace their own
//! loops and do not use it.

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use delta_core::host_link::test_board::TestBoard;

use crate::Pty;

/// How often the thread looks at the pty: well inside the board's 1 ms tick.
const POLL: Duration = Duration::from_micros(200);

/// The running board; dropping it stops the thread and closes the pty (the port vanishes).
pub struct ClockedBoard {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl ClockedBoard {
    /// Runs `board` on `pty` on a thread named `test-board`. Its clock is its tick count, caught
    /// up with the wall clock each turn, so a thread that waited for a core ticks the missed
    /// milliseconds at once, as a board's clock would have gone on.
    pub fn start(mut pty: Pty, mut board: TestBoard) -> io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("test-board".into())
            .spawn(move || {
                let mut input = Vec::with_capacity(512);
                let start = Instant::now();
                let mut ticks: u64 = 0;
                while !flag.load(Ordering::Relaxed) {
                    input.clear();
                    if pty.read_into(&mut input, usize::MAX).is_err() {
                        return;
                    }
                    if !input.is_empty() {
                        board.receive(&input);
                    }
                    let due = start.elapsed().as_millis() as u64;
                    while ticks < due {
                        board.tick();
                        ticks += 1;
                    }
                    let out = board.take_output();
                    if !out.is_empty() && pty.write(&out).is_err() {
                        return;
                    }
                    std::thread::sleep(POLL);
                }
            })?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for ClockedBoard {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
